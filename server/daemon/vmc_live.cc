#include "server/daemon/vmc_live.h"

#include <algorithm>
#include <chrono>

#include "server/daemon/engine.h"
#include "server/daemon/puppet.h"
#include "server/vmc/humanoid.h"
#include "server/vmc/humanoid_rig.h"
#include "server/vmc/marionette.h"
#include "server/vmc/vmc_link.h"

namespace posecast::daemon {
namespace {

int64_t SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// What the driver changes, applied to the live instance and recorded in the entity's take.
class InstanceSink final : public vmc::MarionetteSink {
 public:
  InstanceSink(graph::GraphInstance& instance, std::span<float> morphs, Puppet* puppet,
               uint32_t entity_id, int64_t tick)
      : instance_(instance), morphs_(morphs), puppet_(puppet), entity_(entity_id), tick_(tick) {}
  void SetOverride(int slot, const graph::JointOverride& o) override {
    instance_.SetJointOverride(slot, o);
    TakeWrite w;
    w.kind = TakeWrite::Kind::kJoint;
    w.index = slot;
    w.joint = o;
    Record(w);
  }
  void ClearOverride(int slot) override {
    instance_.ClearJointOverride(slot);
    TakeWrite w;
    w.kind = TakeWrite::Kind::kClearJoint;
    w.index = slot;
    Record(w);
  }
  void SetMorph(int index, float weight) override {
    if (index < 0 || static_cast<size_t>(index) >= morphs_.size()) return;
    morphs_[static_cast<size_t>(index)] = weight;
    TakeWrite w;
    w.kind = TakeWrite::Kind::kMorph;
    w.index = index;
    w.weight = weight;
    Record(w);
  }

