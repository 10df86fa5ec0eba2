#include "server/daemon/pose_history.h"

#include <emmintrin.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

namespace posecast::daemon {

namespace {

constexpr int kMinExponent = -100;
constexpr int kMaxExponent = 128;
constexpr int kReadAttempts = 4;

// The smallest e with m * 2^(15 - e) <= 32767 (clamped): int16 mantissas of the tick's values.
int Exponent(float m) {
  if (!(m > 0.0f)) return kMinExponent;
  int e = 0;
  const float f = std::frexp(m, &e);  // m = f * 2^e, f in [0.5, 1): m * 2^(15 - e) < 32768
  if (f * 32768.0f > 32767.0f) ++e;
  return std::clamp(e, kMinExponent, kMaxExponent);
}

// 2^k as a float (k within the float exponent range).
float Pow2(int k) { return std::ldexp(1.0f, k); }

float HorizontalMax(__m128 v) {
  v = _mm_max_ps(v, _mm_shuffle_ps(v, v, _MM_SHUFFLE(1, 0, 3, 2)));
  v = _mm_max_ps(v, _mm_shuffle_ps(v, v, _MM_SHUFFLE(2, 3, 0, 1)));
  return _mm_cvtss_f32(v);
}

uint64_t Pack(float a, float b) {
  return static_cast<uint64_t>(std::bit_cast<uint32_t>(a)) |
         static_cast<uint64_t>(std::bit_cast<uint32_t>(b)) << 32;
}

float FrobeniusNorm3(const glm::mat4& m) {
  float s = 0.0f;
  for (int c = 0; c < 3; ++c) s += glm::dot(glm::vec3(m[c]), glm::vec3(m[c]));
  return std::sqrt(s);
}

}  // namespace

WorldHistory::WorldHistory(std::span<const glm::mat4> binds, int capacity)
    : joints_(static_cast<int>(binds.size())),
      capacity_(capacity < 1 ? 1 : capacity),
      stride_(kHeaderWords + 3 * binds.size()),
      binds_(binds.begin(), binds.end()),
      words_storage_(new std::atomic<uint64_t>[static_cast<size_t>(capacity_) * stride_]),
      words_(words_storage_.get(), static_cast<size_t>(capacity_) * stride_) {
  for (std::atomic<uint64_t>& w : words_) w.store(0, std::memory_order_relaxed);
}

void WorldHistory::Record(uint32_t tick, const glm::mat4& model,
                          std::span<const glm::mat4> palette) {
  const int n = joints_;
  // The slot was last written `capacity` ticks ago: fetch its lines now so that the stores below
  // do not wait for them (behind them, the rest of the tick would).
  const size_t base = SlotBase(tick);
  std::atomic<uint64_t>* w = &words_[base];
  for (size_t k = 0; k < stride_; k += 8) __builtin_prefetch(w + k, 1);
  __builtin_prefetch(w + stride_ - 1, 1);
  bool valid = palette.size() == static_cast<size_t>(n);
  // Pass 1: the largest magnitudes (3x3 parts, translations) and whether all is finite.
  const __m128 xyz = _mm_castsi128_ps(_mm_setr_epi32(-1, -1, -1, 0));
  const __m128 sign = _mm_set1_ps(-0.0f);
  __m128 max_linear = _mm_setzero_ps(), max_translation = _mm_setzero_ps();
  __m128 not_finite = _mm_setzero_ps();
  for (int j = 0; j < n && valid; ++j) {
    const float* p = &palette[static_cast<size_t>(j)][0][0];
    const __m128 c0 = _mm_loadu_ps(p), c1 = _mm_loadu_ps(p + 4), c2 = _mm_loadu_ps(p + 8),
                 c3 = _mm_loadu_ps(p + 12);
    const __m128 linear = _mm_max_ps(_mm_max_ps(_mm_andnot_ps(sign, c0), _mm_andnot_ps(sign, c1)),
                                     _mm_andnot_ps(sign, c2));
    max_linear = _mm_max_ps(max_linear, _mm_and_ps(linear, xyz));
    max_translation = _mm_max_ps(max_translation, _mm_and_ps(_mm_andnot_ps(sign, c3), xyz));
    // Unordered with itself: NaN; an infinity shows as an infinite maximum.
    not_finite = _mm_or_ps(not_finite, _mm_or_ps(_mm_cmpunord_ps(c0, c1), _mm_cmpunord_ps(c2, c3)));
  }
  const float m_linear = HorizontalMax(max_linear), m_translation = HorizontalMax(max_translation);
  valid = valid && _mm_movemask_ps(not_finite) == 0 && std::isfinite(m_linear) &&
          std::isfinite(m_translation);
  for (int c = 0; c < 4 && valid; ++c) {
    for (int r = 0; r < 3; ++r) valid = valid && std::isfinite(model[c][r]);
  }
  const int e_linear = Exponent(m_linear), e_translation = Exponent(m_translation);

  const uint64_t sequence = w[0].load(std::memory_order_relaxed);
  w[0].store(sequence + 1, std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_release);
  w[1].store(static_cast<uint64_t>(tick) | static_cast<uint64_t>(valid ? 1 : 0) << 32 |
                 static_cast<uint64_t>(static_cast<uint8_t>(e_linear)) << 40 |
                 static_cast<uint64_t>(static_cast<uint8_t>(e_translation)) << 48,
             std::memory_order_relaxed);
  float m[12];  // 3x4 column-major
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 3; ++r) m[c * 3 + r] = model[c][r];
  }
  for (int k = 0; k < 6; ++k)
    w[2 + k].store(Pack(m[2 * k], m[2 * k + 1]), std::memory_order_relaxed);
  if (valid) {
    // Pass 2: 12 int16 per joint: the 3x3 by columns, then the translation. The scales are powers
    // of two (exact); rounding is to nearest, ties to even.
    const __m128 s_linear = _mm_set1_ps(Pow2(15 - e_linear));
    const __m128 s_last = _mm_setr_ps(Pow2(15 - e_linear), Pow2(15 - e_translation),
                                      Pow2(15 - e_translation), Pow2(15 - e_translation));
    std::atomic<uint64_t>* joint = w + kHeaderWords;
    for (int j = 0; j < n; ++j, joint += 3) {
      const float* p = &palette[static_cast<size_t>(j)][0][0];
      const __m128 c0 = _mm_loadu_ps(p), c1 = _mm_loadu_ps(p + 4), c2 = _mm_loadu_ps(p + 8),
                   c3 = _mm_loadu_ps(p + 12);
      // (c0x c0y c0z c1x), (c1y c1z c2x c2y), (c2z c3x c3y c3z)
      const __m128 u = _mm_shuffle_ps(c0, c1, _MM_SHUFFLE(0, 0, 2, 2));
      const __m128 r0 = _mm_shuffle_ps(c0, u, _MM_SHUFFLE(2, 0, 1, 0));
      const __m128 r1 = _mm_shuffle_ps(c1, c2, _MM_SHUFFLE(1, 0, 2, 1));
      const __m128 v = _mm_shuffle_ps(c2, c3, _MM_SHUFFLE(0, 0, 2, 2));
      const __m128 r2 = _mm_shuffle_ps(v, c3, _MM_SHUFFLE(2, 1, 2, 0));
      const __m128i first = _mm_packs_epi32(_mm_cvtps_epi32(_mm_mul_ps(r0, s_linear)),
                                            _mm_cvtps_epi32(_mm_mul_ps(r1, s_linear)));
      const __m128i last = _mm_cvtps_epi32(_mm_mul_ps(r2, s_last));
      const __m128i second = _mm_packs_epi32(last, last);
      joint[0].store(static_cast<uint64_t>(_mm_cvtsi128_si64(first)), std::memory_order_relaxed);
      joint[1].store(static_cast<uint64_t>(_mm_cvtsi128_si64(_mm_unpackhi_epi64(first, first))),
                     std::memory_order_relaxed);
      joint[2].store(static_cast<uint64_t>(_mm_cvtsi128_si64(second)), std::memory_order_relaxed);
    }
  }
  w[0].store(sequence + 2, std::memory_order_release);
  newest_.store(tick, std::memory_order_release);
  any_.store(true, std::memory_order_release);
}

