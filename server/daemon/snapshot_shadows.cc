#include "server/daemon/snapshot_shadows.h"

#include <algorithm>

namespace posecast::daemon {

EngineSnapshot::Entity SnapshotEntity(const Shadow& identity, bool wander,
                                      const graph::GraphInstance& inst) {
  const uint32_t id = identity.id;
  const std::string& name = identity.name;
  const std::string& graph = identity.graph_name;
  const std::string& rig = identity.rig_name;
  const protocol::Placement& placement = identity.placement;
  const uint64_t seed = identity.seed;
  EngineSnapshot::Entity out;
  out.id = id;
  out.rig = rig;
  EntityConfig& c = out.config;
  c.id = name;
  c.graph = graph;
  std::copy(placement.translation, placement.translation + 3, c.position);
  std::copy(placement.rotation, placement.rotation + 4, c.rotation);
  c.scale = placement.scale;
  c.wander = wander;
  c.seed = seed;
  const graph::GraphDef& def = inst.graph();
  for (size_t p = 0; p < def.params.size(); ++p) {
    const graph::ParamSignature& sig = def.params[p].signature;
    // The value set, not the smoothed one on its way there: that is what was asked for.
    const graph::Value& v = inst.param_target(static_cast<int>(p));
    EntityConfig::Param param;
    param.name = sig.name;
    switch (sig.type) {
      case graph::ValueType::kFloat:
        param.number = v.x;
        break;
      case graph::ValueType::kInt:
        param.number = v.i;
        break;
      case graph::ValueType::kBool:
        param.kind = EntityConfig::Param::Kind::kBool;
        param.boolean = v.i != 0;
        break;
      case graph::ValueType::kEnum:
        param.kind = EntityConfig::Param::Kind::kString;
        if (v.i >= 0 && v.i < static_cast<int>(sig.enum_values.size())) {
          param.text = sig.enum_values[static_cast<size_t>(v.i)];
        }
        break;
      case graph::ValueType::kVec2:
        param.kind = EntityConfig::Param::Kind::kVec2;
        param.vec[0] = v.x;
        param.vec[1] = v.y;
        break;
      default:
        continue;  // triggers (and types the state file cannot hold) are not kept
    }
    c.params.push_back(std::move(param));
  }
  // The graph state restores everything the parameters say and more (machine stacks, phases).
  out.graph_state = inst.Snapshot();
  return out;
}
std::optional<EngineSnapshot> ShadowStore::Collect() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!ready_) return std::nullopt;
  EngineSnapshot snap;
  snap.next_id = next_id_;
  snap.tick = tick_;
  for (const auto& s : list_) snap.entities.push_back(SnapshotEntity(*s, s->wander, *s->instance));
  list_.clear();
  ready_ = false;
  return snap;
}

}  // namespace posecast::daemon
