// Four-lane float arithmetic (SSE2, the x86-64 baseline) with the operators of float, so the
// per-tick arithmetic is written once as a template over the number type: float for one lane,
// F4 for four. Both evaluate the same IEEE operations in the same order (the project builds with
// -ffp-contract=off and without fast-math), so the lanes of F4 equal the float results bit for
// bit on every platform, and builds without SSE2 use the float forms.
#pragma once

#include <cmath>
#include <type_traits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace posecast::anim::simd {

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

// Lane `lane` of v in all four lanes.
template <int lane>
inline __m128 Broadcast(__m128 v) {
  return _mm_shuffle_ps(v, v, _MM_SHUFFLE(lane, lane, lane, lane));
}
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

}  // namespace posecast::anim::simd
