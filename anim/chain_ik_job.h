// Iterative IK for chains of any length (spine, tail, arm with clavicle): damped least squares.
#pragma once

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>
#include <span>

namespace posecast::anim {

// Rotating joints a chain may have (the end effector not counted); the job's scratch is fixed.
inline constexpr int kMaxChainIkJoints = 16;

struct ChainIkResult {
  int iterations = 0;        // solver iterations run (0: already there, straightened or weight 0)
  float error = 0.0f;        // distance end -> target after the solve (before weighting)
  bool reached = false;      // error <= tolerance * chain length
  bool unreachable = false;  // target at or beyond the chain length: the chain was straightened
};

// joints: model-space matrices (uniform scale only) of the chain, root first, each joint a
// descendant of the one before (usually its child); the last one is the end effector, which is
// moved but not rotated. n = joints.size() - 1 joints rotate, 1 <= n <= kMaxChainIkJoints.
//
// The solve finds joint rotations p minimising |S(p)·v_s − v_w|², v_s the end effector in the
// chain's own frames, S(p) the chain's transform to model space, v_w the target, by damped least
// squares (Levenberg–Marquardt on the 3n rotation parameters): per iteration with e the end's
// error and r_k the vector from joint k to the end, J Jᵀ = Σ_k (|r_k|² I − r_k r_kᵀ), y = (J Jᵀ +
// λ² I)⁻¹ e and joint k turns by the rotation vector r_k × y (steps larger than 0.5 rad are
// scaled down). λ = damping · chain length keeps it finite and smooth near singular (straight)
// poses. It stops when |e| <= tolerance · chain length or after max_iterations, so the cost per
// call is bounded by max_iterations · O(n). A target at or beyond the chain's length (within the
// tolerance) is unreachable: the chain is turned, joint by joint from the root, to point
// straight at it (exact, no iteration).
//
// warm_start (optional, n quaternions): corrections of a previous solve to start from (e.g. last
// tick's `solution`), which makes the solver converge in fewer iterations and stay on the same
// branch from frame to frame. solution (optional, n): the full-weight corrections, for the next
// warm start. corrections (n): the output, slerped from identity by weight; multiply each onto
// its joint's local rotation (local.rotation = local.rotation * correction) and the end reaches
// the target. warm_start may alias solution or corrections.
//
// Degenerate inputs (zero-length bones, every bone zero, target on the root) give finite
// results. Validate fails on a wrong joint count, spans of the wrong size, non-finite inputs,
// max_iterations outside [0, 1000], tolerance outside (0, 1], damping outside (0, 10] or
// weight outside [0, 1]. Run does not allocate.
struct ChainIkJob {
  std::span<const glm::mat4> joints;
  glm::vec3 target{0.0f};
  std::span<const glm::quat> warm_start;  // empty: start from the given pose
  int max_iterations = 16;
  float tolerance = 1e-4f;  // relative to the chain length
  float damping = 0.05f;    // relative to the chain length
  float weight = 1.0f;

  std::span<glm::quat> corrections;
  std::span<glm::quat> solution;    // optional
  ChainIkResult* result = nullptr;  // optional

  bool Validate() const;
  bool Run() const;
};

}  // namespace posecast::anim
