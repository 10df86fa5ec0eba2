// Matrix helpers for the per-tick path: products that skip the known zeros of TRS matrices.
#pragma once

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "anim/transform.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace posecast::anim {

// a * b, evaluated per element as ((a0*b.x + a1*b.y) + a2*b.z) + a3*b.w like glm's operator*
// (so the SSE2 and portable forms agree bit for bit).
inline glm::mat4 Multiply(const glm::mat4& a, const glm::mat4& b) {
#if defined(__SSE2__)
  const __m128 a0 = _mm_loadu_ps(&a[0].x);
  const __m128 a1 = _mm_loadu_ps(&a[1].x);
  const __m128 a2 = _mm_loadu_ps(&a[2].x);
  const __m128 a3 = _mm_loadu_ps(&a[3].x);
  glm::mat4 out;
  for (int i = 0; i < 4; ++i) {
    const glm::vec4& col = b[i];
    __m128 r = _mm_add_ps(_mm_mul_ps(a0, _mm_set1_ps(col.x)), _mm_mul_ps(a1, _mm_set1_ps(col.y)));
    r = _mm_add_ps(r, _mm_mul_ps(a2, _mm_set1_ps(col.z)));
    r = _mm_add_ps(r, _mm_mul_ps(a3, _mm_set1_ps(col.w)));
    _mm_storeu_ps(&out[i].x, r);
  }
  return out;
#else
  return a * b;
#endif
}

// m * ToMatrix(trs) without building the 4x4: ToMatrix(trs) has columns (R·S, 0) and (t, 1), so
// the product's columns are combinations of m's first three columns (plus m's last for the
// translation); equal to the full product for any m up to the sign of zero terms.
inline glm::mat4 MultiplyByTrs(const glm::mat4& m, const Transform& trs) {
  const glm::quat& q = trs.rotation;
  const float xx = q.x * q.x, yy = q.y * q.y, zz = q.z * q.z;
  const float xy = q.x * q.y, xz = q.x * q.z, yz = q.y * q.z;
  const float wx = q.w * q.x, wy = q.w * q.y, wz = q.w * q.z;
  // Columns of the rotation matrix, as glm::mat3_cast builds them, times the scale.
  const float sx = trs.scale.x, sy = trs.scale.y, sz = trs.scale.z;
  const float c0[3] = {(1.0f - 2.0f * (yy + zz)) * sx, (2.0f * (xy + wz)) * sx,
                       (2.0f * (xz - wy)) * sx};
  const float c1[3] = {(2.0f * (xy - wz)) * sy, (1.0f - 2.0f * (xx + zz)) * sy,
                       (2.0f * (yz + wx)) * sy};
  const float c2[3] = {(2.0f * (xz + wy)) * sz, (2.0f * (yz - wx)) * sz,
                       (1.0f - 2.0f * (xx + yy)) * sz};
  const glm::vec3& t = trs.translation;
  glm::mat4 out;
#if defined(__SSE2__)
  const __m128 m0 = _mm_loadu_ps(&m[0].x);
  const __m128 m1 = _mm_loadu_ps(&m[1].x);
  const __m128 m2 = _mm_loadu_ps(&m[2].x);
  const auto combine = [&](float x, float y, float z) {
    return _mm_add_ps(_mm_add_ps(_mm_mul_ps(m0, _mm_set1_ps(x)), _mm_mul_ps(m1, _mm_set1_ps(y))),
                      _mm_mul_ps(m2, _mm_set1_ps(z)));
  };
  _mm_storeu_ps(&out[0].x, combine(c0[0], c0[1], c0[2]));
  _mm_storeu_ps(&out[1].x, combine(c1[0], c1[1], c1[2]));
  _mm_storeu_ps(&out[2].x, combine(c2[0], c2[1], c2[2]));
  _mm_storeu_ps(&out[3].x, _mm_add_ps(combine(t.x, t.y, t.z), _mm_loadu_ps(&m[3].x)));
#else
  out[0] = m[0] * c0[0] + m[1] * c0[1] + m[2] * c0[2];
  out[1] = m[0] * c1[0] + m[1] * c1[1] + m[2] * c1[2];
  out[2] = m[0] * c2[0] + m[1] * c2[1] + m[2] * c2[2];
  out[3] = m[0] * t.x + m[1] * t.y + m[2] * t.z + m[3];
#endif
  return out;
}

}  // namespace posecast::anim
