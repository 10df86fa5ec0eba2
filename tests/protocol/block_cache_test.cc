// BlockCache must be invisible on the wire: every block it hands out is byte for byte what
// WriteCompactBlock writes for the same baselines, whatever the order of requests.
#include "protocol/block_cache.h"

#include <gtest/gtest.h>

#include <map>
#include <vector>

#include "tests/protocol/synthetic_rig.h"

namespace posecast::protocol {
namespace {

using protocol::Baselines;
using protocol::QuantizedPose;
using protocol::WireError;

struct Poses {
  protocol::testing::SyntheticRig rig = protocol::testing::MakeSyntheticRig();
  std::map<uint32_t, QuantizedPose> by_tick;

  const QuantizedPose& At(uint32_t tick) {
    auto [it, fresh] = by_tick.try_emplace(tick);
    if (fresh) {
      std::vector<glm::mat4> palette, scratch(static_cast<size_t>(rig.num_joints()));
      rig.Palette(tick / 60.0, palette);
      it->second.Resize(rig.codec);
      protocol::PoseInput in;
      in.tick = tick;
      in.palette = palette;
      EXPECT_EQ(protocol::QuantizePose(rig.codec, in, nullptr, scratch, it->second), WireError::kNone);
    }
    return it->second;
  }
};

BlockKey Key(uint32_t tick, int baselines, uint32_t a, uint32_t b) {
  BlockKey k;
  k.tick = tick;
  k.has_a = baselines >= 1;
  k.has_b = baselines >= 2;
  k.a = k.has_a ? a : 0;
  k.b = k.has_b ? b : 0;
  return k;
}

std::vector<uint8_t> Reference(Poses& p, uint32_t tick, int baselines, uint32_t a, uint32_t b) {
  Baselines base;
  if (baselines >= 1) base.a = &p.At(a);
  if (baselines >= 2) base.b = &p.At(b);
  std::vector<uint8_t> out(8192);
  size_t written = 0;
  EXPECT_EQ(protocol::WriteCompactBlock(p.rig.codec, 7, p.At(tick), base, {}, out, written),
            WireError::kNone);
  out.resize(written);
  return out;
}

TEST(BlockCache, HandsOutExactlyTheEncodersBytesAndEncodesEachBaselinePairOnce) {
  Poses p;
  BlockCache cache(4, 4096);
  // Subscribers of one tick with three distinct baseline choices, repeated in mixed order.
  struct Ask { int baselines; uint32_t a, b; };
  const std::vector<Ask> asks = {{2, 98, 97}, {0, 0, 0}, {2, 98, 97}, {1, 96, 0},
                                 {2, 98, 97}, {0, 0, 0}, {1, 96, 0}, {2, 98, 97}};
  for (uint32_t tick = 100; tick < 103; ++tick) {
    for (const Ask& ask : asks) {
      Baselines base;
      if (ask.baselines >= 1) base.a = &p.At(ask.a + tick - 100);
      if (ask.baselines >= 2) base.b = &p.At(ask.b + tick - 100);
      std::vector<uint8_t> out(8192);
      size_t written = 0;
      ASSERT_EQ(cache.Write(p.rig.codec, 7, p.At(tick), base,
                            Key(tick, ask.baselines, ask.a + tick - 100, ask.b + tick - 100), out,
                            written),
                WireError::kNone);
      out.resize(written);
      EXPECT_EQ(out, Reference(p, tick, ask.baselines, ask.a + tick - 100, ask.b + tick - 100));
    }
  }
  EXPECT_EQ(cache.misses(), 9u);  // three distinct blocks per tick
  EXPECT_EQ(cache.hits(), 15u);
}

TEST(BlockCache, MoreDistinctBlocksThanEntriesStillGivesCorrectBytes) {
  Poses p;
  BlockCache cache(2, 4096);
  for (int round = 0; round < 3; ++round) {
    for (uint32_t a = 90; a < 96; ++a) {
      Baselines base;
      base.a = &p.At(a);
      std::vector<uint8_t> out(8192);
      size_t written = 0;
      ASSERT_EQ(cache.Write(p.rig.codec, 7, p.At(100), base, Key(100, 1, a, 0), out, written),
                WireError::kNone);
      out.resize(written);
      EXPECT_EQ(out, Reference(p, 100, 1, a, 0));
    }
  }
}

TEST(BlockCache, TooSmallOutputIsBufferFullOnHitAndMiss) {
  Poses p;
  BlockCache cache(4, 4096);
  const std::vector<uint8_t> ref = Reference(p, 50, 0, 0, 0);
  std::vector<uint8_t> out(ref.size() - 1);
  size_t written = 0;
  EXPECT_EQ(cache.Write(p.rig.codec, 7, p.At(50), {}, Key(50, 0, 0, 0), out, written),
            WireError::kBufferFull);
  out.resize(ref.size() + 64);  // the bit writer needs some slack past the block's end
  ASSERT_EQ(cache.Write(p.rig.codec, 7, p.At(50), {}, Key(50, 0, 0, 0), out, written),
            WireError::kNone);
  out.resize(ref.size() - 1);
  EXPECT_EQ(cache.Write(p.rig.codec, 7, p.At(50), {}, Key(50, 0, 0, 0), out, written),
            WireError::kBufferFull);
}

TEST(BlockCache, BlocksLargerThanAnEntryAreEncodedEveryTime) {
  Poses p;
  BlockCache cache(4, 8);  // smaller than any block
  for (int i = 0; i < 3; ++i) {
    std::vector<uint8_t> out(8192);
    size_t written = 0;
    ASSERT_EQ(cache.Write(p.rig.codec, 7, p.At(10), {}, Key(10, 0, 0, 0), out, written),
              WireError::kNone);
    out.resize(written);
    EXPECT_EQ(out, Reference(p, 10, 0, 0, 0));
  }
  EXPECT_EQ(cache.hits(), 0u);
  EXPECT_EQ(cache.misses(), 3u);
}

}  // namespace
}  // namespace posecast::protocol
