// The model matrix in compact blocks (PROTOCOL.md §7.4 item 1): exact for every finite float,
// a few bits for a walking character, raw when the key residuals would not fit or cost more.
#include "protocol/model_codec.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>
#include <limits>
#include <random>
#include <vector>

#include "protocol/palette_codec.h"
#include "tests/protocol/synthetic_rig.h"

namespace posecast::protocol {
namespace {

using compact::PredictionAges;

uint32_t Bits(float f) { return std::bit_cast<uint32_t>(f); }

bool SameModel(const float a[12], const float b[12]) {
  for (int k = 0; k < 12; ++k) {
    if (Bits(a[k]) != Bits(b[k])) return false;
  }
  return true;
}

TEST(ModelKey, IsAnOrderedBijection) {
  EXPECT_EQ(ModelKey(0.0f), 0);
  EXPECT_EQ(ModelKey(-0.0f), -1);
  EXPECT_EQ(ModelKey(std::numeric_limits<float>::denorm_min()), 1);
  EXPECT_EQ(ModelKey(-std::numeric_limits<float>::denorm_min()), -2);
  EXPECT_EQ(ModelKey(std::numeric_limits<float>::infinity()), 0x7F800000);
  EXPECT_EQ(ModelKey(-std::numeric_limits<float>::infinity()), -1 - 0x7F800000);
  EXPECT_EQ(Bits(ModelFloatFromKey(-1)), 0x80000000u);
  EXPECT_EQ(Bits(ModelFloatFromKey(INT32_MIN)), 0xFFFFFFFFu);
  EXPECT_EQ(Bits(ModelFloatFromKey(INT32_MAX)), 0x7FFFFFFFu);
  std::mt19937 gen(7);
  std::vector<float> finite;
  for (int i = 0; i < 20000; ++i) {
    const uint32_t u = static_cast<uint32_t>(gen());
    const float f = std::bit_cast<float>(u);
    EXPECT_EQ(Bits(ModelFloatFromKey(ModelKey(f))), u);
    if (std::isfinite(f)) finite.push_back(f);
  }
  for (size_t i = 1; i < finite.size(); ++i) {
    const float x = finite[i - 1], y = finite[i];
    if (x < y) {
      EXPECT_LT(ModelKey(x), ModelKey(y)) << x << " " << y;
    } else if (x > y) {
      EXPECT_GT(ModelKey(x), ModelKey(y)) << x << " " << y;
    }
  }
}

// One compact pose per tick of a character walking and turning across the origin; some ticks
// carry -0.0, denormals and huge values in the model.
struct Walk {
  testing::SyntheticRig rig = testing::MakeSyntheticRig();
  QuantizedPose joints;  // the same joints every tick: only the model moves

  Walk() {
    std::vector<glm::mat4> palette, scratch(rig.num_joints());
    rig.Palette(0.25, palette);
    joints.Resize(rig.codec);
    PoseInput in;
    in.palette = palette;
    EXPECT_EQ(QuantizePose(rig.codec, in, nullptr, scratch, joints), WireError::kNone);
  }

  // Straight on until tick 1200, then turning; `specials` off: only the walk.
  static void Model(uint32_t tick, float out[12], bool specials = true) {
    const float t = static_cast<float>(tick) / 60.0f;
    const float yaw = tick < 1200 ? 0.0f : 0.02f * static_cast<float>(tick - 1200);
    glm::mat4 m = glm::translate(glm::mat4(1.0f), glm::vec3(-2.0f + 1.5f * t, 0.0f, 1.0f - t));
    m = glm::rotate(m, yaw, glm::vec3(0, 1, 0));
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 3; ++r) out[c * 3 + r] = m[c][r];
    }
    if (!specials) return;
    if (tick % 7 == 0) out[1] = -0.0f;
    if (tick % 11 == 0)
      out[2] = std::numeric_limits<float>::denorm_min() * static_cast<float>(tick);
    if (tick % 13 == 0) out[10] = (tick % 2 == 0 ? 3.0e38f : -3.0e38f);
    if (tick % 17 == 0) out[5] = -std::numeric_limits<float>::min();
  }

  QuantizedPose At(uint32_t tick, bool specials = true) const {
    QuantizedPose q = joints;
    q.tick = tick;
    Model(tick, q.model, specials);
    return q;
  }
};

WireError RoundTrip(const Walk& walk, const QuantizedPose& cur, Baselines base, QuantizedPose& out,
                    size_t* bytes = nullptr) {
  std::vector<uint8_t> buf(8192);
  size_t written = 0;
  const WireError e = WriteCompactBlock(walk.rig.codec, 1, cur, base, {}, buf, written);
  if (e != WireError::kNone) return e;
  if (bytes != nullptr) *bytes = written;
  ByteReader r(std::span<const uint8_t>(buf.data(), written));
  BlockHeader h;
  if (!ReadBlockHeader(r, h)) return r.error();
  out.Resize(walk.rig.codec);
  return DecodeCompactBlock(walk.rig.codec, h, cur.tick, base, out);
}

