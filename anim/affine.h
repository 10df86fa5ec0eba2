// Matrix helpers for the per-tick path: products that skip the known zeros of TRS matrices.
#pragma once

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "anim/transform.h"

namespace posecast::anim {

// m * ToMatrix(trs) without building the 4x4: ToMatrix(trs) has columns (R·S, 0) and (t, 1), so
// the product's columns are m's first three columns combined (equal to the full product for any
// m, up to the sign of zero terms).
inline glm::mat4 MultiplyByTrs(const glm::mat4& m, const Transform& trs) {
  const glm::quat& q = trs.rotation;
  const float xx = q.x * q.x, yy = q.y * q.y, zz = q.z * q.z;
  const float xy = q.x * q.y, xz = q.x * q.z, yz = q.y * q.z;
  const float wx = q.w * q.x, wy = q.w * q.y, wz = q.w * q.z;
  // Columns of the rotation matrix, as glm::mat3_cast builds them.
  const glm::vec3 r0(1.0f - 2.0f * (yy + zz), 2.0f * (xy + wz), 2.0f * (xz - wy));
  const glm::vec3 r1(2.0f * (xy - wz), 1.0f - 2.0f * (xx + zz), 2.0f * (yz + wx));
  const glm::vec3 r2(2.0f * (xz + wy), 2.0f * (yz - wx), 1.0f - 2.0f * (xx + yy));
  const glm::vec3 c0 = r0 * trs.scale.x;
  const glm::vec3 c1 = r1 * trs.scale.y;
  const glm::vec3 c2 = r2 * trs.scale.z;
  const glm::vec3& t = trs.translation;
  glm::mat4 out;
  out[0] = m[0] * c0.x + m[1] * c0.y + m[2] * c0.z;
  out[1] = m[0] * c1.x + m[1] * c1.y + m[2] * c1.z;
  out[2] = m[0] * c2.x + m[1] * c2.y + m[2] * c2.z;
  out[3] = m[0] * t.x + m[1] * t.y + m[2] * t.z + m[3];
  return out;
}

}  // namespace posecast::anim
