#include "anim/transform.h"

#include <cmath>

namespace posecast::anim {

glm::mat4 ToMatrix(const Transform& t) {
  const glm::mat3 r = glm::mat3_cast(t.rotation);
  glm::mat4 m(1.0f);
  m[0] = glm::vec4(r[0] * t.scale.x, 0.0f);
  m[1] = glm::vec4(r[1] * t.scale.y, 0.0f);
  m[2] = glm::vec4(r[2] * t.scale.z, 0.0f);
  m[3] = glm::vec4(t.translation, 1.0f);
  return m;
}

bool IsUnitRotation(const glm::quat& q) {
  const float length2 = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
  return std::isfinite(length2) && std::fabs(length2 - 1.0f) <= kUnitRotationTolerance;
}

}  // namespace posecast::anim