TEST(ModelCodec, TravellingAndTurningModelIsBitExactAgainstEveryBaselineChoice) {
  const Walk walk;
  std::vector<QuantizedPose> poses;
  for (uint32_t t = 0; t < 400; ++t) poses.push_back(walk.At(1000 + t));
  int checked = 0;
  for (size_t t = 8; t < poses.size(); ++t) {
    const QuantizedPose& cur = poses[t];
    // Keyframe; one baseline; two consecutive; two with ages that do not divide (RoundDiv).
    const Baselines choices[] = {{},
                                 {&poses[t - 1], nullptr},
                                 {&poses[t - 1], &poses[t - 2]},
                                 {&poses[t - 3], &poses[t - 5]},
                                 {&poses[t - 2], &poses[t - 7]}};
    for (const Baselines& base : choices) {
      QuantizedPose out;
      ASSERT_EQ(RoundTrip(walk, cur, base, out), WireError::kNone) << "tick " << cur.tick;
      ASSERT_TRUE(SameModel(out.model, cur.model)) << "tick " << cur.tick;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 392 * 5);
}

TEST(ModelCodec, StraightWalkCostsAFewBytes) {
  const Walk walk;
  for (uint32_t t = 1002; t < 1200; t += 9) {
    const QuantizedPose b = walk.At(t - 2, false), a = walk.At(t - 1, false);
    const QuantizedPose cur = walk.At(t, false);
    QuantizedPose still = cur;  // the same joints and a's model: the model costs one bit
    std::copy(a.model, a.model + 12, still.model);
    QuantizedPose out;
    size_t moving_bytes = 0, still_bytes = 0;
    ASSERT_EQ(RoundTrip(walk, cur, {&a, &b}, out, &moving_bytes), WireError::kNone);
    ASSERT_TRUE(SameModel(out.model, cur.model));
    ASSERT_EQ(RoundTrip(walk, still, {&a, &b}, out, &still_bytes), WireError::kNone);
    EXPECT_LE(moving_bytes, still_bytes + 3) << "tick " << t;
    // Against one baseline (no velocity) it is still far below the 48 raw bytes.
    ASSERT_EQ(RoundTrip(walk, cur, {&a, nullptr}, out, &moving_bytes), WireError::kNone);
    ASSERT_EQ(RoundTrip(walk, still, {&a, nullptr}, out, &still_bytes), WireError::kNone);
    EXPECT_LE(moving_bytes, still_bytes + 12) << "tick " << t;
  }
}

// The model field alone, written and read back; `predicted` is the bit after "changed".
struct ModelField {
  std::vector<uint8_t> bytes = std::vector<uint8_t>(128);
  size_t size = 0;
  bool predicted = false;

  void Write(const float cur[12], const float* a, const float* b, PredictionAges ages) {
    BitWriter w(bytes);
    ASSERT_TRUE(WriteModel(w, cur, a, b, ages));
    size = w.Finish();
    BitReader r(std::span<const uint8_t>(bytes.data(), size));
    uint32_t changed = 0, p = 0;
    ASSERT_TRUE(r.Bits(changed, 1) && r.Bits(p, 1));
    ASSERT_EQ(changed, 1u);
    predicted = p != 0;
  }
  WireError Read(const float* a, const float* b, PredictionAges ages, float out[12]) const {
    BitReader r(std::span<const uint8_t>(bytes.data(), size));
    if (!ReadModel(r, a, b, ages, out) || !r.FinishExact()) return r.error();
    return WireError::kNone;
  }
};

TEST(ModelCodec, ResidualBeyondInt32FallsBackToRaw) {
  float b[12], a[12], cur[12];
  for (int k = 0; k < 12; ++k) {
    b[k] = -3.0e38f;  // key about -2^31
    a[k] = 3.0e38f;   // key about +2^31: the prediction for the next tick is about 3 * 2^31
    cur[k] = 1.0f;
  }
  ModelField f;
  f.Write(cur, a, b, PredictionAges(1, 1));
  EXPECT_FALSE(f.predicted);
  EXPECT_EQ(f.size, (2 + 384 + 7) / 8u);
  float out[12];
  ASSERT_EQ(f.Read(a, b, PredictionAges(1, 1), out), WireError::kNone);
  EXPECT_TRUE(SameModel(out, cur));
  // Against one baseline a value next to a's is predicted.
  for (int k = 0; k < 12; ++k) cur[k] = std::nextafter(a[k], 0.0f);
  f.Write(cur, a, nullptr, PredictionAges(1, 0));
  EXPECT_TRUE(f.predicted);
  ASSERT_EQ(f.Read(a, nullptr, PredictionAges(1, 0), out), WireError::kNone);
  EXPECT_TRUE(SameModel(out, cur));
}

TEST(ModelCodec, ChoosesRawWhenResidualsCostMore) {
  float a[12], cur[12];
  std::mt19937 gen(3);
  for (int k = 0; k < 12; ++k) {
    a[k] = std::bit_cast<float>(static_cast<uint32_t>(gen()) & 0x3FFFFFFFu);  // positive, finite
    cur[k] =
        -std::bit_cast<float>(static_cast<uint32_t>(gen()) & 0x3FFFFFFFu);  // far away, other sign
  }
  ModelField f;
  f.Write(cur, a, nullptr, PredictionAges(1, 0));
  EXPECT_FALSE(f.predicted);
  float out[12];
  ASSERT_EQ(f.Read(a, nullptr, PredictionAges(1, 0), out), WireError::kNone);
  EXPECT_TRUE(SameModel(out, cur));
}

// Hand-made predicted model fields against baseline a = identity (c = 1).
struct HostileModel {
  float a[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
  std::vector<uint8_t> bytes = std::vector<uint8_t>(128);

  // changed, predicted, then group 0 with residual z0 (zigzag) on its key `at` (a's 1.0 or 0.0)
  // and zero for the rest; groups 1..3 zero (code 1).
  WireError Decode(uint32_t z0, int at, uint32_t group_code = 33) {
    std::fill(bytes.begin(), bytes.end(), 0);
    BitWriter w(bytes);
    w.Bits(1, 1);
    w.Bits(1, 1);
    const int k = static_cast<int>(group_code) - 2;
    w.Gamma(group_code);
    for (int c = 0; c < 3; ++c) compact::WriteExpGolomb(w, c == at ? z0 : 0u, k);
    for (int g = 1; g < 4; ++g) w.Gamma(1);
    BitReader r(std::span<const uint8_t>(bytes.data(), w.Finish()));
    float out[12];
    if (!ReadModel(r, a, nullptr, PredictionAges(1, 0), out)) return r.error();
    return r.FinishExact() ? WireError::kNone : r.error();
  }
};

TEST(ModelCodec, RefusesKeysOutsideInt32OrNotFinite) {
  HostileModel h;
  // Key 0: a's 1.0; key 1: a's 0.0 (key 0, so the residual is the decoded key).
  EXPECT_EQ(h.Decode(ZigZag(1), 0), WireError::kNone);                     // 1.0 + one ulp
  EXPECT_EQ(h.Decode(ZigZag(INT32_MAX), 0), WireError::kOutOfRange);       // beyond 2^31 - 1
  EXPECT_EQ(h.Decode(ZigZag(0x7F7FFFFF), 1), WireError::kNone);            // FLT_MAX
  EXPECT_EQ(h.Decode(ZigZag(0x7F800000), 1), WireError::kNotFinite);       // +infinity
  EXPECT_EQ(h.Decode(ZigZag(0x7FC00000), 1), WireError::kNotFinite);       // a NaN
  EXPECT_EQ(h.Decode(ZigZag(-1 - 0x7F7FFFFF), 1), WireError::kNone);       // -FLT_MAX
  EXPECT_EQ(h.Decode(ZigZag(-1 - 0x7F800000), 1), WireError::kNotFinite);  // -infinity
  EXPECT_EQ(h.Decode(ZigZag(INT32_MIN), 1), WireError::kNotFinite);        // bits 0xFFFFFFFF
}

TEST(ModelCodec, RefusesGroupCodeAbove33AndAChangedModelEqualToA) {
  HostileModel h;
  std::fill(h.bytes.begin(), h.bytes.end(), 0);
  {
    BitWriter w(h.bytes);
    w.Bits(1, 1);
    w.Bits(1, 1);
    w.Gamma(34);
    BitReader r(std::span<const uint8_t>(h.bytes.data(), w.Finish()));
    float out[12];
    EXPECT_FALSE(ReadModel(r, h.a, nullptr, PredictionAges(1, 0), out));
    EXPECT_EQ(r.error(), WireError::kOutOfRange);
  }
  for (bool predicted : {true, false}) {  // "changed" to exactly a's floats: both refused
    std::fill(h.bytes.begin(), h.bytes.end(), 0);
    BitWriter w(h.bytes);
    w.Bits(1, 1);
    w.Bits(predicted ? 1 : 0, 1);
    for (int g = 0; g < 4 && predicted; ++g) w.Gamma(1);
    for (int k = 0; k < 12 && !predicted; ++k) w.Bits(Bits(h.a[k]), 32);
    BitReader r(std::span<const uint8_t>(h.bytes.data(), w.Finish()));
    float out[12];
    EXPECT_FALSE(ReadModel(r, h.a, nullptr, PredictionAges(1, 0), out));
    EXPECT_EQ(r.error(), WireError::kOutOfRange);
  }
  // With two baselines the prediction can equal the value while it differs from a: legitimate.
  float b[12], a[12], cur[12];
  for (int k = 0; k < 12; ++k) {
    b[k] = static_cast<float>(k);
    a[k] = std::nextafter(b[k], 100.0f);
    cur[k] = std::nextafter(a[k], 100.0f);
  }
  ModelField f;
  f.Write(cur, a, b, PredictionAges(1, 1));
  EXPECT_TRUE(f.predicted);
  EXPECT_EQ(f.size, 1u);  // changed, predicted, four gamma(1): 6 bits
  float out[12];
  ASSERT_EQ(f.Read(a, b, PredictionAges(1, 1), out), WireError::kNone);
  EXPECT_TRUE(SameModel(out, cur));
}

}  // namespace
}  // namespace posecast::protocol