bool WorldHistory::Read(uint32_t tick, std::vector<uint64_t>& words, Decoded& header) const {
  // The window: (newest - capacity, newest]; a slot may still hold an older tick when the ticks
  // that would have overwritten it were skipped.
  if (!any_.load(std::memory_order_acquire) ||
      newest_.load(std::memory_order_acquire) - tick >= static_cast<uint32_t>(capacity_)) {
    return false;
  }
  const size_t base = SlotBase(tick);
  words.resize(stride_);
  for (int attempt = 0; attempt < kReadAttempts; ++attempt) {
    const uint64_t before = words_[base].load(std::memory_order_acquire);
    if ((before & 1) != 0) continue;  // being written
    for (size_t k = 1; k < stride_; ++k)
      words[k] = words_[base + k].load(std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_acquire);
    if (words_[base].load(std::memory_order_relaxed) != before) continue;
    if (before == 0) return false;  // never written
    const uint64_t h = words[1];
    if (static_cast<uint32_t>(h) != tick || ((h >> 32) & 1) == 0) return false;
    header.tick = tick;
    header.linear_exponent = static_cast<int8_t>(static_cast<uint8_t>(h >> 40));
    header.translation_exponent = static_cast<int8_t>(static_cast<uint8_t>(h >> 48));
    float m[12];
    for (int k = 0; k < 6; ++k) {
      const uint64_t v = words[2 + static_cast<size_t>(k)];
      m[2 * k] = std::bit_cast<float>(static_cast<uint32_t>(v));
      m[2 * k + 1] = std::bit_cast<float>(static_cast<uint32_t>(v >> 32));
    }
    header.model = glm::mat4(1.0f);
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 3; ++r) header.model[c][r] = m[c * 3 + r];
    }
    return true;
  }
  return false;
}

