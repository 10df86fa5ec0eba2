// Integer prediction and Exp-Golomb groups of the compact payload (PROTOCOL.md §7.4), shared by
// the joint coder (palette_codec.cc) and the model-matrix coder (model_codec.cc).
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>

#include "protocol/wire.h"

namespace posecast::protocol::compact {

// Rounded division with floor semantics: round(num / den) with ties towards +infinity, den > 0.
inline int64_t RoundDiv(int64_t num, int64_t den) {
  const int64_t n2 = 2 * num + den;
  const int64_t d2 = 2 * den;
  int64_t q = n2 / d2;
  if ((n2 % d2 != 0) && ((n2 < 0) != (d2 < 0))) --q;
  return q;
}

// Ages of a block's baselines. When gap_b divides age_a (the steady state: consecutive acked
// ticks), the rounded division is exact and becomes one multiplication.
struct PredictionAges {
  uint32_t age_a = 0;
  uint32_t gap_b = 0;
  int64_t multiplier = 0;  // age_a / gap_b when exact, else 0

  PredictionAges(uint32_t age, uint32_t gap) : age_a(age), gap_b(gap) {
    if (gap != 0 && age % gap == 0) multiplier = age / gap;
  }
};

// Prediction for one integer component: A when there is no b, else A + RoundDiv((A - B) * age_a,
// gap_b). |A - B| < 2^32 and age_a < 2^16, so every product stays below 2^48.
inline int64_t Predict(int32_t a, const int32_t* b, const PredictionAges& ages) {
  if (b == nullptr) return a;
  const int64_t slope = static_cast<int64_t>(a) - *b;
  if (ages.multiplier != 0) return static_cast<int64_t>(a) + slope * ages.multiplier;
  return static_cast<int64_t>(a) + RoundDiv(slope * static_cast<int64_t>(ages.age_a), ages.gap_b);
}

inline int GammaBits(uint64_t v) { return 2 * (std::bit_width(v) - 1) + 1; }

// Exp-Golomb order k: gamma((z >> k) + 1), then the low k bits of z.
inline bool WriteExpGolomb(BitWriter& w, uint32_t z, int k) {
  const uint32_t high = (z >> k) + 1;  // callers ensure no overflow (see BestOrder)
  return w.Gamma(high) && w.Bits(z & ((1u << k) - 1u), k);
}

inline bool ReadExpGolomb(BitReader& r, int k, uint32_t& z) {
  uint32_t high = 0;
  if (!r.Gamma(high, 31)) return false;
  const uint64_t top = static_cast<uint64_t>(high - 1) << k;
  if (top > 0xFFFFFFFFull) return r.Fail(WireError::kOutOfRange);
  uint32_t low = 0;
  if (!r.Bits(low, k)) return false;
  z = static_cast<uint32_t>(top) | low;
  return true;
}

// Bits of three values in order k, the group's gamma(k + 2) code included.
inline int ExpGolombGroupBits(const uint32_t z[3], int k) {
  int bits = GammaBits(static_cast<uint64_t>(k) + 2);
  for (int c = 0; c < 3; ++c) {
    bits += k + GammaBits((static_cast<uint64_t>(z[c]) >> k) + 1);
  }
  return bits;
}

// Order k (0..31) with the fewest bits for three values; -1 when all are zero.
inline int BestOrder(const uint32_t z[3]) {
  if ((z[0] | z[1] | z[2]) == 0) return -1;
  int best = -1;
  int best_bits = 0;
  // From k = bit_width(max) on every high part is 1 and the cost only grows with k, so larger
  // orders never win: the search is exact over [0, bit_width(max)].
  const int last = std::min(31, static_cast<int>(std::bit_width(std::max({z[0], z[1], z[2]}))));
  for (int k = 0; k <= last; ++k) {
    bool fits = true;
    for (int c = 0; c < 3; ++c) {
      if ((static_cast<uint64_t>(z[c]) >> k) + 1 > 0xFFFFFFFFull) fits = false;
    }
    const int bits = ExpGolombGroupBits(z, k);
    if (fits && (best < 0 || bits < best_bits)) {
      best = k;
      best_bits = bits;
    }
  }
  return best;
}

// A whole group's bits: gamma(1) when all three are zero, else the best order's.
inline int GroupCodeBits(const uint32_t z[3]) {
  const int k = BestOrder(z);
  return k < 0 ? 1 : ExpGolombGroupBits(z, k);
}

// gamma(code), then for code 2 + k three eg_k values (code 1: all three zero).
inline bool WriteOrderGroup(BitWriter& w, const uint32_t z[3]) {
  const int order = BestOrder(z);
  if (!w.Gamma(static_cast<uint32_t>(order + 2))) return false;
  for (int c = 0; c < 3 && order >= 0; ++c) {
    if (!WriteExpGolomb(w, z[c], order)) return false;
  }
  return true;
}

// Three values after a code already read (1 ..= 33); zeros for code 1.
inline bool ReadOrderValues(BitReader& r, uint32_t code, int64_t out[3]) {
  for (int c = 0; c < 3; ++c) {
    uint32_t z = 0;
    if (code > 1 && !ReadExpGolomb(r, static_cast<int>(code) - 2, z)) return false;
    out[c] = UnZigZag(z);
  }
  return true;
}

// A float as its 32 IEEE bits; the reader refuses NaN and infinities.
inline bool WriteFloatBits(BitWriter& w, float f) { return w.Bits(std::bit_cast<uint32_t>(f), 32); }

inline bool ReadFloatBits(BitReader& r, float& f) {
  uint32_t u = 0;
  if (!r.Bits(u, 32)) return false;
  const float v = std::bit_cast<float>(u);
  if (!std::isfinite(v)) return r.Fail(WireError::kNotFinite);
  f = v;
  return true;
}

inline bool SameBits(float a, float b) {
  return std::bit_cast<uint32_t>(a) == std::bit_cast<uint32_t>(b);
}

}  // namespace posecast::protocol::compact
