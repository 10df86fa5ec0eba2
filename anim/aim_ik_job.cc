#include "anim/aim_ik_job.h"

#include <algorithm>
#include <cmath>

#include "anim/two_bone_ik_job.h"

namespace posecast::anim {
namespace {

bool Finite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

}  // namespace

bool AimIkJob::Validate() const {
  if (joint == nullptr || correction == nullptr) return false;
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) {
      if (!std::isfinite((*joint)[c][r])) return false;
    }
  }
  if (!Finite(forward) || !Finite(target) || !(glm::length(forward) > 1e-8f)) return false;
  if (!(max_angle >= 0.0f && max_angle <= glm::pi<float>())) return false;
  return weight >= 0.0f && weight <= 1.0f;
}

bool AimIkJob::Run() const {
  if (!Validate()) return false;
  *correction = glm::quat(1, 0, 0, 0);
  if (aligned != nullptr) *aligned = false;
  const glm::quat r = RotationOf(*joint);
  const glm::vec3 position((*joint)[3]);
  const glm::vec3 current = r * glm::normalize(forward);
  const glm::vec3 to_target = target - position;
  if (!(glm::length(to_target) > 1e-8f)) return true;
  const glm::quat full = RotationBetween(current, to_target);
  // Angle and axis of the shortest arc; clamp the angle, then weight it. atan2 rather than
  // acos(w): acos loses small angles (w rounds to 1 below ~5e-4 rad).
  const glm::vec3 v(full.x, full.y, full.z);
  const float s = glm::length(v);
  const float angle = 2.0f * std::atan2(s, std::max(full.w, 0.0f));
  if (!(s > 1e-8f)) {
    if (aligned != nullptr) *aligned = true;
    return true;
  }
  const float applied = std::min(angle, max_angle) * weight;
  const glm::quat model_delta = glm::angleAxis(applied, v / s);
  *correction = glm::normalize(glm::inverse(r) * model_delta * r);
  if (aligned != nullptr) {
    const glm::vec3 now = model_delta * current;
    // sin of the remaining angle from the cross product (acos is too coarse near 1).
    const glm::vec3 t = glm::normalize(to_target);
    *aligned = glm::dot(now, t) > 0.0f && glm::length(glm::cross(now, t)) <= 1e-4f;
  }
  return true;
}

}  // namespace posecast::anim
