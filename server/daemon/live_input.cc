#include "server/daemon/live_input.h"

#include <algorithm>
#include <chrono>
#include <thread>

#include "server/daemon/engine.h"
#include "server/input/replay_source.h"
#include "server/input/replay_track.h"

namespace posecast::daemon {

namespace {

// The controller selectors of the entities with bindings, distinct, in config order: one hub
// slot each.
std::vector<std::string> Selectors(const DaemonConfig& config) {
  std::vector<std::string> out;
  for (const EntityConfig& e : config.entities) {
    if (e.input.bindings.empty()) continue;
    if (std::find(out.begin(), out.end(), e.input.controller) == out.end()) {
      out.push_back(e.input.controller);
    }
  }
  return out;
}

}  // namespace

LiveInput::~LiveInput() { Stop(); }

std::string EventsSidecar(const std::string& events_path) {
  const std::string suffix = ".events";
  if (events_path.size() <= suffix.size() ||
      events_path.compare(events_path.size() - suffix.size(), suffix.size(), suffix) != 0) {
    return {};
  }
  std::string sidecar = events_path.substr(0, events_path.size() - suffix.size()) + ".desc.hex";
  std::error_code ec;
  return std::filesystem::exists(sidecar, ec) ? sidecar : std::string();
}

std::unique_ptr<LiveInput::Generation> LiveInput::Build(const DaemonConfig& daemon_config,
                                                        const Generation* reuse,
                                                        std::vector<std::string>* problems) {
  LogRing& log = *log_;
  auto gen = std::make_unique<Generation>();
  // The entities as served (the demo entity without a config), with the command line's VMC link
  // (checked at start).
  DaemonConfig config = daemon_config;
  if (!config.entities_declared) config.entities = {DemoEntity()};
  std::string vmc_error;
  if (!ApplyVmcFlags(flags_.vmc, &config, &vmc_error)) {
    problems->push_back(vmc_error);
    return nullptr;
  }
  const std::vector<std::string> vmc_driven = VmcLive::InputEntities(config);
  bool any_record = false;
  for (const EntityConfig& e : config.entities) any_record = any_record || e.input.record;
  const bool needs_input = Puppet::NeedsInput(config) || !flags_.hid_replay.empty();
  if (any_record && flags_.take_dir.empty()) {
    log.Printf("posecastd: warn record=true needs --take-dir DIR: no take is recorded");
  }
  const bool needs_puppet =
      needs_input || (!flags_.take_dir.empty() && (any_record || !vmc_driven.empty()));
  if (!needs_puppet) {
    if (!flags_.take_dir.empty() && vmc_driven.empty()) {
      log.Printf("posecastd: warn take_dir=%s but no entity has bindings, vmc in or record = true",
                 flags_.take_dir.string().c_str());
    }
    return gen;  // nothing to do: no hub, no puppet
  }
  gen->selectors = Selectors(config);
  if (needs_input && reuse != nullptr && reuse->hub != nullptr &&
      reuse->selectors == gen->selectors) {
    gen->hub = reuse->hub;  // same devices: keep them open
  } else if (needs_input) {
    std::string error;
    if (!pads_loaded_) {
      pads_loaded_ = true;
      if (!input::LoadPadMappings(input::DefaultPadsFile(), pads_, error)) {
        log.Printf("posecastd: warn pad_mappings problem=\"%s\" (raw values only)", error.c_str());
      }
    }
    std::vector<std::unique_ptr<input::DeviceSource>> sources;
    if (!flags_.hid_replay.empty()) {
      std::string descriptor = flags_.hid_descriptor;
      if (descriptor.empty()) descriptor = EventsSidecar(flags_.hid_replay);
      input::ReplayTrack track;
      if (!input::LoadReplayTrack(flags_.hid_replay, descriptor, "", track, error)) {
        problems->push_back("--hid-replay: " + error);
        return nullptr;
      }
      if (track.device.protocol == input::DeviceProtocol::kHid && track.descriptor.empty()) {
        problems->push_back("--hid-replay: " + flags_.hid_replay +
                            " has no report descriptor: give one with --hid-descriptor F "
                            "(a .desc.hex file)");
        return nullptr;
      }
      for (const std::string& w : track.warnings) {
        log.Printf("posecastd: warn hid_replay problem=\"%s\"", w.c_str());
      }
      const std::string name = std::filesystem::path(flags_.hid_replay).filename().string();
      input::ReplaySourceOptions options;
      LogRing* ring = &log;
      options.on_start = [ring, name](int64_t t0_ns, size_t reports) {
        ring->Printf("posecastd: info hid_replay file=%s reports=%zu t0_ns=%lld", name.c_str(),
                     reports, static_cast<long long>(t0_ns));
      };
      sources.push_back(input::MakeReplaySource(std::move(track), name, std::move(options)));
    } else {
      std::string why;
      if (auto s = input::MakeHidapiSource(why))
        sources.push_back(std::move(s));
      else
        log.Printf("posecastd: warn hidapi problem=\"%s\"", why.c_str());
      why.clear();
      if (auto s = input::MakeLibusbSource(why))
        sources.push_back(std::move(s));
      else
        log.Printf("posecastd: warn libusb problem=\"%s\"", why.c_str());
    }
    input::HubOptions hub_options;
    hub_options.mappings = &pads_;
    LogRing* ring = &log;
    hub_options.log = [ring](std::string_view line) {
      ring->Printf("posecastd: input %.*s", static_cast<int>(line.size()), line.data());
    };
    gen->hub = std::make_shared<input::InputHub>(std::move(sources), std::move(hub_options));
    for (const std::string& text : gen->selectors) {
      input::DeviceSelector selector;
      std::string why;
      input::DeviceSelector::Parse(text, selector, why);  // checked when the config was parsed
      gen->hub->AddSlot(std::move(selector));
    }
  }
  std::map<std::string, int> slots;
  for (size_t i = 0; i < gen->selectors.size(); ++i) slots[gen->selectors[i]] = static_cast<int>(i);
  PuppetOptions options;
  options.label = flags_.config_label.empty() ? "config" : flags_.config_label;
  options.take_dir = flags_.take_dir;
  options.record_all = true;
  options.slots = &slots;
  options.also_driven = vmc_driven;
  gen->puppet = Puppet::Create(config, *engine_, gen->hub.get(), options, problems);
  if (gen->puppet == nullptr) return nullptr;
  for (const auto& file : gen->puppet->take_files()) {
    log.Printf("posecastd: info take file=%s", file.string().c_str());
  }
  return gen;
}

std::unique_ptr<LiveInput> LiveInput::Start(const LiveInputFlags& flags, const DaemonConfig& config,
                                            Engine& engine, LogRing& log,
                                            std::vector<std::string>* problems) {
  std::unique_ptr<LiveInput> live(new LiveInput());
  live->flags_ = flags;
  live->engine_ = &engine;
  live->log_ = &log;
  std::unique_ptr<Generation> gen = live->Build(config, nullptr, problems);
  if (gen == nullptr) return nullptr;
  // VMC links are opened once, at start (not on reload); they record through the current
  // generation's puppet.
  DaemonConfig served = config;
  if (!served.entities_declared) served.entities = {DemoEntity()};
  std::string vmc_error;
  ApplyVmcFlags(flags.vmc, &served, &vmc_error);  // Build checked them
  bool any_vmc = false;
  for (const EntityConfig& e : served.entities) any_vmc = any_vmc || !e.vmc.empty();
  if (any_vmc) {
    const std::string label = flags.config_label.empty() ? "config" : flags.config_label;
    live->vmc_ = VmcLive::Open(served, label, engine, gen->puppet.get(), log, problems);
    if (live->vmc_ == nullptr) return nullptr;
  }
  const bool active = gen->puppet != nullptr || live->vmc_ != nullptr;
  live->published_.store(gen.get());
  if (gen->hub) gen->hub->Start();
  live->generations_.push_back(std::move(gen));
  if (active || flags.reloadable) live->InstallHooks();
  if (live->vmc_) live->vmc_->Start();
  return live;
}

void LiveInput::Reload(const DaemonConfig& config) {
  if (!hooked_) return;  // started without a config file: nothing is ever re-read
  FreeUnused();
  std::vector<std::string> problems;
  std::unique_ptr<Generation> gen = Build(config, published_.load(), &problems);
  if (gen == nullptr) {
    for (const std::string& p : problems) {
      log_->Printf("posecastd: error reload_bindings_refused problem=\"%s\"", p.c_str());
    }
    return;
  }
  size_t bound = 0;
  for (const EntityConfig& e : config.entities) bound += e.input.bindings.empty() ? 0 : 1;
  const bool kept_hub = gen->hub != nullptr && gen->hub.use_count() > 1;
  if (gen->hub && !kept_hub) gen->hub->Start();  // a new hub; a kept one runs
  Generation* const next = gen.get();
  published_.store(next);
  generations_.push_back(std::move(gen));
  // The tick adopts it at its next hook call (within a tick): then the previous generation's
  // takes are closed and a replaced hub stops. Bounded, so a stalled tick never holds the I/O
  // thread: what is still in use is freed on a later reload or at Stop.
  for (int i = 0; i < 50 && adopted_.load() != next; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  FreeUnused();
  log_->Printf("posecastd: info reload_bindings entities=%zu controllers=%zu hub=%s", bound,
               next->selectors.size(),
               next->hub == nullptr ? "none"
               : kept_hub           ? "kept"
                                    : "new");
}

LiveInput::Generation* LiveInput::Current() {
  // Hazard protocol with Reload/FreeUnused (all seq_cst): announce what is about to be used,
  // then check it is still the published one. A generation the I/O thread saw neither published
  // nor adopted is never touched here again.
  Generation* g = published_.load();
  while (true) {
    adopted_.store(g);
    Generation* again = published_.load();
    if (again == g) return g;
    g = again;
  }
}

void LiveInput::FreeUnused() {
  Generation* published = published_.load();
  Generation* adopted = adopted_.load();
  std::erase_if(generations_, [&](const std::unique_ptr<Generation>& g) {
    return g.get() != published && g.get() != adopted;
  });
}

void LiveInput::InstallHooks() {
  hooked_ = true;
  LiveInput* self = this;
  Engine* eng = engine_;
  LogRing* ring = log_;
  VmcLive* vmc = vmc_.get();
  engine_->set_input_hook([self, vmc, eng, ring](int64_t tick, int advance) {
    Generation* g = self->Current();
    Puppet* puppet = g == nullptr ? nullptr : g->puppet.get();
    if (vmc != nullptr) {
      vmc->set_puppet(puppet);  // records into the takes of the generation in use
    }
    if (puppet == nullptr) {
      if (vmc != nullptr) vmc->OnInput(tick, advance);
      return;
    }
    // The tick clock once per generation, so tools can relate report times (hid_replay t0_ns)
    // to ticks. The tick thread never waits for the log: a dropped line is tried next tick.
    if (!g->clock_logged) {
      g->clock_logged = ring->Printf("posecastd: info tick_clock tick0_ns=%lld period_ns=%lld",
                                     static_cast<long long>(eng->TickStartNs(0)),
                                     static_cast<long long>(eng->period_ns()));
    }
    puppet->OnInput(tick, advance);  // starts the takes first
    if (vmc != nullptr) vmc->OnInput(tick, advance);
  });
  engine_->set_evaluated_hook([self, vmc](int64_t tick, int advance) {
    Generation* g = self->Current();
    if (g != nullptr && g->puppet != nullptr) g->puppet->OnEvaluated(tick, advance);
    if (vmc != nullptr) vmc->OnEvaluated(tick, advance);
  });
  engine_->set_input_observer([self](int64_t tick, const Command& c) {
    Generation* g = self->Current();
    if (g != nullptr && g->puppet != nullptr) g->puppet->OnCommand(tick, c);
  });
}

Puppet* LiveInput::puppet() {
  Generation* g = published_.load();
  return g == nullptr ? nullptr : g->puppet.get();
}

void LiveInput::Stop() {
  for (auto& g : generations_) {
    if (g->hub) g->hub->Stop();
  }
  if (vmc_) vmc_->Stop();
  if (engine_ != nullptr && hooked_) {
    engine_->set_input_hook(nullptr);
    engine_->set_evaluated_hook(nullptr);
    engine_->set_input_observer(nullptr);
  }
  hooked_ = false;
  vmc_.reset();  // it records through the puppets
  published_.store(nullptr);
  adopted_.store(nullptr);
  generations_.clear();  // closes the takes
  engine_ = nullptr;
}

}  // namespace posecast::daemon
