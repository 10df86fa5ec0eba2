#include "server/daemon/live_input.h"

#include "server/daemon/engine.h"
#include "server/input/replay_source.h"
#include "server/input/replay_track.h"

namespace posecast::daemon {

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

std::unique_ptr<LiveInput> LiveInput::Start(const LiveInputFlags& flags,
                                            const DaemonConfig& daemon_config, Engine& engine,
                                            LogRing& log, std::vector<std::string>* problems) {
  std::unique_ptr<LiveInput> live(new LiveInput());
  live->engine_ = &engine;
  // The entities as served (the demo entity without a config), with the command line's VMC link.
  DaemonConfig config = daemon_config;
  if (!config.entities_declared) config.entities = {DemoEntity()};
  std::string vmc_error;
  if (!ApplyVmcFlags(flags.vmc, &config, &vmc_error)) {
    problems->push_back(vmc_error);
    return nullptr;
  }
  const std::vector<std::string> vmc_driven = VmcLive::InputEntities(config);
  bool any_vmc = false;
  for (const EntityConfig& e : config.entities) any_vmc = any_vmc || !e.vmc.empty();
  bool any_record = false;
  for (const EntityConfig& e : config.entities) any_record = any_record || e.input.record;
  const bool needs_input = Puppet::NeedsInput(config) || !flags.hid_replay.empty();
  if (any_record && flags.take_dir.empty()) {
    log.Printf("posecastd: warn record=true needs --take-dir DIR: no take is recorded");
  }
  const bool needs_puppet =
      needs_input || (!flags.take_dir.empty() && (any_record || !vmc_driven.empty()));
  if (!needs_puppet && !any_vmc) {
    if (!flags.take_dir.empty()) {
      log.Printf("posecastd: warn take_dir=%s but no entity has bindings, vmc in or record = true",
                 flags.take_dir.string().c_str());
    }
    return live;  // nothing to do: no hub, no hooks
  }
  if (needs_input) {
    std::string error;
    if (!input::LoadPadMappings(input::DefaultPadsFile(), live->pads_, error)) {
      log.Printf("posecastd: warn pad_mappings problem=\"%s\" (raw values only)", error.c_str());
    }
    std::vector<std::unique_ptr<input::DeviceSource>> sources;
    if (!flags.hid_replay.empty()) {
      std::string descriptor = flags.hid_descriptor;
      if (descriptor.empty()) descriptor = EventsSidecar(flags.hid_replay);
      input::ReplayTrack track;
      if (!input::LoadReplayTrack(flags.hid_replay, descriptor, "", track, error)) {
        problems->push_back("--hid-replay: " + error);
        return nullptr;
      }
      if (track.device.protocol == input::DeviceProtocol::kHid && track.descriptor.empty()) {
        problems->push_back("--hid-replay: " + flags.hid_replay +
                            " has no report descriptor: give one with --hid-descriptor F "
                            "(a .desc.hex file)");
        return nullptr;
      }
      for (const std::string& w : track.warnings) {
        log.Printf("posecastd: warn hid_replay problem=\"%s\"", w.c_str());
      }
      const std::string name = std::filesystem::path(flags.hid_replay).filename().string();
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
    hub_options.mappings = &live->pads_;
    LogRing* ring = &log;
    hub_options.log = [ring](std::string_view line) {
      ring->Printf("posecastd: input %.*s", static_cast<int>(line.size()), line.data());
    };
    live->hub_ = std::make_unique<input::InputHub>(std::move(sources), std::move(hub_options));
  }
  const std::string label = flags.config_label.empty() ? "config" : flags.config_label;
  if (needs_puppet) {
    PuppetOptions options;
    options.label = label;
    options.take_dir = flags.take_dir;
    options.record_all = true;
    options.also_driven = vmc_driven;
    live->puppet_ = Puppet::Create(config, engine, live->hub_.get(), options, problems);
    if (live->puppet_ == nullptr) return nullptr;
  }
  Puppet* puppet = live->puppet_.get();
  if (any_vmc) {
    live->vmc_ = VmcLive::Open(config, label, engine, puppet, log, problems);
    if (live->vmc_ == nullptr) return nullptr;
  }
  VmcLive* vmc = live->vmc_.get();
  // The tick clock once, so tools can relate report times (hid_replay t0_ns) to ticks. The tick
  // thread never waits for the log, so a dropped line is tried again on the next tick.
  auto clock_logged = std::make_shared<bool>(false);
  LogRing* ring = &log;
  Engine* eng = &engine;
  engine.set_input_hook([puppet, vmc, clock_logged, ring, eng](int64_t tick, int advance) {
    if (!*clock_logged) {
      *clock_logged = ring->Printf("posecastd: info tick_clock tick0_ns=%lld period_ns=%lld",
                                   static_cast<long long>(eng->TickStartNs(0)),
                                   static_cast<long long>(eng->period_ns()));
    }
    if (puppet != nullptr) puppet->OnInput(tick, advance);  // starts the takes first
    if (vmc != nullptr) vmc->OnInput(tick, advance);
  });
  engine.set_evaluated_hook([puppet, vmc](int64_t tick, int advance) {
    if (puppet != nullptr) puppet->OnEvaluated(tick, advance);
    if (vmc != nullptr) vmc->OnEvaluated(tick, advance);
  });
  if (puppet != nullptr) {
    engine.set_input_observer(
        [puppet](int64_t tick, const Command& c) { puppet->OnCommand(tick, c); });
    for (const auto& file : puppet->take_files()) {
      log.Printf("posecastd: info take file=%s", file.string().c_str());
    }
  }
  if (live->hub_) live->hub_->Start();
  if (vmc != nullptr) vmc->Start();
  return live;
}

void LiveInput::Stop() {
  if (hub_) hub_->Stop();
  if (vmc_) vmc_->Stop();
  if (engine_ != nullptr) {
    engine_->set_input_hook(nullptr);
    engine_->set_evaluated_hook(nullptr);
    engine_->set_input_observer(nullptr);
  }
  vmc_.reset();     // it records through the puppet
  puppet_.reset();  // closes the takes
  engine_ = nullptr;
}

}  // namespace posecast::daemon
