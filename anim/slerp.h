// Exact spherical linear interpolation of unit quaternions, the short way, made cheap.
// Used by sampling (LINEAR rotation keys) and blending (the 2-way rule and additive layers).
//
// slerp(a, b, u) = sin((1-u)θ)/sin θ · a + sin(uθ)/sin θ · b', with b' = ±b on a's hemisphere and
// cos θ = |a·b|. Instead of libm's acosf/sinf this evaluates θ and the two sines with fixed
// polynomials on the only ranges slerp needs (θ in [0, π/2], arguments in [0, π/2]): the
// result is the slerp formula to within float rounding (max error about 4e-7 against a
// double-precision reference, see tests/anim/sampling_job_test.cc), and it is bit-identical on
// every platform because it uses only +, *, / and sqrt (no libm, no fused multiply-add).
// When θ < ~1e-3 rad the quaternions are treated as equal and a normalised lerp is used (its
// difference from slerp there is below 1e-10).
#pragma once

#include <cmath>
#include <glm/gtc/quaternion.hpp>
#include <type_traits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace posecast::anim {
namespace slerp_detail {

// The slerp arithmetic is written once, as a template over the number type: float for single
// slerps, F4 (four SSE lanes) for batches. Both evaluate the same operations in the same order,
// so batched and single results are bit-identical.
inline float Select(bool mask, float if_true, float if_false) { return mask ? if_true : if_false; }
inline float Sqrt(float x) { return std::sqrt(x); }

#if defined(__SSE2__)
struct F4 {
  __m128 v;
};
struct M4 {
  __m128 v;  // all-ones lanes are true
};
inline F4 operator+(F4 a, F4 b) { return {_mm_add_ps(a.v, b.v)}; }
inline F4 operator-(F4 a, F4 b) { return {_mm_sub_ps(a.v, b.v)}; }
inline F4 operator*(F4 a, F4 b) { return {_mm_mul_ps(a.v, b.v)}; }
inline F4 operator/(F4 a, F4 b) { return {_mm_div_ps(a.v, b.v)}; }
inline M4 operator<(F4 a, F4 b) { return {_mm_cmplt_ps(a.v, b.v)}; }
inline M4 operator>(F4 a, F4 b) { return {_mm_cmpgt_ps(a.v, b.v)}; }
inline F4 Select(M4 m, F4 if_true, F4 if_false) {
  return {_mm_or_ps(_mm_and_ps(m.v, if_true.v), _mm_andnot_ps(m.v, if_false.v))};
}
inline F4 Sqrt(F4 x) { return {_mm_sqrt_ps(x.v)}; }
#endif

template <class T>
inline T Constant(float c) {
#if defined(__SSE2__)
  if constexpr (std::is_same_v<T, F4>) {
    return F4{_mm_set1_ps(c)};
  } else
#endif
  {
    return T(c);
  }
}

// acos(x) = sqrt(1-x) * AcosPolynomial(x) for x in [0, 1], Abramowitz & Stegun 4.4.46
// (|error| <= 2e-8).
template <class T>
inline T AcosPolynomial(T x) {
  const auto c = [](float k) { return Constant<T>(k); };
  return c(1.5707963050f) +
         x * (c(-0.2145988016f) +
              x * (c(0.0889789874f) +
                   x * (c(-0.0501743046f) +
                        x * (c(0.0308918810f) +
                             x * (c(-0.0170881256f) +
                                  x * (c(0.0066700901f) + x * c(-0.0012624911f)))))));
}

// sin(x) for x in [-π/2, π/2]: Taylor series to x^11 (truncation error below 6e-8, half a
// float ulp at 1).
template <class T>
inline T SinHalfPi(T x) {
  const auto c = [](float k) { return Constant<T>(k); };
  const T x2 = x * x;
  return x * (c(1.0f) + x2 * (c(-1.0f / 6.0f) +
                              x2 * (c(1.0f / 120.0f) + x2 * (c(-1.0f / 5040.0f) +
                                                             x2 * (c(1.0f / 362880.0f) +
                                                                   x2 * c(-1.0f / 39916800.0f))))));
}

// Below this cos θ the angle is large enough for the sine ratio (θ > ~1e-3 rad).
inline constexpr float kNearlyEqualCos = 0.9999995f;

// One slerp (or one per lane), branch-free: every lane evaluates the trigonometric path on a
// finite argument, and nearly equal lanes then select normalised-lerp weights instead.
// Returns the nearly-equal mask: only those lanes need NormalizeLanes.
template <class T>
inline auto SlerpLaneUnnormalized(const T a[4], const T b[4], T u, T out[4]) {
  const T one = Constant<T>(1.0f);
  const T cos_ab = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  const T sign = Select(cos_ab < Constant<T>(0.0f), Constant<T>(-1.0f), one);
  const T d = cos_ab * sign;
  const auto nearly_equal = d > Constant<T>(kNearlyEqualCos);
  const T dc = Select(nearly_equal, Constant<T>(kNearlyEqualCos), d);
  const T root = Sqrt(one - dc);  // 1-dc is exact for dc in [0.5, 1]
  const T theta = root * AcosPolynomial(dc);
  const T inv_sin_theta = one / (root * Sqrt(one + dc));
  const T wa_trig = SinHalfPi((one - u) * theta) * inv_sin_theta;
  const T wb_trig = SinHalfPi(u * theta) * inv_sin_theta;
  const T wa = Select(nearly_equal, one - u, wa_trig);
  const T wb = Select(nearly_equal, u, wb_trig) * sign;
  for (int c = 0; c < 4; ++c) out[c] = wa * a[c] + wb * b[c];
  return nearly_equal;
}

// Normalises the lanes selected by `mask` (the lerp lanes) and leaves the others bit for bit
// (q * 1 is exact).
template <class T, class Mask>
inline void NormalizeLanes(Mask mask, T q[4]) {
  const T one = Constant<T>(1.0f);
  const T inv_length = one / Sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  const T scale = Select(mask, inv_length, one);
  for (int c = 0; c < 4; ++c) q[c] = q[c] * scale;
}

template <class T>
inline void SlerpLane(const T a[4], const T b[4], T u, T out[4]) {
  NormalizeLanes(SlerpLaneUnnormalized(a, b, u, out), out);
}

#if defined(__SSE2__)
// Batched form: the normalisation is skipped when no lane needs it (the usual case), with the
// same results as SlerpLane.
inline void SlerpLaneSkipNormalize(const F4 a[4], const F4 b[4], F4 u, F4 out[4]) {
  const M4 nearly_equal = SlerpLaneUnnormalized(a, b, u, out);
  if (_mm_movemask_ps(nearly_equal.v) != 0) NormalizeLanes(nearly_equal, out);
}
#endif

}  // namespace slerp_detail

