#include "server/daemon/commands.h"

#include <cmath>

namespace posecast::daemon {

void ApplyEntityInput(graph::GraphInstance& instance, const Command& c) {
  switch (c.kind) {
    case Command::Kind::kSetParam:
      instance.SetParam(c.param, c.value);
      break;
    case Command::Kind::kFire:
      instance.Fire(c.param);
      break;
    case Command::Kind::kSetJointOverride: {
      graph::JointOverride o;
      o.rotation = c.rotation;
      o.translation = c.translation;
      o.has_translation = c.has_translation;
      o.model_space = c.model_space;
      o.weight = c.weight;
      instance.SetJointOverride(c.param, o);
      break;
    }
    case Command::Kind::kClearJointOverride:
      if (c.param < 0) {
        instance.ClearJointOverrides();
      } else {
        instance.ClearJointOverride(c.param);
      }
      break;
    case Command::Kind::kSetTarget: {
      // The target is in the entity's placement frame; the graph's model frame has moved on
      // from there by the root motion accumulated so far.
      const glm::vec4 model =
          glm::inverse(anim::ToMatrix(instance.placement())) * glm::vec4(c.target, 1.0f);
      instance.SetTarget(c.param, glm::vec3(model), c.weight);
      break;
    }
    case Command::Kind::kClearTarget:
      instance.ClearTarget(c.param);
      break;
    default:
      break;
  }
}

bool ToGraphValue(const graph::ParamSignature& param, const protocol::ParamValue& in,
                  graph::Value* out, std::string* error) {
  using graph::ValueType;
  using protocol::ParamType;
  graph::Value v;
  auto finite = [](float f) { return std::isfinite(f); };
  switch (param.type) {
    case ValueType::kFloat:
      if (in.type == ParamType::kFloat && finite(in.f[0]))
        v.x = in.f[0];
      else if (in.type == ParamType::kInt)
        v.x = static_cast<float>(in.i);
      else
        break;
      *out = v;
      return true;
    case ValueType::kInt:
      if (in.type == ParamType::kInt)
        v.i = in.i;
      else if (in.type == ParamType::kFloat && finite(in.f[0]) &&
               std::nearbyint(in.f[0]) == in.f[0] && std::fabs(in.f[0]) < 2e9f)
        v.i = static_cast<int32_t>(in.f[0]);
      else
        break;
      *out = v;
      return true;
    case ValueType::kBool:
      if (in.type != ParamType::kBool) break;
      v.i = in.b ? 1 : 0;
      *out = v;
      return true;
    case ValueType::kEnum:
      if (in.type == ParamType::kEnum) {
        for (size_t k = 0; k < param.enum_values.size(); ++k) {
          if (param.enum_values[k] == in.enum_name) {
            v.i = static_cast<int32_t>(k);
            *out = v;
            return true;
          }
        }
        *error = "'" + in.enum_name + "' is not a value of enum parameter '" + param.name + "'";
        return false;
      }
      break;
    case ValueType::kVec2:
      if (in.type != ParamType::kVec2 || !finite(in.f[0]) || !finite(in.f[1])) break;
      v.x = in.f[0];
      v.y = in.f[1];
      *out = v;
      return true;
    case ValueType::kTrigger:
      *error = "'" + param.name + "' is a trigger: fire it instead of setting it";
      return false;
    case ValueType::kVec3:
      if (in.type != ParamType::kVec3 || !finite(in.f[0]) || !finite(in.f[1]) || !finite(in.f[2]))
        break;
      v.x = in.f[0];
      v.y = in.f[1];
      v.z = in.f[2];
      *out = v;
      return true;
  }
  *error = "value does not fit parameter '" + param.name + "' of type " +
           std::string(graph::ToString(param.type));
  return false;
}

int FindTargetSlot(const graph::GraphDef& def, std::string_view name) {
  // Same lookup as GraphInstance::FindTarget, on the shared definition (the I/O thread has no
  // instance to ask).
  for (size_t i = 0; i < def.target_slots.size(); ++i) {
    if (def.target_slots[i] == name) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace posecast::daemon
