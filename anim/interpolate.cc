#include "anim/interpolate.h"

#include <array>
#include <cstddef>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace posecast::anim {
namespace {

// The four-wide form reads a Transform as ten floats: translation at 0, rotation (x, y, z, w) at
// 3, scale at 7. Translation is loaded as floats 0..3 and scale as floats 6..9, so every load
// stays inside its Transform; the lanes that overlap the rotation are rewritten by the rotation
// store, which comes last.
static_assert(sizeof(Transform) == 10 * sizeof(float));
static_assert(offsetof(Transform, translation) == 0);
static_assert(offsetof(Transform, rotation) == 3 * sizeof(float));
static_assert(offsetof(Transform, scale) == 7 * sizeof(float));

inline float Lerp(float a, float b, float u) { return a + (b - a) * u; }

#if defined(__SSE2__)
constexpr int kTerms = SlerpPolynomial::kDegree + 1;

using simd::Broadcast;
using simd::F4;

struct Coefficients {
  __m128 u;
  F4 a[kTerms];
  F4 b[kTerms];
};

// MakeSlerpPolynomial(u) with the fourteen fitted coefficients evaluated side by side, lane i
// of the four vectors holding a[1..7] then b[1..7] (the same operations as FitCoefficients),
// each then broadcast for InterpolateFour.
inline Coefficients MakeCoefficients(float u) {
  constexpr int kFitted = SlerpPolynomial::kDegree;  // a[1..7], b[1..7]
  alignas(16) static constexpr auto kTable = [] {
    std::array<std::array<float, 16>, 5> table{};
    for (int lane = 0; lane < 2 * kFitted; ++lane) {
      for (int j = 0; j < 5; ++j) table[j][lane] = slerp_detail::kFit[lane % kFitted][j];
    }
    return table;
  }();
  const float v = 1.0f - u;
  alignas(16) float weights[16];
  for (int lane = 0; lane < 16; ++lane) weights[lane] = lane < kFitted ? v : u;
  Coefficients k;
  k.u = _mm_set1_ps(u);
  alignas(16) float fitted[16];
  for (int g = 0; g < 4; ++g) {
    const __m128 w = _mm_load_ps(weights + 4 * g);
    const __m128 s = _mm_mul_ps(w, w);
    __m128 p = _mm_load_ps(&kTable[4][4 * g]);
    for (int j = 3; j >= 0; --j) p = _mm_add_ps(_mm_mul_ps(p, s), _mm_load_ps(&kTable[j][4 * g]));
    _mm_store_ps(fitted + 4 * g, _mm_mul_ps(w, p));
  }
  k.a[0] = F4{_mm_set1_ps(v)};
  k.b[0] = F4{_mm_set1_ps(u)};
  for (int i = 0; i < kFitted; ++i) {
    k.a[i + 1] = F4{_mm_set1_ps(fitted[i])};
    k.b[i + 1] = F4{_mm_set1_ps(fitted[kFitted + i])};
  }
  return k;
}

// kLanes (1..4) consecutive slots of a, b and out (pointers to their first float); a partial
// group loads its last slot again for the missing lanes and stores only its own slots. Every load
// happens before any store, so out may alias a or b.
template <int kLanes>
inline void InterpolateFour(const float* a, const float* b, const Coefficients& k, float* out) {
  __m128 ta[4], ra[4], sa[4], tb[4], rb[4], sb[4];
  for (int j = 0; j < 4; ++j) {
    const int slot = 10 * (j < kLanes ? j : kLanes - 1);
    ta[j] = _mm_loadu_ps(a + slot);
    ra[j] = _mm_loadu_ps(a + slot + 3);
    sa[j] = _mm_loadu_ps(a + slot + 6);
    tb[j] = _mm_loadu_ps(b + slot);
    rb[j] = _mm_loadu_ps(b + slot + 3);
    sb[j] = _mm_loadu_ps(b + slot + 6);
  }
  __m128 t[4], s[4];
  for (int j = 0; j < kLanes; ++j) {
    t[j] = _mm_add_ps(ta[j], _mm_mul_ps(_mm_sub_ps(tb[j], ta[j]), k.u));
    s[j] = _mm_add_ps(sa[j], _mm_mul_ps(_mm_sub_ps(sb[j], sa[j]), k.u));
  }
  // Four dot products: (x x' + z z') + (y y' + w w') per slot, as SlerpFast sums them.
  const __m128 p0 = _mm_mul_ps(ra[0], rb[0]);
  const __m128 p1 = _mm_mul_ps(ra[1], rb[1]);
  const __m128 p2 = _mm_mul_ps(ra[2], rb[2]);
  const __m128 p3 = _mm_mul_ps(ra[3], rb[3]);
  const __m128 s01 = _mm_add_ps(_mm_unpacklo_ps(p0, p1), _mm_unpackhi_ps(p0, p1));
  const __m128 s23 = _mm_add_ps(_mm_unpacklo_ps(p2, p3), _mm_unpackhi_ps(p2, p3));
  const __m128 d = _mm_add_ps(_mm_movelh_ps(s01, s23), _mm_movehl_ps(s23, s01));
  // The short way: where d < 0, |d| and a negated b weight (flipping the sign bit is exact).
  const __m128 flip = _mm_and_ps(_mm_cmplt_ps(d, _mm_setzero_ps()), _mm_set1_ps(-0.0f));
  const F4 y{_mm_sub_ps(_mm_set1_ps(1.0f), _mm_xor_ps(d, flip))};
  const F4 y2 = y * y;
  const F4 y4 = y2 * y2;
  const __m128 wa = slerp_detail::Polynomial(k.a, y, y2, y4).v;
  const __m128 wb = _mm_xor_ps(slerp_detail::Polynomial(k.b, y, y2, y4).v, flip);
  __m128 r[4];
  r[0] = _mm_add_ps(_mm_mul_ps(Broadcast<0>(wa), ra[0]), _mm_mul_ps(Broadcast<0>(wb), rb[0]));
  r[1] = _mm_add_ps(_mm_mul_ps(Broadcast<1>(wa), ra[1]), _mm_mul_ps(Broadcast<1>(wb), rb[1]));
  r[2] = _mm_add_ps(_mm_mul_ps(Broadcast<2>(wa), ra[2]), _mm_mul_ps(Broadcast<2>(wb), rb[2]));
  r[3] = _mm_add_ps(_mm_mul_ps(Broadcast<3>(wa), ra[3]), _mm_mul_ps(Broadcast<3>(wb), rb[3]));
  for (int j = 0; j < kLanes; ++j) {
    _mm_storeu_ps(out + 10 * j, t[j]);
    _mm_storeu_ps(out + 10 * j + 6, s[j]);
    _mm_storeu_ps(out + 10 * j + 3, r[j]);
  }
}
#endif

}  // namespace

