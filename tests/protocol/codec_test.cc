// Palette codecs on a synthetic rig: raw is exact; compact round-trips its integers exactly,
// stays within its bound under steady streaming, loss and reordering, decodes only against the
// baselines a block names, and splits into pieces that decode independently.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

#include "protocol/frame.h"
#include "tests/protocol/stream_sim.h"
#include "tests/protocol/synthetic_rig.h"

namespace posecast::protocol {
namespace {

using testing::MakeSyntheticRig;
using testing::SimulateStream;
using testing::StreamConfig;
using testing::SyntheticRig;

// Reference bit packing straight from PROTOCOL.md §2: bits fill each byte from its least
// significant bit; a gamma code is floor(log2 v) zeros, then v's bits from the top one down.
struct ReferenceBits {
  std::vector<uint8_t> bytes;
  size_t pos = 0;
  void Bit(uint32_t b) {
    if (pos % 8 == 0) bytes.push_back(0);
    bytes.back() = static_cast<uint8_t>(bytes.back() | ((b & 1u) << (pos % 8)));
    ++pos;
  }
  void Bits(uint32_t v, int n) {
    for (int i = 0; i < n; ++i) Bit(v >> i);
  }
  void Gamma(uint32_t v) {
    int top = 31;
    while (((v >> top) & 1u) == 0) --top;
    for (int i = 0; i < top; ++i) Bit(0);
    for (int i = top; i >= 0; --i) Bit(v >> i);
  }
};

TEST(BitCoding, MatchesReferencePackingAndRoundTrips) {
  uint64_t state = 0x9E3779B97F4A7C15ull;
  auto next = [&]() {
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return static_cast<uint32_t>(state >> 16);
  };
  for (int round = 0; round < 200; ++round) {
    ReferenceBits ref;
    std::vector<uint8_t> buffer(4096);
    BitWriter w(buffer);
    struct Item {
      bool gamma;
      uint32_t value;
      int bits;
    };
    std::vector<Item> items;
    for (int i = 0; i < 60; ++i) {
      const uint32_t r = next();
      const int bits = static_cast<int>(next() % 33);
      if (r % 3 == 0) {
        // Gamma values of every length, including those over 16 bits (codes longer than 32).
        const uint32_t v = std::max<uint32_t>(1u, next() >> (next() % 32));
        items.push_back({true, v, 0});
        ref.Gamma(v);
        ASSERT_TRUE(w.Gamma(v));
      } else {
        const uint32_t v = next();
        items.push_back({false, v, bits});
        ref.Bits(v, bits);
        ASSERT_TRUE(w.Bits(v, bits));
      }
    }
    const size_t used = w.Finish();
    ASSERT_EQ(used, ref.bytes.size());
    ASSERT_EQ(w.bits_written(), ref.pos);
    EXPECT_TRUE(std::equal(ref.bytes.begin(), ref.bytes.end(), buffer.begin()));
    BitReader r(std::span<const uint8_t>(buffer.data(), used));
    for (const Item& item : items) {
      uint32_t got = 0;
      if (item.gamma) {
        ASSERT_TRUE(r.Gamma(got, 31));
        EXPECT_EQ(got, item.value);
      } else {
        ASSERT_TRUE(r.Bits(got, item.bits));
        const uint32_t mask = item.bits == 32 ? 0xFFFFFFFFu : (1u << item.bits) - 1u;
        EXPECT_EQ(got, item.value & mask);
      }
    }
    EXPECT_TRUE(r.FinishExact());
  }
}

struct Fixture {
  SyntheticRig rig = MakeSyntheticRig();
  testing::PoseFunction pose = [this](uint32_t tick, std::vector<glm::mat4>& palette,
                                      std::vector<float>&) { rig.Palette(tick / 60.0, palette); };
  testing::SkinFunction skin = [this](const std::vector<glm::mat4>& palette,
                                      std::vector<glm::vec3>& out) { rig.Skin(palette, out); };

