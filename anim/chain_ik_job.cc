#include "anim/chain_ik_job.h"

#include <algorithm>
#include <cmath>

#include "anim/two_bone_ik_job.h"

namespace posecast::anim {
namespace {

constexpr float kEpsilon = 1e-8f;
// Largest turn of one joint in one iteration: keeps each step in the range where the linear
// model is good, so the iteration never overshoots wildly.
constexpr float kMaxStepAngle = 0.5f;

bool Finite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// Rotation by the rotation vector w (axis w/|w|, angle |w|).
glm::quat FromRotationVector(const glm::vec3& w) {
  const float angle = glm::length(w);
  if (!(angle > 1e-12f)) return glm::quat(1, 0, 0, 0);
  const float s = std::sin(0.5f * angle) / angle;
  return glm::quat(std::cos(0.5f * angle), w.x * s, w.y * s, w.z * s);
}

}  // namespace

bool ChainIkJob::Validate() const {
  const size_t count = joints.size();
  if (count < 2 || count > static_cast<size_t>(kMaxChainIkJoints) + 1) return false;
  const size_t n = count - 1;
  if (corrections.size() != n) return false;
  if (!warm_start.empty() && warm_start.size() != n) return false;
  if (!solution.empty() && solution.size() != n) return false;
  for (const glm::mat4& m : joints) {
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 4; ++r) {
        if (!std::isfinite(m[c][r])) return false;
      }
    }
  }
  for (const glm::quat& q : warm_start) {
    const float len2 = glm::dot(q, q);
    if (!std::isfinite(len2) || !(len2 > 1e-12f)) return false;
  }
  if (!Finite(target)) return false;
  if (!(max_iterations >= 0 && max_iterations <= 1000)) return false;
  if (!(tolerance > 0.0f && tolerance <= 1.0f)) return false;
  if (!(damping > 0.0f && damping <= 10.0f)) return false;
  return weight >= 0.0f && weight <= 1.0f;
}

bool ChainIkJob::Run() const {
  if (!Validate()) return false;
  const int n = static_cast<int>(joints.size()) - 1;
  const glm::quat identity(1, 0, 0, 0);
  // Scratch on the stack: positions, bone vectors as given, model rotations, and the model-space
  // rotation delta D_k applied so far to joint k's frame (the pose being solved).
  glm::vec3 p[kMaxChainIkJoints + 1];
  glm::vec3 bone[kMaxChainIkJoints];
  glm::quat rotation[kMaxChainIkJoints];
  glm::quat delta[kMaxChainIkJoints];
  float length = 0.0f;
  for (int k = 0; k < n; ++k) {
    bone[k] = glm::vec3(joints[k + 1][3]) - glm::vec3(joints[k][3]);
    rotation[k] = RotationOf(joints[k]);
    length += glm::length(bone[k]);
  }
  // Warm start: local corrections c_k give D_k = D_{k-1} · R_k · c_k · R_k⁻¹.
  glm::quat parent_delta = identity;
  for (int k = 0; k < n; ++k) {
    if (!warm_start.empty()) {
      const glm::quat c = glm::normalize(warm_start[k]);
      parent_delta = glm::normalize(parent_delta * rotation[k] * c * glm::conjugate(rotation[k]));
    }
    delta[k] = parent_delta;
  }
  p[0] = glm::vec3(joints[0][3]);
  for (int k = 0; k < n; ++k) p[k + 1] = p[k] + delta[k] * bone[k];

  ChainIkResult local_result;
  ChainIkResult& res = result != nullptr ? *result : local_result;
  res = ChainIkResult{};
  const float tolerance_distance = tolerance * length;
  if (length > kEpsilon) {
    const glm::vec3 to_target = target - p[0];
    const float distance = glm::length(to_target);
    if (distance >= length - tolerance_distance && distance > kEpsilon * length) {
      // Unreachable: align every bone with the root -> target ray, root first. Each turn is
      // applied to the joint and everything below it (cumulative).
      res.unreachable = true;
      const glm::vec3 dir = to_target / distance;
      glm::quat applied = identity;
      for (int k = 0; k < n; ++k) {
        const glm::vec3 current = applied * (delta[k] * bone[k]);
        applied = glm::normalize(RotationBetween(current, dir) * applied);
        delta[k] = glm::normalize(applied * delta[k]);
        p[k + 1] = p[k] + delta[k] * bone[k];
      }
    } else {
      const float lambda2 = (damping * length) * (damping * length);
      for (int it = 0; it < max_iterations; ++it) {
        const glm::vec3 e = target - p[n];
        if (glm::length(e) <= tolerance_distance) break;
        // J Jᵀ + λ² I, summed in chain order (fixed order: results are reproducible).
        glm::mat3 m(lambda2);
        for (int k = 0; k < n; ++k) {
          const glm::vec3 r = p[n] - p[k];
          m += glm::mat3(glm::dot(r, r)) - glm::outerProduct(r, r);
        }
        const glm::vec3 y = glm::inverse(m) * e;
        glm::vec3 w[kMaxChainIkJoints];
        float largest = 0.0f;
        for (int k = 0; k < n; ++k) {
          w[k] = glm::cross(p[n] - p[k], y);
          largest = std::max(largest, glm::length(w[k]));
        }
        if (!std::isfinite(largest)) break;
        const float scale = largest > kMaxStepAngle ? kMaxStepAngle / largest : 1.0f;
        glm::quat applied = identity;
        for (int k = 0; k < n; ++k) {
          applied = glm::normalize(FromRotationVector(w[k] * scale) * applied);
          delta[k] = glm::normalize(applied * delta[k]);
          p[k + 1] = p[k] + delta[k] * bone[k];
        }
        res.iterations = it + 1;
      }
    }
  }
  res.error = glm::length(target - p[n]);
  res.reached = res.error <= tolerance_distance;

  // Local corrections c_k = R_k⁻¹ · D_{k-1}⁻¹ · D_k · R_k (D_{-1} = identity).
  parent_delta = identity;
  for (int k = 0; k < n; ++k) {
    glm::quat c = glm::normalize(glm::conjugate(rotation[k]) * glm::conjugate(parent_delta) *
                                 delta[k] * rotation[k]);
    parent_delta = delta[k];
    if (!solution.empty()) solution[k] = c;
    if (weight <= 0.0f) {
      c = identity;
    } else if (weight < 1.0f) {
      c = glm::normalize(glm::slerp(identity, c, weight));
    }
    corrections[k] = c;
  }
  return true;
}

}  // namespace posecast::anim