void InterpolateSlot(const Transform& a, const Transform& b, float u, const SlerpPolynomial& p,
                     Transform& out) {
  const float qa[4] = {a.rotation.x, a.rotation.y, a.rotation.z, a.rotation.w};
  const float qb[4] = {b.rotation.x, b.rotation.y, b.rotation.z, b.rotation.w};
  float q[4];
  SlerpFast(qa, qb, p, q);
  Transform r;
  for (int c = 0; c < 3; ++c) {
    r.translation[c] = Lerp(a.translation[c], b.translation[c], u);
    r.scale[c] = Lerp(a.scale[c], b.scale[c], u);
  }
  r.rotation.x = q[0];
  r.rotation.y = q[1];
  r.rotation.z = q[2];
  r.rotation.w = q[3];
  out = r;
}

void InterpolatePoses(std::span<const Transform> a, std::span<const Transform> b, float u,
                      std::span<Transform> out) {
  const size_t n = out.size();
  if (n == 0) return;
#if defined(__SSE2__)
  const Coefficients k = MakeCoefficients(u);
  const float* fa = reinterpret_cast<const float*>(a.data());
  const float* fb = reinterpret_cast<const float*>(b.data());
  float* fo = reinterpret_cast<float*>(out.data());
  size_t i = 0;
  for (; i + 4 <= n; i += 4) InterpolateFour<4>(fa + 10 * i, fb + 10 * i, k, fo + 10 * i);
  switch (n - i) {
    case 3:
      InterpolateFour<3>(fa + 10 * i, fb + 10 * i, k, fo + 10 * i);
      break;
    case 2:
      InterpolateFour<2>(fa + 10 * i, fb + 10 * i, k, fo + 10 * i);
      break;
    case 1:
      InterpolateFour<1>(fa + 10 * i, fb + 10 * i, k, fo + 10 * i);
      break;
  }
#else
  const SlerpPolynomial p = MakeSlerpPolynomial(u);
  for (size_t i = 0; i < n; ++i) InterpolateSlot(a[i], b[i], u, p, out[i]);
#endif
}

}  // namespace posecast::anim
