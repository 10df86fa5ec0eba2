#include "anim/two_bone_ik_job.h"

#include <algorithm>
#include <cmath>

namespace posecast::anim {
namespace {

constexpr float kEpsilon = 1e-8f;

bool Finite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

bool Finite(const glm::mat4& m) {
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) {
      if (!std::isfinite(m[c][r])) return false;
    }
  }
  return true;
}

// Any unit vector perpendicular to v (v need not be normalised, must be non-zero).
glm::vec3 AnyPerpendicular(const glm::vec3& v) {
  const glm::vec3 a = std::fabs(v.x) < 0.6f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
  return glm::normalize(glm::cross(v, a));
}

// The component of v perpendicular to unit u, or zero.
glm::vec3 Perpendicular(const glm::vec3& v, const glm::vec3& u) { return v - u * glm::dot(v, u); }

glm::quat Weighted(const glm::quat& q, float weight) {
  if (weight >= 1.0f) return q;
  return glm::normalize(glm::slerp(glm::quat(1, 0, 0, 0), q, weight));
}

}  // namespace

glm::quat RotationBetween(const glm::vec3& from, const glm::vec3& to) {
  const float lf = glm::length(from), lt = glm::length(to);
  if (!(lf > kEpsilon) || !(lt > kEpsilon)) return glm::quat(1, 0, 0, 0);
  const glm::vec3 f = from / lf, t = to / lt;
  const float d = glm::dot(f, t);
  if (d < -0.999999f) return glm::angleAxis(glm::pi<float>(), AnyPerpendicular(f));
  const glm::vec3 c = glm::cross(f, t);
  return glm::normalize(glm::quat(1.0f + d, c.x, c.y, c.z));
}

glm::quat RotationOf(const glm::mat4& m) {
  glm::mat3 r(m);
  for (int c = 0; c < 3; ++c) {
    const float l = glm::length(r[c]);
    r[c] = l > kEpsilon ? r[c] / l : glm::vec3(0.0f);
  }
  return glm::normalize(glm::quat_cast(r));
}

bool TwoBoneIkJob::Validate() const {
  if (start_joint == nullptr || mid_joint == nullptr || end_joint == nullptr) return false;
  if (start_correction == nullptr || mid_correction == nullptr) return false;
  if (!Finite(*start_joint) || !Finite(*mid_joint) || !Finite(*end_joint)) return false;
  if (!Finite(target) || !Finite(pole)) return false;
  if (!(soften > 0.0f && soften <= 1.0f)) return false;
  if (!(weight >= 0.0f && weight <= 1.0f)) return false;
  return true;
}

bool TwoBoneIkJob::Run() const {
  if (!Validate()) return false;
  const glm::quat identity(1, 0, 0, 0);
  *start_correction = identity;
  *mid_correction = identity;
  const glm::vec3 a((*start_joint)[3]), b((*mid_joint)[3]), c((*end_joint)[3]);
  const float l1 = glm::length(b - a), l2 = glm::length(c - b);
  const float reach_max = l1 + l2;
  const float tolerance = 1e-4f * reach_max;
  if (reached != nullptr) *reached = glm::length(c - target) <= tolerance;
  if (!(l1 > kEpsilon) || !(l2 > kEpsilon)) return true;  // nothing can bend

  // Direction to the target; a target on the start joint keeps the current direction.
  const glm::vec3 to_target = target - a;
  const float distance = glm::length(to_target);
  glm::vec3 dir;
  if (distance > kEpsilon * reach_max) {
    dir = to_target / distance;
  } else {
    const glm::vec3 current = c - a;
    dir = glm::length(current) > kEpsilon * reach_max ? glm::normalize(current)
                                                      : glm::normalize(b - a);
  }

  // Distance the end will be placed at: soft near full extension, then clamped to the reach.
  float d = distance;
  const float soft_start = soften * reach_max;
  if (soften < 1.0f && d > soft_start) {
    const float band = reach_max - soft_start;
    d = soft_start + band * (1.0f - std::exp(-(d - soft_start) / band));
  }
  const float reach_min = std::fabs(l1 - l2);
  d = std::clamp(d, reach_min, reach_max);

  // Bend plane: towards the pole, else the current bend, else any.
  glm::vec3 bend = Perpendicular(pole - a, dir);
  if (!(glm::length(bend) > 1e-5f * reach_max)) bend = Perpendicular(b - a, dir);
  bend = glm::length(bend) > 1e-5f * reach_max ? glm::normalize(bend) : AnyPerpendicular(dir);

  // Law of cosines for the angle at the start joint.
  const float cos_start =
      d > kEpsilon ? std::clamp((l1 * l1 + d * d - l2 * l2) / (2.0f * l1 * d), -1.0f, 1.0f) : 1.0f;
  const float sin_start = std::sqrt(std::max(0.0f, 1.0f - cos_start * cos_start));
  const glm::vec3 new_b = a + l1 * (cos_start * dir + sin_start * bend);
  const glm::vec3 new_c = a + d * dir;

  // Model-space deltas, then into each joint's local frame.
  const glm::quat q1 = RotationBetween(b - a, new_b - a);
  const glm::quat q2 = RotationBetween(q1 * (c - b), new_c - new_b);
  const glm::quat ra = RotationOf(*start_joint);
  const glm::quat rb = q1 * RotationOf(*mid_joint);
  *start_correction = Weighted(glm::normalize(glm::inverse(ra) * q1 * ra), weight);
  *mid_correction = Weighted(glm::normalize(glm::inverse(rb) * q2 * rb), weight);
  if (reached != nullptr && weight >= 1.0f) *reached = glm::length(new_c - target) <= tolerance;
  return true;
}

}  // namespace posecast::anim