// slerp(a, b, u) the short way (b is negated when a·b < 0). a, b unit; u in [0, 1] (u = 0 gives
// a, u = 1 gives ±b up to rounding).
inline glm::quat SlerpShortWay(const glm::quat& a, const glm::quat& b, float u) {
  const float qa[4] = {a.x, a.y, a.z, a.w};
  const float qb[4] = {b.x, b.y, b.z, b.w};
  float r[4];
  slerp_detail::SlerpLane<float>(qa, qb, u, r);
  glm::quat q;
  q.x = r[0];
  q.y = r[1];
  q.z = r[2];
  q.w = r[3];
  return q;
}

// Four slerps read from and written to quaternions (x, y, z, w floats) wherever they live: loaded
// and transposed into lanes, slerped, transposed back and stored. out[i] may be a[i] or b[i]
// (every load happens before any store). Same results as SlerpShortWay, lane for lane; this
// skips the staging copies SlerpBatch needs, which cost as much as the arithmetic for AoS poses.
inline void SlerpFour(const float* const a[4], const float* const b[4], const float u[4],
                      float* const out[4]) {
#if defined(__SSE2__)
  __m128 a0 = _mm_loadu_ps(a[0]), a1 = _mm_loadu_ps(a[1]), a2 = _mm_loadu_ps(a[2]),
         a3 = _mm_loadu_ps(a[3]);
  __m128 b0 = _mm_loadu_ps(b[0]), b1 = _mm_loadu_ps(b[1]), b2 = _mm_loadu_ps(b[2]),
         b3 = _mm_loadu_ps(b[3]);
  _MM_TRANSPOSE4_PS(a0, a1, a2, a3);
  _MM_TRANSPOSE4_PS(b0, b1, b2, b3);
  using slerp_detail::F4;
  const F4 qa[4] = {{a0}, {a1}, {a2}, {a3}};
  const F4 qb[4] = {{b0}, {b1}, {b2}, {b3}};
  F4 r[4];
  slerp_detail::SlerpLaneSkipNormalize(qa, qb, F4{_mm_loadu_ps(u)}, r);
  _MM_TRANSPOSE4_PS(r[0].v, r[1].v, r[2].v, r[3].v);
  for (int i = 0; i < 4; ++i) _mm_storeu_ps(out[i], r[i].v);
#else
  float r[4][4];
  for (int i = 0; i < 4; ++i) slerp_detail::SlerpLane<float>(a[i], b[i], u[i], r[i]);
  for (int i = 0; i < 4; ++i) {
    for (int c = 0; c < 4; ++c) out[i][c] = r[i][c];
  }
#endif
}

