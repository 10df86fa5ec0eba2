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

namespace posecast::anim {
namespace slerp_detail {

// acos(x) for x in [0, 1]: sqrt(1-x) * P(x), Abramowitz & Stegun 4.4.46 (|error| <= 2e-8).
inline float AcosUnitInterval(float x) {
  const float p =
      1.5707963050f +
      x * (-0.2145988016f +
           x * (0.0889789874f +
                x * (-0.0501743046f +
                     x * (0.0308918810f +
                          x * (-0.0170881256f + x * (0.0066700901f + x * -0.0012624911f))))));
  return std::sqrt(1.0f - x) * p;
}

// sin(x) for x in [-π/2, π/2]: Taylor series to x^13 (truncation error below 7e-10).
inline float SinHalfPi(float x) {
  const float x2 = x * x;
  const float p =
      1.0f + x2 * (-1.0f / 6.0f +
                   x2 * (1.0f / 120.0f +
                         x2 * (-1.0f / 5040.0f +
                               x2 * (1.0f / 362880.0f +
                                     x2 * (-1.0f / 39916800.0f + x2 * (1.0f / 6227020800.0f))))));
  return x * p;
}

// Below this cos θ the angle is large enough for the sine ratio (θ > ~1e-3 rad).
inline constexpr float kNearlyEqualCos = 0.9999995f;

}  // namespace slerp_detail

// Weights (wa, wb) with slerp(a, b, u) = wa*a + wb*b for unit a, b and u in [0, 1]; wb carries
// the sign that takes b onto a's hemisphere. `normalize` is set when the caller must normalise
// (the nearly-equal lerp case).
struct SlerpWeights {
  float wa;
  float wb;
  bool normalize;
};

inline SlerpWeights ComputeSlerpWeights(float cos_ab, float u) {
  const float sign = cos_ab < 0.0f ? -1.0f : 1.0f;
  const float d = cos_ab * sign;
  if (d > slerp_detail::kNearlyEqualCos) return {1.0f - u, u * sign, true};
  const float theta = slerp_detail::AcosUnitInterval(d);
  // sin θ from cos θ without cancellation: 1-d is exact for d in [0.5, 1].
  const float sin_theta = std::sqrt((1.0f - d) * (1.0f + d));
  const float inv_sin = 1.0f / sin_theta;
  return {slerp_detail::SinHalfPi((1.0f - u) * theta) * inv_sin,
          slerp_detail::SinHalfPi(u * theta) * inv_sin * sign, false};
}

// slerp(a, b, u) the short way (b is negated when a·b < 0). a, b unit; u in [0, 1] (u = 0 gives
// a, u = 1 gives ±b up to rounding).
inline glm::quat SlerpShortWay(const glm::quat& a, const glm::quat& b, float u) {
  const float cos_ab = a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w;
  const SlerpWeights w = ComputeSlerpWeights(cos_ab, u);
  glm::quat r;
  r.x = w.wa * a.x + w.wb * b.x;
  r.y = w.wa * a.y + w.wb * b.y;
  r.z = w.wa * a.z + w.wb * b.z;
  r.w = w.wa * a.w + w.wb * b.w;
  if (w.normalize) {
    const float inv_len = 1.0f / std::sqrt(r.x * r.x + r.y * r.y + r.z * r.z + r.w * r.w);
    r.x *= inv_len;
    r.y *= inv_len;
    r.z *= inv_len;
    r.w *= inv_len;
  }
  return r;
}

}  // namespace posecast::anim
