// Spherical linear interpolation of unit quaternions, the short way, in two arithmetics.
// Used by sampling (LINEAR rotation keys) and blending (the 2-way rule, crossfades, additive
// layers).
//
// slerp(a, b, u) = sin((1-u)θ)/sin θ · a + sin(uθ)/sin θ · b', with b' = ±b on a's hemisphere and
// cos θ = |a·b| (b is negated when a·b < 0).
//
// Exact (SlerpShortWay, the reference): θ and the two sines from fixed polynomials on the only
// ranges slerp needs (θ in [0, π/2]), so the result is the slerp formula to within float rounding
// (about 4e-7 against a double-precision reference, tests/anim/sampling_job_test.cc). When
// θ < ~1e-3 rad the quaternions are treated as equal and a normalised lerp is used (its
// difference from slerp there is below 1e-10).
//
// Fast (SlerpPolynomial, what the per-tick jobs use): the two weights directly, each a degree-7
// polynomial in y = 1 - cos θ whose coefficients are polynomials in u² fitted once (weighted least
// squares towards minimax over u in [0, 1] and θ in [0, π/2], tests/anim/slerp_fit_tool.cc):
// no acos, no sine, no square root, no division per slerp, and the coefficients depend on u
// alone, so a whole pose blended by one u shares them. Its largest angular error against exact
// slerp is kFastSlerpMaxError over the whole input range (near-identical, near-opposite, any u;
// tests/anim/slerp_test.cc), and its results are unit to within 1e-6.
//
// Both use only +, -, * (and / and sqrt for the exact form), no libm and no fused multiply-add,
// so they are bit-identical on every platform and build type.
#pragma once

#include <cmath>
#include <glm/gtc/quaternion.hpp>

#include "anim/simd.h"

namespace posecast::anim {
namespace slerp_detail {

// The slerp arithmetic is written once, as a template over the number type (anim/simd.h): float
// for single slerps, F4 (four SSE lanes) for batches, with bit-identical results.
using simd::Constant;
using simd::Select;
using simd::Sqrt;
#if defined(__SSE2__)
using simd::F4;
using simd::M4;
#endif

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

// Angular error bound of the fast form against exact slerp, radians of rotation (the measured
// maximum is 3.2e-7; tests/anim/slerp_test.cc asserts this bound over the whole input range).
inline constexpr float kFastSlerpMaxError = 1e-6f;

// The fast slerp's weights for one u in [0, 1]: wa = Σ a[i] y^i and wb = Σ b[i] y^i with
// y = 1 - |a·b|, wb negated when a·b < 0 (the short way).
struct SlerpPolynomial {
  static constexpr int kDegree = 7;
  float a[kDegree + 1];
  float b[kDegree + 1];
};

namespace slerp_detail {

// sin(uθ) / (u sin θ) ≈ 1 + Σ_{i=1..7} y^i Σ_{j=0..4} kFit[i-1][j] (u²)^j, y = 1 - cos θ. The
// constant term is exactly 1, so equal quaternions blend with weights (1 - u, u).
inline constexpr float kFit[SlerpPolynomial::kDegree][5] = {
    {3.333772123e-01f, -3.333938122e-01f, -1.867472747e-05f, 1.114600673e-04f, -1.033270091e-04f},
    {1.322891414e-01f, -1.651720703e-01f, 3.343657777e-02f, -1.817268552e-03f, 1.712305471e-03f},
    {6.546471268e-02f, -8.998479694e-02f, 2.323809266e-02f, 8.396496996e-03f, -9.632110596e-03f},
    {-5.486586131e-03f, 9.917373769e-03f, 3.435878549e-03f, -2.655166201e-02f, 2.526547946e-02f},
    {7.084038854e-02f, -1.064182892e-01f, 2.941052243e-02f, 3.102794476e-02f, -3.364793584e-02f},
    {-5.313698202e-02f, 8.107569069e-02f, -2.490892820e-02f, -1.951391622e-02f, 2.231197432e-02f},
    {2.744784020e-02f, -4.198704287e-02f, 1.509728935e-02f, 3.669815604e-03f, -5.752617493e-03f},
};

// u * (1 + Σ y^i c_i(u²)) as coefficients in y.
inline void FitCoefficients(float u, float out[SlerpPolynomial::kDegree + 1]) {
  const float s = u * u;
  out[0] = u;
  for (int i = 0; i < SlerpPolynomial::kDegree; ++i) {
    const float* c = kFit[i];
    out[i + 1] = u * ((((c[4] * s + c[3]) * s + c[2]) * s + c[1]) * s + c[0]);
  }
}

// Σ c[i] y^i by Estrin's scheme (short dependency chains), y2 = y * y, y4 = y2 * y2:
// ((c0 + c1 y) + y2 (c2 + c3 y)) + y4 ((c4 + c5 y) + y2 (c6 + c7 y)). The four-wide form
// (anim/interpolate.cc) instantiates it with F4, so both evaluate the same operations.
static_assert(SlerpPolynomial::kDegree == 7);
template <class T>
inline T Polynomial(const T c[8], T y, T y2, T y4) {
  const T p01 = c[0] + c[1] * y;
  const T p23 = c[2] + c[3] * y;
  const T p45 = c[4] + c[5] * y;
  const T p67 = c[6] + c[7] * y;
  return (p01 + y2 * p23) + y4 * (p45 + y2 * p67);
}

}  // namespace slerp_detail

inline SlerpPolynomial MakeSlerpPolynomial(float u) {
  SlerpPolynomial p;
  slerp_detail::FitCoefficients(1.0f - u, p.a);
  slerp_detail::FitCoefficients(u, p.b);
  return p;
}

// The fast slerp of one pair, x, y, z, w arrays (out may be a or b). The dot product is summed
// as (x x' + z z') + (y y' + w w'), the order the four-wide form (anim/interpolate.cc) gets
// from its transposes, so single and batched results are bit-identical.
inline void SlerpFast(const float a[4], const float b[4], const SlerpPolynomial& p, float out[4]) {
  const float d = (a[0] * b[0] + a[2] * b[2]) + (a[1] * b[1] + a[3] * b[3]);
  const bool negative = d < 0.0f;
  const float y = 1.0f - (negative ? -d : d);
  const float y2 = y * y;
  const float y4 = y2 * y2;
  const float wa = slerp_detail::Polynomial(p.a, y, y2, y4);
  const float wb_abs = slerp_detail::Polynomial(p.b, y, y2, y4);
  const float wb = negative ? -wb_abs : wb_abs;
  const float r[4] = {wa * a[0] + wb * b[0], wa * a[1] + wb * b[1], wa * a[2] + wb * b[2],
                      wa * a[3] + wb * b[3]};
  for (int c = 0; c < 4; ++c) out[c] = r[c];
}

inline glm::quat SlerpFast(const glm::quat& a, const glm::quat& b, float u) {
  const float qa[4] = {a.x, a.y, a.z, a.w};
  const float qb[4] = {b.x, b.y, b.z, b.w};
  float r[4];
  SlerpFast(qa, qb, MakeSlerpPolynomial(u), r);
  glm::quat q;
  q.x = r[0];
  q.y = r[1];
  q.z = r[2];
  q.w = r[3];
  return q;
}

}  // namespace posecast::anim
