// The per-tick codec path allocates nothing once its buffers are sized: quantise, write a
// compact block against two baselines, read it back, decode, rebuild the palette, store the
// pose in the receiver's history (counted with a replaced global operator new).
#include <gtest/gtest.h>

#include "protocol/frame.h"
#include "protocol/palette_codec.h"
#include "tests/protocol/synthetic_rig.h"
#include "tests/support/alloc_counter.h"

namespace posecast::protocol {
namespace {

TEST(Allocation, NonePerTickAfterSetup) {
  const testing::SyntheticRig rig = testing::MakeSyntheticRig();
  const RigCodec& codec = rig.codec;
  const int n = codec.num_joints();
  std::vector<glm::mat4> palette(n), scratch(n), decoded(n), client_scratch(n);
  std::vector<glm::mat4> joints;
  PoseHistory server(codec, 64), client(codec, 32);
  BaselineTracker tracker;
  QuantizedPose quantized, previous, staging;
  for (QuantizedPose* p : {&quantized, &previous, &staging}) p->Resize(codec);
  std::vector<uint8_t> frame_bytes(1 << 14);
  joints.reserve(n);

  const long before = posecast::test::AllocationCount();
  for (uint32_t tick = 1; tick <= 200; ++tick) {
    // Palette straight from FK into the preallocated vector.
    rig.Pose(tick / 60.0, joints);
    for (int j = 0; j < n; ++j) palette[j] = joints[j] * rig.inverse_binds[j];
    PoseInput in;
    in.tick = tick;
    in.palette = palette;
    ASSERT_EQ(QuantizePose(codec, in, tick > 1 ? &previous : nullptr, scratch, quantized),
              WireError::kNone);
    previous = quantized;
    *server.Insert(tick) = quantized;
    uint32_t a = 0, b = 0;
    bool has_b = false;
    Baselines base;
    if (tracker.Newest(a, has_b, b)) {
      base.a = server.Find(a);
      base.b = has_b ? server.Find(b) : nullptr;
    }
    FrameBuilder frame(frame_bytes, tick);
    size_t written = 0;
    ASSERT_EQ(WriteCompactBlock(codec, 1, quantized, base, {}, frame.remaining(), written),
              WireError::kNone);
    frame.Commit(written);
    const size_t body = frame.Finish();
    tracker.OnSent(tick);
    // Receiver.
    FrameView view;
    ASSERT_EQ(ReadFrame(std::span<const uint8_t>(frame_bytes.data(), body), view),
              WireError::kNone);
    ByteReader r(view.blocks);
    BlockHeader h;
    ASSERT_TRUE(ReadBlockHeader(r, h));
    Baselines cb;
    if (h.baseline_count >= 1) cb.a = client.Find(view.tick - h.age_a);
    if (h.baseline_count >= 2) cb.b = client.Find(view.tick - h.age_a - h.gap_b);
    ASSERT_EQ(DecodeCompactBlock(codec, h, view.tick, cb, staging), WireError::kNone);
    *client.Insert(view.tick) = staging;
    ASSERT_TRUE(ReconstructPalette(codec, staging, decoded, client_scratch));
    if (tick >= 2) tracker.OnAck(tick - 2);
  }
  EXPECT_EQ(posecast::test::AllocationCount() - before, 0);
}

}  // namespace
}  // namespace posecast::protocol
