// Aim / look-at on one joint: turns a chosen local axis of the joint towards a target.
#pragma once

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace posecast::anim {

// joint: the joint's model-space matrix (uniform scale only). forward: the joint-local axis that
// should point at the target (e.g. +Z of a head, any non-zero length). The correction is the
// shortest-arc turn of that axis onto the direction joint -> target, its angle clamped to
// max_angle (radians, in [0, pi]; the limit is measured from the animated pose, so the look-at
// never turns the joint further than that from what the clip does), then scaled by weight.
// Run writes the local-space correction (local.rotation = local.rotation * correction) and,
// optionally, whether the axis now points at the target within 1e-4 rad. A target on the joint
// gives identity. Validate fails on null pointers, non-finite inputs, a zero forward axis,
// max_angle outside [0, pi] or weight outside [0, 1]. Run does not allocate.
struct AimIkJob {
  const glm::mat4* joint = nullptr;
  glm::vec3 forward{0.0f, 0.0f, 1.0f};
  glm::vec3 target{0.0f};
  float max_angle = glm::pi<float>();
  float weight = 1.0f;

  glm::quat* correction = nullptr;
  bool* aligned = nullptr;

  bool Validate() const;
  bool Run() const;
};

}  // namespace posecast::anim
