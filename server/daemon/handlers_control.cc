// Control requests (controllers only): parameters, triggers, entities, overrides, IK targets.
#include <algorithm>
#include <cmath>

#include "server/daemon/session_handlers.h"

namespace posecast::daemon {

using protocol::ErrorCode;
using protocol::MessageType;
using protocol::MessageView;

namespace {

bool SetOrFire(const MessageView& view, HandlerContext& ctx) {
  uint32_t request_id = 0, entity_id = 0;
  std::string name;
  protocol::SetParameter set;
  const bool is_set = view.type == MessageType::kSetParameter;
  if (is_set) {
    if (!ctx.Decode(view, set)) return false;
    request_id = set.request_id;
    entity_id = set.entity_id;
    name = set.name;
  } else {
    protocol::FireTrigger fire;
    if (!ctx.Decode(view, fire)) return false;
    request_id = fire.request_id;
    entity_id = fire.entity_id;
    name = fire.name;
  }
  if (!ctx.MayControl(request_id, "control entities")) return true;
  const CatalogEntity* e = ctx.EntityOrReply(request_id, entity_id);
  if (e == nullptr) return true;
  const int param = e->def->FindParam(name);
  if (param < 0) {
    ctx.ReplyError(request_id, is_set ? ErrorCode::kUnknownParameter : ErrorCode::kUnknownTrigger,
                   "graph '" + e->graph + "' has no parameter '" + name + "'");
    return true;
  }
  const graph::ParamSignature& sig = e->def->params[static_cast<size_t>(param)].signature;
  Command c;
  c.session_id = ctx.session_id;
  c.entity_id = entity_id;
  c.param = param;
  if (is_set) {
    std::string why;
    if (!ToGraphValue(sig, set.value, &c.value, &why)) {
      ctx.ReplyError(request_id, ErrorCode::kBadValue, why);
      return true;
    }
    c.kind = Command::Kind::kSetParam;
  } else {
    if (sig.type != graph::ValueType::kTrigger) {
      ctx.ReplyError(request_id, ErrorCode::kUnknownTrigger, "'" + name + "' is not a trigger");
      return true;
    }
    c.kind = Command::Kind::kFire;
  }
  ctx.services.engine.Push(std::move(c));
  ctx.ReplyOk(request_id);
  return true;
}

bool Create(const MessageView& view, HandlerContext& ctx) {
  protocol::EntityCreate m;
  if (!ctx.Decode(view, m)) return false;
  if (!ctx.MayControl(m.request_id, "create entities")) return true;
  EntityConfig config;
  config.id = m.name;
  config.graph = m.graph;
  std::copy(m.placement.translation, m.placement.translation + 3, config.position);
  std::copy(m.placement.rotation, m.placement.rotation + 4, config.rotation);
  config.scale = m.placement.scale;
  if (!std::isfinite(config.position[0]) || !std::isfinite(config.position[1]) ||
      !std::isfinite(config.position[2])) {
    ctx.ReplyError(m.request_id, ErrorCode::kBadValue, "placement translation is not finite");
    return true;
  }
  CreateOptions options;
  options.rig = m.rig;  // empty: the graph's rig
  // Built here on the I/O thread (instance, buffers, catalog); the tick only inserts it.
  const CreateResult r = ctx.services.engine.Create(config, options);
  if (r.id == 0) {
    ctx.ReplyError(m.request_id, r.code, r.error);
    return true;
  }
  ctx.services.log.Printf("posecastd: info entity_created id=%u name=%s graph=%s session=%llu",
                          r.id, config.id.c_str(), config.graph.c_str(),
                          static_cast<unsigned long long>(ctx.session_id));
  protocol::EntityCreated created;
  created.request_id = m.request_id;
  created.entity_id = r.id;
  ctx.Reply(created);
  return true;
}

bool Destroy(const MessageView& view, HandlerContext& ctx) {
  protocol::EntityDestroy m;
  if (!ctx.Decode(view, m)) return false;
  if (!ctx.MayControl(m.request_id, "destroy entities")) return true;
  if (!ctx.services.engine.DestroyEntity(m.entity_id)) {
    ctx.ReplyError(m.request_id, ErrorCode::kUnknownEntity,
                   "no entity " + std::to_string(m.entity_id));
    return true;
  }
  ctx.services.log.Printf("posecastd: info entity_destroyed id=%u session=%llu", m.entity_id,
                          static_cast<unsigned long long>(ctx.session_id));
  ctx.ReplyOk(m.request_id);
  return true;
}

bool JointOverride(const MessageView& view, HandlerContext& ctx) {
  protocol::SetJointOverride m;
  if (!ctx.Decode(view, m)) return false;
  if (!ctx.MayControl(m.request_id, "control entities")) return true;
  const CatalogEntity* e = ctx.EntityOrReply(m.request_id, m.entity_id);
  if (e == nullptr) return true;
  // Joints by skeleton slot name (the index GraphInstance::SetJointOverride takes).
  const std::vector<std::string>& names = e->def->rig->skeleton.names;
  const auto it = std::find(names.begin(), names.end(), m.joint);
  if (it == names.end()) {
    ctx.ReplyError(m.request_id, ErrorCode::kUnknownJoint,
                   "rig '" + e->rig + "' has no joint '" + m.joint + "'");
    return true;
  }
  Command c;
  c.session_id = ctx.session_id;
  c.entity_id = m.entity_id;
  c.param = static_cast<int>(it - names.begin());
  if (m.enabled) {
    if (!std::isfinite(m.translation[0]) || !std::isfinite(m.translation[1]) ||
        !std::isfinite(m.translation[2]) || !(m.weight >= 0.0f && m.weight <= 1.0f)) {
      ctx.ReplyError(m.request_id, ErrorCode::kBadValue,
                     "override translation or weight out of range");
      return true;
    }
    c.kind = Command::Kind::kSetJointOverride;
    c.rotation =
        glm::normalize(glm::quat(m.rotation[3], m.rotation[0], m.rotation[1], m.rotation[2]));
    c.translation = glm::vec3(m.translation[0], m.translation[1], m.translation[2]);
    c.has_translation = m.has_translation;
    c.model_space = m.space == protocol::OverrideSpace::kModel;
    c.weight = m.weight;
  } else {
    c.kind = Command::Kind::kClearJointOverride;
  }
  ctx.services.engine.Push(std::move(c));
  ctx.ReplyOk(m.request_id);
  return true;
}

bool IkTarget(const MessageView& view, HandlerContext& ctx) {
  protocol::SetIkTarget m;
  if (!ctx.Decode(view, m)) return false;
  if (!ctx.MayControl(m.request_id, "control entities")) return true;
  const CatalogEntity* e = ctx.EntityOrReply(m.request_id, m.entity_id);
  if (e == nullptr) return true;
  const int slot = FindTargetSlot(*e->def, m.chain);
  if (slot < 0) {
    ctx.ReplyError(m.request_id, ErrorCode::kUnknownJoint,
                   "graph '" + e->graph + "' declares no IK target '" + m.chain + "'");
    return true;
  }
  Command c;
  c.session_id = ctx.session_id;
  c.entity_id = m.entity_id;
  c.param = slot;
  if (m.enabled) {
    if (!std::isfinite(m.target[0]) || !std::isfinite(m.target[1]) || !std::isfinite(m.target[2]) ||
        !(m.weight >= 0.0f && m.weight <= 1.0f)) {
      ctx.ReplyError(m.request_id, ErrorCode::kBadValue, "IK target or weight out of range");
      return true;
    }
    // World space on the wire, model space in the graph: undo the entity's placement.
    const glm::vec4 model =
        glm::inverse(e->placement_matrix) * glm::vec4(m.target[0], m.target[1], m.target[2], 1.0f);
    c.kind = Command::Kind::kSetTarget;
    c.target = glm::vec3(model);
    c.weight = m.weight;
  } else {
    c.kind = Command::Kind::kClearTarget;
  }
  ctx.services.engine.Push(std::move(c));
  ctx.ReplyOk(m.request_id);
  return true;
}

}  // namespace

bool HandleControl(const MessageView& view, HandlerContext& ctx) {
  switch (view.type) {
    case MessageType::kSetParameter:
    case MessageType::kFireTrigger:
      return SetOrFire(view, ctx);
    case MessageType::kEntityCreate:
      return Create(view, ctx);
    case MessageType::kEntityDestroy:
      return Destroy(view, ctx);
    case MessageType::kSetJointOverride:
      return JointOverride(view, ctx);
    case MessageType::kSetIkTarget:
      return IkTarget(view, ctx);
    default:
      return true;
  }
}

}  // namespace posecast::daemon