// Collects slerps for SlerpFour four at a time. Flush() runs what is left (unused lanes slerp an
// identity into a scratch quaternion).
class SlerpQueue {
 public:
  void Add(const float* qa, const float* qb, float weight, float* target) {
    a_[count_] = qa;
    b_[count_] = qb;
    u_[count_] = weight;
    out_[count_] = target;
    if (++count_ == 4) {
      SlerpFour(a_, b_, u_, out_);
      count_ = 0;
    }
  }
  void Flush() {
    if (count_ == 0) return;
    for (int i = count_; i < 4; ++i) {
      a_[i] = b_[i] = kIdentity;
      u_[i] = 0.0f;
      out_[i] = scratch_;
    }
    SlerpFour(a_, b_, u_, out_);
    count_ = 0;
  }

 private:
  static constexpr float kIdentity[4] = {0.0f, 0.0f, 0.0f, 1.0f};
  const float* a_[4];
  const float* b_[4];
  alignas(16) float u_[4];
  float* out_[4];
  float scratch_[4];
  int count_ = 0;
};

// Many independent slerps at once, structure-of-arrays (x, y, z, w rows), for the per-tick
// loops; four lanes at a time with SSE2. Same results as SlerpShortWay, lane for lane.
struct SlerpBatch {
  static constexpr int kCapacity = 32;  // a multiple of 4
  alignas(16) float a[4][kCapacity];
  alignas(16) float b[4][kCapacity];
  alignas(16) float u[kCapacity];
  alignas(16) float out[4][kCapacity];
  int count = 0;

  bool full() const { return count == kCapacity; }
  // Appends slerp(qa, qb, weight) from x,y,z,w arrays; returns its lane.
  int Add(const float* qa, const float* qb, float weight) {
    const int lane = count++;
    for (int c = 0; c < 4; ++c) {
      a[c][lane] = qa[c];
      b[c][lane] = qb[c];
    }
    u[lane] = weight;
    return lane;
  }
  // out[.][i] = slerp(a[.][i], b[.][i], u[i]) for i < count.
  void Run() {
#if defined(__SSE2__)
    // Pad to whole vectors with identity slerps so no lane reads an unset value.
    for (int i = count; i % 4 != 0; ++i) {
      for (int c = 0; c < 4; ++c) a[c][i] = b[c][i] = c == 3 ? 1.0f : 0.0f;
      u[i] = 0.0f;
    }
    using slerp_detail::F4;
    for (int i = 0; i < count; i += 4) {
      const F4 qa[4] = {{_mm_load_ps(&a[0][i])},
                        {_mm_load_ps(&a[1][i])},
                        {_mm_load_ps(&a[2][i])},
                        {_mm_load_ps(&a[3][i])}};
      const F4 qb[4] = {{_mm_load_ps(&b[0][i])},
                        {_mm_load_ps(&b[1][i])},
                        {_mm_load_ps(&b[2][i])},
                        {_mm_load_ps(&b[3][i])}};
      F4 r[4];
      slerp_detail::SlerpLaneSkipNormalize(qa, qb, F4{_mm_load_ps(&u[i])}, r);
      for (int c = 0; c < 4; ++c) _mm_store_ps(&out[c][i], r[c].v);
    }
#else
    for (int i = 0; i < count; ++i) {
      const float qa[4] = {a[0][i], a[1][i], a[2][i], a[3][i]};
      const float qb[4] = {b[0][i], b[1][i], b[2][i], b[3][i]};
      float r[4];
      slerp_detail::SlerpLane<float>(qa, qb, u[i], r);
      for (int c = 0; c < 4; ++c) out[c][i] = r[c];
    }
#endif
  }
};

}  // namespace posecast::anim
