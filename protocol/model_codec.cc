#include "protocol/model_codec.h"

#include <bit>
#include <cmath>

namespace posecast::protocol {

namespace {

using compact::PredictionAges;

constexpr int kModelFloats = 12;
constexpr int kRawModelBits = 32 * kModelFloats;
constexpr uint32_t kMaxGroupCode = 33;  // code 2 + k, k = 0 ..= 31

// The prediction of each of the 12 keys (PROTOCOL.md §7.4: the joints' Predict on keys).
void PredictKeys(const float* a, const float* b, const PredictionAges& ages,
                 int64_t pred[kModelFloats]) {
  for (int k = 0; k < kModelFloats; ++k) {
    const int32_t key_b = b != nullptr ? ModelKey(b[k]) : 0;
    pred[k] = compact::Predict(ModelKey(a[k]), b != nullptr ? &key_b : nullptr, ages);
  }
}

}  // namespace

int32_t ModelKey(float f) {
  const uint32_t bits = std::bit_cast<uint32_t>(f);
  if ((bits & 0x80000000u) == 0) return static_cast<int32_t>(bits);
  return -1 - static_cast<int32_t>(bits & 0x7FFFFFFFu);
}

float ModelFloatFromKey(int32_t key) {
  if (key >= 0) return std::bit_cast<float>(static_cast<uint32_t>(key));
  return std::bit_cast<float>(0x80000000u | static_cast<uint32_t>(-1 - key));
}

bool WriteModel(BitWriter& w, const float current[12], const float* a, const float* b,
                const PredictionAges& ages) {
  if (a == nullptr) {
    for (int k = 0; k < kModelFloats; ++k) compact::WriteFloatBits(w, current[k]);
    return w.error() == WireError::kNone;
  }
  bool changed = false;
  for (int k = 0; k < kModelFloats && !changed; ++k) changed = !compact::SameBits(current[k], a[k]);
  if (!w.Bits(changed ? 1 : 0, 1) || !changed) return w.error() == WireError::kNone;
  int64_t pred[kModelFloats];
  PredictKeys(a, b, ages, pred);
  uint32_t z[kModelFloats];
  bool fits = true;
  for (int k = 0; k < kModelFloats; ++k) {
    const int64_t residual = static_cast<int64_t>(ModelKey(current[k])) - pred[k];
    fits = fits && residual >= INT32_MIN && residual <= INT32_MAX;
    z[k] = fits ? ZigZag(static_cast<int32_t>(residual)) : 0;
  }
  int bits = 0;
  for (int g = 0; g < 4 && fits; ++g) bits += compact::GroupCodeBits(z + 3 * g);
  const bool predicted = fits && bits < kRawModelBits;
  w.Bits(predicted ? 1 : 0, 1);
  for (int g = 0; g < 4 && predicted; ++g) compact::WriteOrderGroup(w, z + 3 * g);
  for (int k = 0; k < kModelFloats && !predicted; ++k) compact::WriteFloatBits(w, current[k]);
  return w.error() == WireError::kNone;
}

bool ReadModel(BitReader& r, const float* a, const float* b, const PredictionAges& ages,
               float out[12]) {
  uint32_t changed = 1;
  if (a != nullptr && !r.Bits(changed, 1)) return false;
  if (changed == 0) {
    for (int k = 0; k < kModelFloats; ++k) out[k] = a[k];
    return true;
  }
  uint32_t predicted = 0;
  if (a != nullptr && !r.Bits(predicted, 1)) return false;
  if (predicted == 0) {
    for (int k = 0; k < kModelFloats; ++k) {
      if (!compact::ReadFloatBits(r, out[k])) return false;
    }
  } else {
    int64_t pred[kModelFloats];
    PredictKeys(a, b, ages, pred);
    for (int g = 0; g < 4; ++g) {
      uint32_t code = 0;
      int64_t residual[3];
      if (!r.Gamma(code, 5)) return false;
      if (code > kMaxGroupCode) return r.Fail(WireError::kOutOfRange);
      if (!compact::ReadOrderValues(r, code, residual)) return false;
      for (int c = 0; c < 3; ++c) {
        const int64_t key = pred[3 * g + c] + residual[c];
        if (key < INT32_MIN || key > INT32_MAX) return r.Fail(WireError::kOutOfRange);
        const float f = ModelFloatFromKey(static_cast<int32_t>(key));
        if (!std::isfinite(f)) return r.Fail(WireError::kNotFinite);
        out[3 * g + c] = f;
      }
    }
  }
  if (a == nullptr) return true;
  // "changed" means bitwise different from a's: the unchanged model has one encoding.
  for (int k = 0; k < kModelFloats; ++k) {
    if (!compact::SameBits(out[k], a[k])) return true;
  }
  return r.Fail(WireError::kOutOfRange);
}

}  // namespace posecast::protocol
