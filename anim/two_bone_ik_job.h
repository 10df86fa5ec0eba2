// Analytic two-bone IK (shoulder-elbow-hand, hip-knee-foot) with a pole and a soft limit.
#pragma once

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace posecast::anim {

// Inputs are model-space matrices of three joints where mid is a descendant of start and end a
// descendant of mid (usually parent-child-grandchild), and a target and pole in the same space.
// Run computes local-space rotation corrections: multiply them onto the joints' local rotations
// (local.rotation = local.rotation * start_correction, likewise mid) and the end joint reaches
// the target: exactly (to float rounding) when |target - start| lies in
// [|l1 - l2|, soften * (l1 + l2)], l1 = |mid - start|, l2 = |end - mid|; otherwise the chain
// points straight at the target and stops at the nearest reachable distance.
// - pole: a model-space point; the mid joint bends towards it, in the plane of start, target
//   and pole. When the pole is on the start-target line, the current bend plane is kept.
// - soften in (0, 1]: reach distances past soften * (l1 + l2) are eased exponentially towards
//   full extension instead of snapping straight (no knee pop); 1 turns it off.
// - weight in [0, 1]: corrections are slerped from identity.
// Degenerate inputs (target on the start joint, zero-length bones, pole on the line) give
// finite results: identity or the nearest well-defined solution, never NaN.
// Joint matrices may carry uniform scale only. Validate fails on null matrices, non-finite
// inputs, soften outside (0, 1] or weight outside [0, 1]. Run does not allocate.
struct TwoBoneIkJob {
  const glm::mat4* start_joint = nullptr;
  const glm::mat4* mid_joint = nullptr;
  const glm::mat4* end_joint = nullptr;
  glm::vec3 target{0.0f};
  glm::vec3 pole{0.0f, 0.0f, 1.0f};
  float soften = 1.0f;
  float weight = 1.0f;

  // Outputs.
  glm::quat* start_correction = nullptr;
  glm::quat* mid_correction = nullptr;
  bool* reached = nullptr;  // optional: end within 1e-4 of the chain length of the target

  bool Validate() const;
  bool Run() const;
};

// Shortest-arc rotation taking direction `from` onto direction `to` (any lengths > 0). Opposite
// directions turn about an axis perpendicular to `from`; zero vectors give identity.
glm::quat RotationBetween(const glm::vec3& from, const glm::vec3& to);

// Rotation part of a model matrix with uniform (or no) scale.
glm::quat RotationOf(const glm::mat4& m);

}  // namespace posecast::anim
