// Float lanes for the quantiser kernel (protocol/quantize_kernel.inc): SSE2, four lanes.
// Included by protocol/quantize.cc inside its SSE2 namespace; see there.
namespace lanes {

constexpr int kLanes = 4;
using F = __m128;   // GCC and Clang define + - * / on it
using I = __m128i;  // int32 lanes
using M = __m128;   // masks: all bits set in a lane where true

inline F Set(float x) { return _mm_set1_ps(x); }
inline F Zero() { return _mm_setzero_ps(); }
inline F FromArray(const float* v) { return _mm_loadu_ps(v); }
inline I SetInt(int32_t x) { return _mm_set1_epi32(x); }
inline I IntsFromArray(const int32_t* v) {
  return _mm_loadu_si128(reinterpret_cast<const __m128i*>(v));
}
inline F Sqrt(F x) { return _mm_sqrt_ps(x); }
inline F MaxZero(F x) { return _mm_max_ps(x, _mm_setzero_ps()); }  // std::max(0.0f, x), NaN -> 0
inline F Abs(F x) { return _mm_andnot_ps(_mm_set1_ps(-0.0f), x); }
inline M Less(F a, F b) { return _mm_cmplt_ps(a, b); }
inline M LessEq(F a, F b) { return _mm_cmple_ps(a, b); }
inline M Greater(F a, F b) { return _mm_cmpgt_ps(a, b); }
inline M GreaterEq(F a, F b) { return _mm_cmpge_ps(a, b); }
inline M And(M a, M b) { return _mm_and_ps(a, b); }
inline M Or(M a, M b) { return _mm_or_ps(a, b); }
inline M AndNot(M a, M b) { return _mm_andnot_ps(a, b); }  // ~a & b
inline M Not(M a) { return _mm_xor_ps(a, _mm_castsi128_ps(_mm_set1_epi32(-1))); }
inline M EqualInt(I a, I b) { return _mm_castsi128_ps(_mm_cmpeq_epi32(a, b)); }
inline M FromBits(int bits) {
  return _mm_castsi128_ps(
      _mm_setr_epi32(-(bits & 1), -(bits >> 1 & 1), -(bits >> 2 & 1), -(bits >> 3 & 1)));
}
inline int Bits(M m) { return _mm_movemask_ps(m); }
inline F Select(M m, F a, F b) { return _mm_or_ps(_mm_and_ps(m, a), _mm_andnot_ps(m, b)); }
inline I Select(M m, I a, I b) {
  const I mi = _mm_castps_si128(m);
  return _mm_or_si128(_mm_and_si128(mi, a), _mm_andnot_si128(mi, b));
}
inline I AndInt(I a, int32_t b) { return _mm_and_si128(a, _mm_set1_epi32(b)); }
inline I Round(F x) { return _mm_cvtps_epi32(x); }  // to nearest, ties to even
inline F ToFloat(I x) { return _mm_cvtepi32_ps(x); }
inline float Lane(F x, int l) {
  alignas(16) float v[kLanes];
  _mm_store_ps(v, x);
  return v[l];
}

// out[k] lane l = base[l][offset + k] for k < 4, and back.
inline void GatherColumns(const float* const base[kLanes], int offset, F out[4]) {
  F a = _mm_loadu_ps(base[0] + offset), b = _mm_loadu_ps(base[1] + offset),
    c = _mm_loadu_ps(base[2] + offset), d = _mm_loadu_ps(base[3] + offset);
  _MM_TRANSPOSE4_PS(a, b, c, d);
  out[0] = a, out[1] = b, out[2] = c, out[3] = d;
}
inline void ScatterColumns(const F in[4], float* const base[kLanes], int offset) {
  F a = in[0], b = in[1], c = in[2], d = in[3];
  _MM_TRANSPOSE4_PS(a, b, c, d);
  _mm_storeu_ps(base[0] + offset, a), _mm_storeu_ps(base[1] + offset, b);
  _mm_storeu_ps(base[2] + offset, c), _mm_storeu_ps(base[3] + offset, d);
}
// The same for four int32s at a byte offset.
inline void GatherInts(const char* const base[kLanes], int offset, I out[4]) {
  F f[4];
  const float* p[kLanes];
  for (int l = 0; l < kLanes; ++l) p[l] = reinterpret_cast<const float*>(base[l] + offset);
  GatherColumns(p, 0, f);
  for (int k = 0; k < 4; ++k) out[k] = _mm_castps_si128(f[k]);
}
inline void ScatterInts(const I in[4], char* const base[kLanes], int offset) {
  const F f[4] = {_mm_castsi128_ps(in[0]), _mm_castsi128_ps(in[1]), _mm_castsi128_ps(in[2]),
                  _mm_castsi128_ps(in[3])};
  float* p[kLanes];
  for (int l = 0; l < kLanes; ++l) p[l] = reinterpret_cast<float*>(base[l] + offset);
  ScatterColumns(f, p, 0);
}

}  // namespace lanes
