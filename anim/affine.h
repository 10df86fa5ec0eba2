// Matrix helpers for the per-tick path: products that skip the known zeros of TRS matrices.
#pragma once

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "anim/simd.h"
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

inline bool IsAffine(const glm::mat4& m) {
  return m[0][3] == 0.0f && m[1][3] == 0.0f && m[2][3] == 0.0f && m[3][3] == 1.0f;
}

// a * b for an affine b (last row 0 0 0 1, IsAffine; a is any matrix): the products with b's
// last row are skipped, so each column is ((a0*b.x + a1*b.y) + a2*b.z) (+ a3 for the last one).
// Equal to Multiply up to the sign of zeros.
inline glm::mat4 MultiplyAffine(const glm::mat4& a, const glm::mat4& b) {
  glm::mat4 out;
#if defined(__SSE2__)
  const __m128 a0 = _mm_loadu_ps(&a[0].x);
  const __m128 a1 = _mm_loadu_ps(&a[1].x);
  const __m128 a2 = _mm_loadu_ps(&a[2].x);
  for (int i = 0; i < 4; ++i) {
    const glm::vec4& col = b[i];
    __m128 r = _mm_add_ps(_mm_mul_ps(a0, _mm_set1_ps(col.x)), _mm_mul_ps(a1, _mm_set1_ps(col.y)));
    r = _mm_add_ps(r, _mm_mul_ps(a2, _mm_set1_ps(col.z)));
    if (i == 3) r = _mm_add_ps(r, _mm_loadu_ps(&a[3].x));
    _mm_storeu_ps(&out[i].x, r);
  }
#else
  for (int i = 0; i < 4; ++i) {
    const glm::vec4& col = b[i];
    out[i] = a[0] * col.x + a[1] * col.y + a[2] * col.z;
    if (i == 3) out[i] = out[i] + a[3];
  }
#endif
  return out;
}

// The columns of R(q)·S, R as glm::mat3_cast builds it: c[0..2] = R[0]·sx, c[3..5] = R[1]·sy,
// c[6..8] = R[2]·sz. A template over the number type (anim/simd.h), so LocalToModelJob converts
// four slots at once with the same bits as MultiplyByTrs.
template <class T>
inline void RotationScaleColumns(T x, T y, T z, T w, T sx, T sy, T sz, T c[9]) {
  const T one = simd::Constant<T>(1.0f);
  const T two = simd::Constant<T>(2.0f);
  const T xx = x * x, yy = y * y, zz = z * z;
  const T xy = x * y, xz = x * z, yz = y * z;
  const T wx = w * x, wy = w * y, wz = w * z;
  c[0] = (one - two * (yy + zz)) * sx;
  c[1] = (two * (xy + wz)) * sx;
  c[2] = (two * (xz - wy)) * sx;
  c[3] = (two * (xy - wz)) * sy;
  c[4] = (one - two * (xx + zz)) * sy;
  c[5] = (two * (yz + wx)) * sy;
  c[6] = (two * (xz + wy)) * sz;
  c[7] = (two * (yz - wx)) * sz;
  c[8] = (one - two * (xx + yy)) * sz;
}

// m * ToMatrix(trs) without building the 4x4: ToMatrix(trs) has columns (R·S, 0) and (t, 1), so
// the product's columns are combinations of m's first three columns (plus m's last for the
// translation), each ((m0·x + m1·y) + m2·z); equal to the full product for any m up to the sign
// of zero terms.
inline glm::mat4 MultiplyByTrs(const glm::mat4& m, const Transform& trs) {
  const glm::quat& q = trs.rotation;
  float c[9];
  RotationScaleColumns(q.x, q.y, q.z, q.w, trs.scale.x, trs.scale.y, trs.scale.z, c);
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
  _mm_storeu_ps(&out[0].x, combine(c[0], c[1], c[2]));
  _mm_storeu_ps(&out[1].x, combine(c[3], c[4], c[5]));
  _mm_storeu_ps(&out[2].x, combine(c[6], c[7], c[8]));
  _mm_storeu_ps(&out[3].x, _mm_add_ps(combine(t.x, t.y, t.z), _mm_loadu_ps(&m[3].x)));
#else
  out[0] = m[0] * c[0] + m[1] * c[1] + m[2] * c[2];
  out[1] = m[0] * c[3] + m[1] * c[4] + m[2] * c[5];
  out[2] = m[0] * c[6] + m[1] * c[7] + m[2] * c[8];
  out[3] = m[0] * t.x + m[1] * t.y + m[2] * t.z + m[3];
#endif
  return out;
}

}  // namespace posecast::anim