bool WorldHistory::FindPalette(uint32_t tick, std::vector<glm::mat4>& palette,
                               glm::mat4& model) const {
  std::vector<uint64_t> words;
  Decoded header;
  if (!Read(tick, words, header)) return false;
  const float s_linear = Pow2(header.linear_exponent - 15);
  const float s_translation = Pow2(header.translation_exponent - 15);
  palette.assign(static_cast<size_t>(joints_), glm::mat4(1.0f));
  for (int j = 0; j < joints_; ++j) {
    int16_t q[12];
    std::memcpy(q, &words[kHeaderWords + 3 * static_cast<size_t>(j)], sizeof(q));
    glm::mat4& p = palette[static_cast<size_t>(j)];
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 3; ++r) {
        p[c][r] = static_cast<float>(q[c * 3 + r]) * (c < 3 ? s_linear : s_translation);
      }
    }
  }
  model = header.model;
  return true;
}

bool WorldHistory::Find(uint32_t tick, std::vector<std::array<float, 12>>& out) const {
  std::vector<glm::mat4> palette;
  glm::mat4 model;
  if (!FindPalette(tick, palette, model)) return false;
  out.resize(static_cast<size_t>(joints_));
  for (int j = 0; j < joints_; ++j) {
    const glm::mat4 world =
        model * palette[static_cast<size_t>(j)] * binds_[static_cast<size_t>(j)];
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 3; ++r)
        out[static_cast<size_t>(j)][static_cast<size_t>(c * 3 + r)] = world[c][r];
    }
  }
  return true;
}

bool WorldHistory::ErrorBound(uint32_t tick, std::vector<Bound>& out) const {
  std::vector<uint64_t> words;
  Decoded header;
  if (!Read(tick, words, header)) return false;
  const float d_linear = Pow2(header.linear_exponent - 16);
  const float d_translation = Pow2(header.translation_exponent - 16);
  const float model_norm = FrobeniusNorm3(header.model);  // bounds the spectral norm
  out.resize(static_cast<size_t>(joints_));
  for (int j = 0; j < joints_; ++j) {
    const glm::mat4& b = binds_[static_cast<size_t>(j)];
    out[static_cast<size_t>(j)].translation =
        model_norm *
        (3.0f * d_linear * glm::length(glm::vec3(b[3])) + std::sqrt(3.0f) * d_translation);
    out[static_cast<size_t>(j)].linear = model_norm * 3.0f * d_linear * FrobeniusNorm3(b);
  }
  return true;
}

bool WorldHistory::Range(uint32_t* oldest, uint32_t* newest) const {
  if (!any_.load(std::memory_order_acquire)) return false;
  const uint32_t last = newest_.load(std::memory_order_acquire);
  uint32_t first = last;
  for (int s = 0; s < capacity_; ++s) {
    const size_t base = static_cast<size_t>(s) * stride_;
    if (words_[base].load(std::memory_order_acquire) == 0) continue;
    const uint64_t h = words_[base + 1].load(std::memory_order_relaxed);
    const uint32_t t = static_cast<uint32_t>(h);
    const uint32_t age = last - t;
    if (((h >> 32) & 1) != 0 && age < static_cast<uint32_t>(capacity_) && age > last - first) {
      first = t;
    }
  }
  *oldest = first;
  *newest = last;
  return true;
}

}  // namespace posecast::daemon