 private:
  void Record(const TakeWrite& w) {
    if (puppet_ != nullptr) puppet_->OnApplied(tick_, entity_, w);
  }
  graph::GraphInstance& instance_;
  std::span<float> morphs_;
  Puppet* puppet_;
  uint32_t entity_;
  int64_t tick_;
};

// The mask of a vmc table: every bone named (with "/*" its humanoid descendants too) at 1.
std::array<float, vmc::kHumanBoneCount> MaskOf(const VmcEntityConfig& c) {
  if (c.mask.empty()) return vmc::MarionetteOptions::MaskAll();
  std::array<float, vmc::kHumanBoneCount> mask{};
  for (const std::string& entry : c.mask) {
    std::string_view name = entry;
    const bool subtree = name.ends_with("/*");
    if (subtree) name.remove_suffix(2);
    const int bone = vmc::FindHumanBone(name);
    for (int b = 0; b < vmc::kHumanBoneCount; ++b) {
      if (b == bone || (subtree && vmc::IsHumanAncestor(bone, b))) mask[static_cast<size_t>(b)] = 1;
    }
  }
  return mask;
}

}  // namespace

bool ApplyVmcFlags(const VmcFlags& flags, DaemonConfig* config, std::string* error) {
  if (flags.empty()) {
    if (!flags.entity.empty()) {
      *error = "--vmc-entity needs --vmc-in HOST:PORT or --vmc-out HOST:PORT";
      return false;
    }
    return true;
  }
  std::string id = flags.entity;
  if (id.empty()) {
    if (config->entities.size() != 1) {
      *error = "--vmc-in/--vmc-out need --vmc-entity ID: the config declares " +
               std::to_string(config->entities.size()) + " entities";
      return false;
    }
    id = config->entities.front().id;
  }
  auto it = std::find_if(config->entities.begin(), config->entities.end(),
                         [&id](const EntityConfig& e) { return e.id == id; });
  if (it == config->entities.end()) {
    *error = "--vmc-entity: no entity '" + id + "' in the config";
    return false;
  }
  for (const auto& [text, slot, flag] : {std::tuple{&flags.in, &it->vmc.in, "--vmc-in"},
                                         std::tuple{&flags.out, &it->vmc.out, "--vmc-out"}}) {
    if (text->empty()) continue;
    HostPort hp;
    if (!ParseHostPort(*text, &hp) || (hp.port == 0 && slot == &it->vmc.out)) {
      *error = std::string(flag) + ": expected HOST:PORT, got '" + *text + "'";
      return false;
    }
    *slot = hp;
  }
  if (it->vmc.where.empty()) it->vmc.where = "--vmc-entity " + id;
  return true;
}

struct VmcLive::Link {
  uint32_t entity_id = 0;
  std::string name;
  vmc::HumanoidRig rig;
  std::unique_ptr<vmc::MarionetteReceiver> receiver;
  std::unique_ptr<vmc::MarionetteDriver> driver;
  std::unique_ptr<vmc::PerformerSender> sender;
  glm::vec3 placement_position{0.0f};
  glm::quat placement_rotation{1.0f, 0.0f, 0.0f, 0.0f};
  int64_t applied_ns = 0;  // receive time of the newest input applied so far, or 0
};

VmcLive::~VmcLive() { Stop(); }

std::vector<std::string> VmcLive::InputEntities(const DaemonConfig& config) {
  std::vector<std::string> ids;
  for (const EntityConfig& e : config.entities) {
    if (e.vmc.in) ids.push_back(e.id);
  }
  return ids;
}

std::unique_ptr<VmcLive> VmcLive::Open(const DaemonConfig& config, std::string_view label,
                                       Engine& engine, Puppet* puppet, LogRing& log,
                                       std::vector<std::string>* problems) {
  std::unique_ptr<VmcLive> live(new VmcLive());
  live->engine_ = &engine;
  live->puppet_ = puppet;
  const std::shared_ptr<const Catalog> catalog = engine.catalog();
  const size_t before = problems->size();
  for (const EntityConfig& e : config.entities) {
    if (e.vmc.empty()) continue;
    const std::string place = std::string(label) + ": " + e.vmc.where + ": ";
    const CatalogEntity* ce = nullptr;
    for (const CatalogEntity& c : catalog->entities) {
      if (c.name == e.id) ce = &c;
    }
    if (ce == nullptr) continue;  // not created (the engine logged why)
    const anim::Skeleton& skeleton = ce->def->rig->skeleton;
    auto link = std::make_unique<Link>();
    link->entity_id = ce->id;
    link->name = e.id;
    vmc::BoneMap map;
    std::vector<std::string> map_problems;
    std::string error;
    if (!vmc::BuildBoneMap(skeleton, e.vmc.bones, &map, &map_problems)) {
      for (const std::string& p : map_problems) problems->push_back(place + p);
      continue;
    }
    if (!vmc::HumanoidRig::Build(skeleton, map, &link->rig, &error)) {
      problems->push_back(place + error);
      continue;
    }
    // Morph weight i goes by its target name, or the VMC name the blendshapes table gives it.
    std::vector<std::string> blend_names(static_cast<size_t>(skeleton.num_morph_weights()));
    const std::vector<std::string>& targets = ce->rig_asset->morph_names;
    for (size_t i = 0; i < blend_names.size() && i < targets.size(); ++i)
      blend_names[i] = targets[i];
    bool blends_ok = true;
    for (const auto& [vmc_name, morph] : e.vmc.blendshapes) {
      const auto at = std::find(targets.begin(), targets.end(), morph);
      if (at == targets.end() || static_cast<size_t>(at - targets.begin()) >= blend_names.size()) {
        problems->push_back(place + "blendshapes." + vmc_name + ": no morph target '" + morph +
                            "' in the rig");
        blends_ok = false;
        continue;
      }
      blend_names[static_cast<size_t>(at - targets.begin())] = vmc_name;
    }
    if (!blends_ok) continue;
    const glm::vec3 pos(ce->placement.translation[0], ce->placement.translation[1],
                        ce->placement.translation[2]);
    link->placement_position = pos;
    link->placement_rotation =
        glm::normalize(glm::quat(ce->placement.rotation[3], ce->placement.rotation[0],
                                 ce->placement.rotation[1], ce->placement.rotation[2]));
    if (e.vmc.in) {
      auto socket = vmc::UdpSocket::Bind(e.vmc.in->host, e.vmc.in->port, &error);
      if (socket == nullptr) {
        problems->push_back(place + "in: " + error);
        continue;
      }
      std::vector<vmc::SourceAddress> allowed;
      for (const std::string& s : e.vmc.sources) {
        vmc::SourceAddress a;
        if (vmc::SourceAddress::Parse(s, &a)) allowed.push_back(a);
      }
      LogRing* ring = &log;
      const std::string entity = e.id;
      vmc::MarionetteDecoder decoder(blend_names, vmc::SourceFilter(std::move(allowed)),
                                     [ring, entity](const std::string& line) {
                                       ring->Printf("posecastd: warn vmc_in entity=%s %s",
                                                    entity.c_str(), line.c_str());
                                     });
      vmc::MarionetteOptions options;
      options.weight = e.vmc.weight;
      options.mask = MaskOf(e.vmc);
      options.hold_ns = e.vmc.hold_ns;
      options.fade_ns = e.vmc.fade_ns;
      link->driver =
          std::make_unique<vmc::MarionetteDriver>(link->rig, options, skeleton.rest_morph_weights);
      link->receiver = std::make_unique<vmc::MarionetteReceiver>(std::move(socket),
                                                                 std::move(decoder), SteadyNowNs);
      log.Printf("posecastd: info vmc_in entity=%s listen=%s:%u bones=%d sources=%s", e.id.c_str(),
                 e.vmc.in->host.c_str(), static_cast<unsigned>(link->receiver->port()),
                 map.mapped(), e.vmc.sources.empty() ? "loopback" : "configured");
    }
    if (e.vmc.out) {
      auto socket = vmc::UdpSocket::Connect(e.vmc.out->host, e.vmc.out->port, &error);
      if (socket == nullptr) {
        problems->push_back(place + "out: " + error);
        continue;
      }
      auto performer = std::make_unique<vmc::Performer>(link->rig, blend_names);
      link->sender =
          std::make_unique<vmc::PerformerSender>(std::move(socket), std::move(performer));
      log.Printf("posecastd: info vmc_out entity=%s to=%s bones=%d morphs=%zu", e.id.c_str(),
                 e.vmc.out->ToString().c_str(), map.mapped(), blend_names.size());
    }
    live->links_.push_back(std::move(link));
  }
  if (problems->size() != before) return nullptr;
  return live;
}

void VmcLive::Start() {
  for (auto& link : links_) {
    if (link->receiver) link->receiver->Start();
    if (link->sender) link->sender->Start();
  }
}

void VmcLive::OnInput(int64_t tick, int /*advance*/) {
  const int64_t now = engine_->TickStartNs(tick);
  for (auto& lp : links_) {
    Link& link = *lp;
    if (link.receiver == nullptr) continue;
    graph::GraphInstance* instance = engine_->mutable_instance(link.entity_id);
    if (instance == nullptr) continue;  // removed by a reload
    InstanceSink sink(*instance, engine_->mutable_morphs(link.entity_id), puppet_, link.entity_id,
                      tick);
    const int64_t received = link.driver->Apply(link.receiver->Latest(), now, sink);
    if (received != 0) {
      link.applied_ns = received;
      applied_ns_.store(received, std::memory_order_relaxed);
      applied_count_.fetch_add(1, std::memory_order_relaxed);
      applied_tick_.store(tick, std::memory_order_release);
    }
  }
}

void VmcLive::OnEvaluated(int64_t tick, int /*advance*/) {
  for (auto& lp : links_) {
    Link& link = *lp;
    if (link.sender == nullptr) continue;
    const graph::GraphInstance* instance = engine_->mutable_instance(link.entity_id);
    if (instance == nullptr) continue;
    vmc::PerformerFrame& frame = link.sender->back();
    const std::span<const anim::Transform> local = instance->local_pose();
    if (local.size() != frame.local.size()) continue;
    std::copy(local.begin(), local.end(), frame.local.begin());
    const std::span<float> morphs = engine_->mutable_morphs(link.entity_id);
    std::copy_n(morphs.begin(), std::min(morphs.size(), frame.morphs.size()), frame.morphs.begin());
    frame.tick = tick;
    frame.tick_start_ns = engine_->TickStartNs(tick);
    frame.seconds = static_cast<double>(frame.tick_start_ns - engine_->TickStartNs(0)) * 1e-9;
    frame.input_ns = link.applied_ns;
    frame.placement_position = link.placement_position;
    frame.placement_rotation = link.placement_rotation;
    link.sender->Publish();
  }
}

void VmcLive::Stop() {
  for (auto& link : links_) {
    if (link->receiver) link->receiver->Stop();
    if (link->sender) link->sender->Stop();
  }
}

VmcLive::Applied VmcLive::last_applied() const {
  Applied a;
  a.tick = applied_tick_.load(std::memory_order_acquire);
  a.receive_ns = applied_ns_.load(std::memory_order_relaxed);
  a.count = applied_count_.load(std::memory_order_relaxed);
  return a;
}

void VmcLive::set_on_sent(std::function<void(const vmc::PerformerFrame&, size_t)> fn) {
  for (auto& link : links_) {
    if (link->sender) link->sender->set_on_sent(fn);
  }
}

std::vector<uint16_t> VmcLive::input_ports() const {
  std::vector<uint16_t> ports;
  for (const auto& link : links_) {
    if (link->receiver) ports.push_back(link->receiver->port());
  }
  return ports;
}

}  // namespace posecast::daemon
