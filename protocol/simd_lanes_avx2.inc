// Float lanes for the quantiser kernel (protocol/quantize_kernel.inc): AVX2, eight lanes, no
// FMA. Included by protocol/quantize.cc inside its AVX2 target region; see there.
namespace lanes {

constexpr int kLanes = 8;
using F = __m256;
using I = __m256i;
using M = __m256;

inline F Set(float x) { return _mm256_set1_ps(x); }
inline F Zero() { return _mm256_setzero_ps(); }
inline F FromArray(const float* v) { return _mm256_loadu_ps(v); }
inline I SetInt(int32_t x) { return _mm256_set1_epi32(x); }
inline I IntsFromArray(const int32_t* v) {
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(v));
}
inline F Sqrt(F x) { return _mm256_sqrt_ps(x); }
inline F MaxZero(F x) { return _mm256_max_ps(x, _mm256_setzero_ps()); }
inline F Abs(F x) { return _mm256_andnot_ps(_mm256_set1_ps(-0.0f), x); }
inline M Less(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LT_OQ); }
inline M LessEq(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LE_OQ); }
inline M Greater(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GT_OQ); }
inline M GreaterEq(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GE_OQ); }
inline M And(M a, M b) { return _mm256_and_ps(a, b); }
inline M Or(M a, M b) { return _mm256_or_ps(a, b); }
inline M AndNot(M a, M b) { return _mm256_andnot_ps(a, b); }
inline M Not(M a) { return _mm256_xor_ps(a, _mm256_castsi256_ps(_mm256_set1_epi32(-1))); }
inline M EqualInt(I a, I b) { return _mm256_castsi256_ps(_mm256_cmpeq_epi32(a, b)); }
inline M FromBits(int bits) {
  const I bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
  return _mm256_castsi256_ps(
      _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(bits), bit), bit));
}
inline int Bits(M m) { return _mm256_movemask_ps(m); }
inline F Select(M m, F a, F b) { return _mm256_blendv_ps(b, a, m); }
inline I Select(M m, I a, I b) {
  return _mm256_castps_si256(_mm256_blendv_ps(_mm256_castsi256_ps(b), _mm256_castsi256_ps(a), m));
}
inline I AndInt(I a, int32_t b) { return _mm256_and_si256(a, _mm256_set1_epi32(b)); }
inline I Round(F x) { return _mm256_cvtps_epi32(x); }
inline F ToFloat(I x) { return _mm256_cvtepi32_ps(x); }
inline float Lane(F x, int l) {
  alignas(32) float v[kLanes];
  _mm256_store_ps(v, x);
  return v[l];
}

// out[k] lane l = base[l][offset + k] for k < 4: lanes l and l + 4 share a load's 128-bit
// halves, then a 4x4 transpose within each half. And back.
inline void GatherColumns(const float* const base[kLanes], int offset, F out[4]) {
  F r[4];
  for (int l = 0; l < 4; ++l) {
    r[l] = _mm256_setr_m128(_mm_loadu_ps(base[l] + offset), _mm_loadu_ps(base[l + 4] + offset));
  }
  const F t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
  const F t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
  out[0] = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0));
  out[1] = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
  out[2] = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0));
  out[3] = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2));
}
inline void ScatterColumns(const F in[4], float* const base[kLanes], int offset) {
  const F t0 = _mm256_unpacklo_ps(in[0], in[1]), t1 = _mm256_unpackhi_ps(in[0], in[1]);
  const F t2 = _mm256_unpacklo_ps(in[2], in[3]), t3 = _mm256_unpackhi_ps(in[2], in[3]);
  const F r[4] = {_mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0)),
                  _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2)),
                  _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0)),
                  _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2))};
  for (int l = 0; l < 4; ++l) {
    _mm_storeu_ps(base[l] + offset, _mm256_castps256_ps128(r[l]));
    _mm_storeu_ps(base[l + 4] + offset, _mm256_extractf128_ps(r[l], 1));
  }
}
// The same for four int32s at a byte offset.
inline void GatherInts(const char* const base[kLanes], int offset, I out[4]) {
  F f[4];
  const float* p[kLanes];
  for (int l = 0; l < kLanes; ++l) p[l] = reinterpret_cast<const float*>(base[l] + offset);
  GatherColumns(p, 0, f);
  for (int k = 0; k < 4; ++k) out[k] = _mm256_castps_si256(f[k]);
}
inline void ScatterInts(const I in[4], char* const base[kLanes], int offset) {
  const F f[4] = {_mm256_castsi256_ps(in[0]), _mm256_castsi256_ps(in[1]),
                  _mm256_castsi256_ps(in[2]), _mm256_castsi256_ps(in[3])};
  float* p[kLanes];
  for (int l = 0; l < kLanes; ++l) p[l] = reinterpret_cast<float*>(base[l] + offset);
  ScatterColumns(f, p, 0);
}

}  // namespace lanes
