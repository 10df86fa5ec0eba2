#include "anim/local_to_model_job.h"

#include <algorithm>
#include <cstddef>

#include "anim/affine.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace posecast::anim {
namespace {

#if defined(__SSE2__)
static_assert(sizeof(Transform) == 10 * sizeof(float));

using simd::F4;

// R·S columns (c[0..8], as RotationScaleColumns) and translations (c[9..11]) of four slots, one
// slot per lane.
struct FourLocals {
  alignas(16) float c[12][4];
};

// Slots [0, lanes) of `in` (ten floats per Transform: t at 0, r at 3, s at 7); missing lanes
// repeat the last slot. Loads stay inside their Transform (scale as floats 6..9).
inline void ConvertFour(const float* in, size_t lanes, FourLocals& l) {
  __m128 r[4], s[4], t[4];
  for (size_t j = 0; j < 4; ++j) {
    const float* slot = in + 10 * std::min(j, lanes - 1);
    t[j] = _mm_loadu_ps(slot);
    r[j] = _mm_loadu_ps(slot + 3);
    s[j] = _mm_loadu_ps(slot + 6);
  }
  _MM_TRANSPOSE4_PS(r[0], r[1], r[2], r[3]);  // x, y, z, w
  _MM_TRANSPOSE4_PS(s[0], s[1], s[2], s[3]);  // rotation w, scale x, y, z
  _MM_TRANSPOSE4_PS(t[0], t[1], t[2], t[3]);  // x, y, z, rotation x
  F4 c[9];
  RotationScaleColumns(F4{r[0]}, F4{r[1]}, F4{r[2]}, F4{r[3]}, F4{s[1]}, F4{s[2]}, F4{s[3]}, c);
  for (int k = 0; k < 9; ++k) _mm_store_ps(l.c[k], c[k].v);
  _mm_store_ps(l.c[9], t[0]);
  _mm_store_ps(l.c[10], t[1]);
  _mm_store_ps(l.c[11], t[2]);
}

// parent * ToMatrix(local of lane j), combined as MultiplyByTrs does.
inline void Place(const FourLocals& l, size_t j, const __m128 m[4], __m128 out[4]) {
  const auto combine = [&](int k) {
    return _mm_add_ps(_mm_add_ps(_mm_mul_ps(m[0], _mm_set1_ps(l.c[k][j])),
                                 _mm_mul_ps(m[1], _mm_set1_ps(l.c[k + 1][j]))),
                      _mm_mul_ps(m[2], _mm_set1_ps(l.c[k + 2][j])));
  };
  out[0] = combine(0);
  out[1] = combine(3);
  out[2] = combine(6);
  out[3] = _mm_add_ps(combine(9), m[3]);
}
#endif

}  // namespace

bool LocalToModelJob::Validate() const {
  if (skeleton == nullptr) return false;
  const size_t slots = static_cast<size_t>(skeleton->num_slots());
  bool valid = input.size() == slots;
  valid &= output.size() == slots;
  return valid;
}

bool LocalToModelJob::Run() const {
  if (!Validate()) return false;
  const int16_t* parents = skeleton->parents.data();
  const size_t slots = output.size();
  // Parents-first order (Skeleton::Validate) means every parent's matrix is already final.
#if defined(__SSE2__)
  // Local matrices four slots at a time; then each slot times its parent in order. A slot's
  // parent is most often the slot just before it, whose matrix is still in registers.
  const float* in = reinterpret_cast<const float*>(input.data());
  glm::mat4* out = output.data();  // a local: stores through float* cannot move it
  __m128 last[4] = {};
  size_t last_slot = SIZE_MAX;
  for (size_t i = 0; i < slots; i += 4) {
    const size_t lanes = std::min<size_t>(4, slots - i);
    FourLocals locals;
    ConvertFour(in + 10 * i, lanes, locals);
    for (size_t j = 0; j < lanes; ++j) {
      const size_t slot = i + j;
      const int parent = parents[slot];
      __m128 m[4];
      if (parent != kNoParent && static_cast<size_t>(parent) == last_slot) {
        for (int c = 0; c < 4; ++c) m[c] = last[c];
      } else {
        const glm::mat4& p = parent == kNoParent ? root : out[parent];
        for (int c = 0; c < 4; ++c) m[c] = _mm_loadu_ps(&p[c].x);
      }
      Place(locals, j, m, last);
      for (int c = 0; c < 4; ++c) _mm_storeu_ps(&out[slot][c].x, last[c]);
      last_slot = slot;
    }
  }
#else
  for (size_t i = 0; i < slots; ++i) {
    const int parent = parents[i];
    const glm::mat4& parent_model =
        parent == kNoParent ? root : output[static_cast<size_t>(parent)];
    output[i] = MultiplyByTrs(parent_model, input[i]);
  }
#endif
  return true;
}

}  // namespace posecast::anim