  QuantizedPose Quantize(uint32_t tick, const QuantizedPose* previous = nullptr) {
    std::vector<glm::mat4> palette, scratch(rig.num_joints());
    rig.Palette(tick / 60.0, palette);
    QuantizedPose q;
    q.Resize(rig.codec);
    PoseInput in;
    in.tick = tick;
    in.palette = palette;
    EXPECT_EQ(QuantizePose(rig.codec, in, previous, scratch, q), WireError::kNone);
    return q;
  }
};

bool SameJoints(const QuantizedPose& a, const QuantizedPose& b) {
  if (a.joints.size() != b.joints.size()) return false;
  for (size_t j = 0; j < a.joints.size(); ++j) {
    if (!(a.joints[j] == b.joints[j])) return false;
  }
  return true;
}

TEST(RigCodec, BuildsFinalizedTable) {
  Fixture f;
  const RigCodec& c = f.rig.codec;
  ASSERT_EQ(c.num_joints(), f.rig.num_joints());
  EXPECT_EQ(RigCodec(c).Finalize(), WireError::kNone);
  for (int j = 0; j < c.num_joints(); ++j) {
    EXPECT_GT(c.rotation_steps[j], 0.0f);
    EXPECT_GT(c.lever_arms[j], 0.0f);  // every joint has vertices here
  }
  EXPECT_NEAR(c.tolerance, 0.95f * 1e-4f * f.rig.size_h, 1e-9f);
}

TEST(CompactStream, SteadyStreamingWithinBound) {
  Fixture f;
  StreamConfig cfg;
  const auto stats = SimulateStream(f.rig.codec, f.pose, f.skin, cfg);
  std::printf("synthetic compact: %.3f B/joint/tick, max error %.3g (bound %.3g)\n",
              stats.bytes_per_joint_per_tick(f.rig.num_joints()), stats.max_vertex_error,
              1e-4 * f.rig.size_h);
  EXPECT_EQ(stats.frames_decoded, cfg.ticks);
  EXPECT_EQ(stats.raw_fallbacks, 0);
  EXPECT_EQ(stats.other_errors, 0);
  EXPECT_EQ(stats.keyframes_sent, cfg.downlink_ticks + cfg.uplink_ticks);
  EXPECT_LE(stats.max_vertex_error, 1e-4 * f.rig.size_h);
  EXPECT_LT(stats.bytes_per_joint_per_tick(f.rig.num_joints()), 48.0);
}

TEST(CompactStream, LossAndReorderingDecodeOnlyAgainstHeldBaselines) {
  Fixture f;
  StreamConfig cfg;
  cfg.loss = 0.2;
  cfg.reorder_jitter = 4;
  const auto stats = SimulateStream(f.rig.codec, f.pose, f.skin, cfg);
  EXPECT_GT(stats.frames_decoded, cfg.ticks / 2);
  EXPECT_EQ(stats.other_errors, 0);
  EXPECT_LE(stats.max_vertex_error, 1e-4 * f.rig.size_h);
}

TEST(RawStream, Exact) {
  Fixture f;
  StreamConfig cfg;
  cfg.encoding = Encoding::kRaw;
  cfg.ticks = 60;
  const auto stats = SimulateStream(f.rig.codec, f.pose, f.skin, cfg);
  EXPECT_EQ(stats.frames_decoded, cfg.ticks);
  EXPECT_EQ(stats.max_vertex_error, 0.0);
}

TEST(CompactBlock, RoundTripsIntegersExactly) {
  Fixture f;
  const QuantizedPose b = f.Quantize(100);
  const QuantizedPose a = f.Quantize(103, &b);
  const QuantizedPose cur = f.Quantize(106, &a);
  std::vector<uint8_t> buf(8192);
  for (int mode = 0; mode < 3; ++mode) {
    Baselines base;
    if (mode >= 1) base.a = &a;
    if (mode >= 2) base.b = &b;
    size_t written = 0;
    ASSERT_EQ(WriteCompactBlock(f.rig.codec, 42, cur, base, {}, buf, written), WireError::kNone);
    ByteReader r(std::span<const uint8_t>(buf.data(), written));
    BlockHeader h;
    ASSERT_TRUE(ReadBlockHeader(r, h));
    EXPECT_EQ(r.remaining(), 0u);
    EXPECT_EQ(h.entity_id, 42u);
    EXPECT_EQ(h.baseline_count, mode);
    QuantizedPose out;
    out.Resize(f.rig.codec);
    ASSERT_EQ(DecodeCompactBlock(f.rig.codec, h, 106, base, out), WireError::kNone);
    EXPECT_TRUE(SameJoints(out, cur)) << "mode " << mode;
    EXPECT_EQ(out.tick, 106u);
  }
}

TEST(CompactBlock, DeltaNeedsTheNamedBaselines) {
  Fixture f;
  const QuantizedPose a = f.Quantize(100);
  const QuantizedPose cur = f.Quantize(102, &a);
  std::vector<uint8_t> buf(8192);
  size_t written = 0;
  ASSERT_EQ(WriteCompactBlock(f.rig.codec, 1, cur, {&a, nullptr}, {}, buf, written),
            WireError::kNone);
  ByteReader r(std::span<const uint8_t>(buf.data(), written));
  BlockHeader h;
  ASSERT_TRUE(ReadBlockHeader(r, h));
  QuantizedPose out;
  out.Resize(f.rig.codec);
  EXPECT_EQ(DecodeCompactBlock(f.rig.codec, h, 102, {}, out), WireError::kMissingBaseline);
  const QuantizedPose other = f.Quantize(101);  // a pose, but not the tick the block names
  EXPECT_EQ(DecodeCompactBlock(f.rig.codec, h, 102, {&other, nullptr}, out),
            WireError::kMissingBaseline);
  EXPECT_EQ(DecodeCompactBlock(f.rig.codec, h, 102, {&a, nullptr}, out), WireError::kNone);
}

TEST(CompactBlock, PiecesDecodeIndependentlyAndFitDatagrams) {
  Fixture f;
  const QuantizedPose cur = f.Quantize(50);
  const int n = f.rig.num_joints();
  const uint16_t half = static_cast<uint16_t>(n / 2);
  std::vector<uint8_t> p1(2048), p2(2048);
  size_t w1 = 0, w2 = 0;
  ASSERT_EQ(WriteCompactBlock(f.rig.codec, 3, cur, {}, {0, half}, p1, w1), WireError::kNone);
  ASSERT_EQ(
      WriteCompactBlock(f.rig.codec, 3, cur, {}, {half, static_cast<uint16_t>(n - half)}, p2, w2),
      WireError::kNone);
  QuantizedPose out;
  out.Resize(f.rig.codec);
  // Second piece first: each decodes on its own into the same staging pose.
  for (auto [buf, size] : {std::pair{&p2, w2}, std::pair{&p1, w1}}) {
    ByteReader r(std::span<const uint8_t>(buf->data(), size));
    BlockHeader h;
    ASSERT_TRUE(ReadBlockHeader(r, h));
    EXPECT_TRUE(h.piece);
    ASSERT_EQ(DecodeCompactBlock(f.rig.codec, h, 50, {}, out), WireError::kNone);
  }
  EXPECT_TRUE(SameJoints(out, cur));
  // A buffer too small for the whole block reports kBufferFull so the caller can split.
  std::vector<uint8_t> tiny(w1 / 2);
  size_t written = 0;
  EXPECT_EQ(WriteCompactBlock(f.rig.codec, 3, cur, {}, {}, tiny, written), WireError::kBufferFull);
}

TEST(RawBlock, PiecesFit1200ByteDatagrams) {
  Fixture f;
  std::vector<glm::mat4> palette;
  f.rig.Palette(0.3, palette);
  PoseInput in;
  in.palette = palette;
  const int per_first = RawJointsPerBlock(f.rig.codec, 1200 - 16, true);
  const int per_other = RawJointsPerBlock(f.rig.codec, 1200 - 16, false);
  ASSERT_GT(per_first, 0);
  std::vector<uint8_t> buf(1200 - 16);
  std::vector<glm::mat4> decoded(palette.size());
  glm::mat4 model(0.0f);
  std::vector<float> morphs;
  int first = 0;
  while (first < f.rig.num_joints()) {
    const int count = std::min(first == 0 ? per_first : per_other, f.rig.num_joints() - first);
    size_t written = 0;
    ASSERT_EQ(
        WriteRawBlock(f.rig.codec, 9, in,
                      {static_cast<uint16_t>(first), static_cast<uint16_t>(count)}, buf, written),
        WireError::kNone);
    EXPECT_LE(written, buf.size());
    ByteReader r(std::span<const uint8_t>(buf.data(), written));
    BlockHeader h;
    ASSERT_TRUE(ReadBlockHeader(r, h));
    ASSERT_EQ(DecodeRawBlock(f.rig.codec, h, decoded, model, morphs), WireError::kNone);
    first += count;
  }
  for (size_t j = 0; j < palette.size(); ++j) EXPECT_EQ(decoded[j], palette[j]);
  EXPECT_EQ(model, glm::mat4(1.0f));
}

TEST(CompactBlock, EveryTruncatedPrefixFailsCleanly) {
  Fixture f;
  const QuantizedPose a = f.Quantize(10);
  const QuantizedPose cur = f.Quantize(13, &a);
  std::vector<uint8_t> buf(8192);
  size_t written = 0;
  ASSERT_EQ(WriteCompactBlock(f.rig.codec, 5, cur, {&a, nullptr}, {}, buf, written),
            WireError::kNone);
  QuantizedPose out;
  out.Resize(f.rig.codec);
  for (size_t len = 0; len < written; ++len) {
    std::vector<uint8_t> prefix(buf.begin(), buf.begin() + static_cast<long>(len));
    ByteReader r(prefix);
    BlockHeader h;
    EXPECT_FALSE(ReadBlockHeader(r, h)) << len;
    EXPECT_EQ(r.error(), WireError::kTruncated) << len;
  }
}

TEST(ReconstructPalette, ReportsNonFiniteFromExtremeIntegers) {
  Fixture f;
  QuantizedPose q = f.Quantize(20);
  std::vector<glm::mat4> palette(f.rig.num_joints()), scratch(f.rig.num_joints());
  EXPECT_TRUE(ReconstructPalette(f.rig.codec, q, palette, scratch));
  for (QuantizedJoint& j : q.joints) j.scale[0] = j.scale[1] = j.scale[2] = kMaxLinearInt;
  EXPECT_FALSE(ReconstructPalette(f.rig.codec, q, palette, scratch));
}

TEST(BaselineTracker, NewestUsableAcknowledgedWithinWindow) {
  BaselineTracker t;
  uint32_t a = 0, b = 0;
  bool has_b = false;
  EXPECT_FALSE(t.Newest(a, has_b, b));
  for (uint32_t tick = 1; tick <= 40; ++tick) t.OnSent(tick, tick != 39);
  EXPECT_FALSE(t.OnAck(5));  // sent, but no longer among the last 32
  EXPECT_TRUE(t.OnAck(30));
  EXPECT_TRUE(t.OnAck(38));
  EXPECT_TRUE(t.OnAck(39));  // acknowledged raw fallback: not usable as a baseline
  ASSERT_TRUE(t.Newest(a, has_b, b));
  EXPECT_EQ(a, 38u);
  ASSERT_TRUE(has_b);
  EXPECT_EQ(b, 30u);
}

TEST(PoseHistory, EvictsOldestAndRefusesStale) {
  Fixture f;
  PoseHistory h(f.rig.codec, 3);
  for (uint32_t tick : {10u, 11u, 12u}) ASSERT_NE(h.Insert(tick), nullptr);
  EXPECT_EQ(h.Insert(9), nullptr);  // older than everything held
  ASSERT_NE(h.Insert(13), nullptr);
  EXPECT_EQ(h.Find(10), nullptr);
  EXPECT_NE(h.Find(11), nullptr);
  EXPECT_NE(h.Find(13), nullptr);
}

TEST(PoseHistory, EvictsTheOldestTickNotTheOldestInsertAndKeepsSparseTicks) {
  Fixture f;
  PoseHistory h(f.rig.codec, 3);
  // Reordered arrival: 12 arrives before 10; the oldest tick (10) goes first.
  for (uint32_t tick : {11u, 12u, 10u}) ASSERT_NE(h.Insert(tick), nullptr);
  ASSERT_NE(h.Insert(14), nullptr);
  EXPECT_EQ(h.Find(10), nullptr);
  EXPECT_NE(h.Find(11), nullptr);
  EXPECT_NE(h.Find(12), nullptr);
  // Every 4th tick (a rate divisor): the last three frames stay, however far apart.
  PoseHistory sparse(f.rig.codec, 3);
  for (uint32_t tick = 100; tick <= 140; tick += 4) ASSERT_NE(sparse.Insert(tick), nullptr);
  EXPECT_NE(sparse.Find(132), nullptr);
  EXPECT_NE(sparse.Find(136), nullptr);
  EXPECT_NE(sparse.Find(140), nullptr);
  EXPECT_EQ(sparse.Find(128), nullptr);
  // The same tick again is the same slot.
  EXPECT_EQ(sparse.Insert(136), sparse.Find(136));
  // A default-constructed history holds nothing and takes nothing.
  PoseHistory none;
  EXPECT_EQ(none.Insert(1), nullptr);
  EXPECT_EQ(none.Find(1), nullptr);
}

// Against a model of the documented rule (the held ticks; evict the oldest; refuse older than
// all when full) over long random sequences: in order, reordered, duplicated, sparse, jumping,
// and across the 32-bit wrap.
TEST(PoseHistory, MatchesTheDocumentedRuleOnRandomSequences) {
  Fixture f;
  std::mt19937 rng(7);
  for (int capacity : {1, 2, 5, 32, 64}) {
    for (uint32_t start : {0u, 1000u, 0xFFFFFF00u}) {
      PoseHistory h(f.rig.codec, capacity);
      std::vector<uint32_t> held;  // the model
      auto older = [](uint32_t a, uint32_t b) { return static_cast<int32_t>(a - b) < 0; };
      uint32_t next = start;
      for (int op = 0; op < 4000; ++op) {
        const uint32_t r = rng() % 100;
        uint32_t tick = next;
        if (r < 60) {
          next += 1 + (r < 10 ? rng() % 4 : 0);  // mostly consecutive, sometimes strided
        } else if (r < 85) {
          tick = next - 1 - rng() % 8;  // late or duplicate
        } else if (r < 88) {
          next += 1000 + rng() % 100000;  // a jump
          tick = next;
        }
        // Model.
        bool model_ok = true;
        if (std::find(held.begin(), held.end(), tick) == held.end()) {
          if (static_cast<int>(held.size()) < capacity) {
            held.push_back(tick);
          } else {
            auto oldest = std::min_element(held.begin(), held.end(), older);
            if (older(tick, *oldest)) {
              model_ok = false;
            } else {
              *oldest = tick;
            }
          }
        }
        QuantizedPose* slot = h.Insert(tick);
        ASSERT_EQ(slot != nullptr, model_ok) << "capacity " << capacity << " op " << op;
        if (slot != nullptr) {
          slot->tick = tick;
          ASSERT_EQ(h.Find(tick), slot);
        }
        for (uint32_t t = next - 80; t != next + 2; ++t) {
          const bool in_model = std::find(held.begin(), held.end(), t) != held.end();
          const QuantizedPose* found = h.Find(t);
          ASSERT_EQ(found != nullptr, in_model) << "tick " << t << " op " << op;
          if (found != nullptr) {
            ASSERT_EQ(found->tick, t);
          }
        }
      }
    }
  }
}

TEST(QuantizePose, RejectsNonFiniteAndShear) {
  Fixture f;
  std::vector<glm::mat4> palette, scratch(f.rig.num_joints());
  f.rig.Palette(0.0, palette);
  QuantizedPose q;
  q.Resize(f.rig.codec);
  PoseInput in;
  in.palette = palette;
  palette[3][0][0] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(QuantizePose(f.rig.codec, in, nullptr, scratch, q), WireError::kNotRepresentable);
  f.rig.Palette(0.0, palette);
  glm::mat4 shear(1.0f);
  shear[1][0] = 0.5f;  // x += 0.5 y: not T*R*S
  palette[5] = palette[5] * f.rig.codec.inverse_binds[5] * shear * f.rig.codec.binds[5];
  EXPECT_EQ(QuantizePose(f.rig.codec, in, nullptr, scratch, q), WireError::kNotRepresentable);
}

}  // namespace
}  // namespace posecast::protocol
