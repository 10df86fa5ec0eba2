#include "anim/skeleton.h"

#include <cmath>
#include <string>

namespace posecast::anim {
namespace {

bool IsFinite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

bool IsFinite(const glm::mat4& m) {
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) {
      if (!std::isfinite(m[c][r])) return false;
    }
  }
  return true;
}

std::string At(const char* array, size_t index) {
  return std::string(array) + "[" + std::to_string(index) + "]";
}

}  // namespace

std::string Skeleton::Validate() const {
  const size_t slots = parents.size();
  if (slots > static_cast<size_t>(kMaxSlots)) {
    return "skeleton has " + std::to_string(slots) + " slots, more than the limit " +
           std::to_string(kMaxSlots);
  }
  if (names.size() != slots || source_nodes.size() != slots || rest_pose.size() != slots) {
    return "skeleton per-slot arrays disagree: parents " + std::to_string(slots) + ", names " +
           std::to_string(names.size()) + ", source_nodes " + std::to_string(source_nodes.size()) +
           ", rest_pose " + std::to_string(rest_pose.size());
  }
  for (size_t i = 0; i < slots; ++i) {
    const int parent = parents[i];
    if (parent != kNoParent && (parent < 0 || static_cast<size_t>(parent) >= i)) {
      return At("parents", i) + " = " + std::to_string(parent) +
             ": not kNoParent and not an earlier slot (slots must be parents-first)";
    }
    const Transform& rest = rest_pose[i];
    if (!IsFinite(rest.translation) || !IsFinite(rest.scale)) {
      return At("rest_pose", i) + " (" + names[i] + "): translation or scale is not finite";
    }
    if (!IsUnitRotation(rest.rotation)) {
      return At("rest_pose", i) + " (" + names[i] + "): rotation is not a unit quaternion";
    }
  }
  if (inverse_binds.size() != joint_slots.size()) {
    return "skeleton has " + std::to_string(joint_slots.size()) + " joint slots but " +
           std::to_string(inverse_binds.size()) + " inverse bind matrices";
  }
  for (size_t j = 0; j < joint_slots.size(); ++j) {
    if (joint_slots[j] < 0 || static_cast<size_t>(joint_slots[j]) >= slots) {
      return At("joint_slots", j) + " = " + std::to_string(joint_slots[j]) + " is outside the " +
             std::to_string(slots) + " slots";
    }
    if (!IsFinite(inverse_binds[j])) {
      return At("inverse_binds", j) + " is not finite";
    }
  }
  if (mesh_slot != kNoParent && (mesh_slot < 0 || static_cast<size_t>(mesh_slot) >= slots)) {
    return "mesh_slot = " + std::to_string(mesh_slot) + " is neither kNoParent nor one of the " +
           std::to_string(slots) + " slots";
  }
  for (size_t m = 0; m < rest_morph_weights.size(); ++m) {
    if (!std::isfinite(rest_morph_weights[m]))
      return At("rest_morph_weights", m) + " is not finite";
  }
  return {};
}

}  // namespace posecast::anim
