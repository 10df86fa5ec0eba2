// Engine on simulated time: evaluation, encoding into outboxes and decoding with the client
// library's codecs, control commands, slow subscribers, allocation-free ticks.
#include <gtest/gtest.h>

#include <atomic>

#include "protocol/frame.h"
#include "protocol/message_serialize.h"
#include "server/daemon/engine.h"
#include "tests/support/alloc_counter.h"

namespace posecast::daemon {
namespace {

struct Fixture {
  ManualClock clock{1'000'000'000};
  std::unique_ptr<Engine> engine;
  uint32_t demo = 0;

  explicit Fixture(int workers = 1) {
    EngineOptions options;
    options.workers = workers;
    engine = std::make_unique<Engine>(clock, options, nullptr);
    std::string error;
    EXPECT_TRUE(engine->AddRig({"default", "default"}, &error)) << error;
    std::vector<std::string> problems;
    EXPECT_TRUE(engine->AddGraph({"default", "default", "default"}, &problems));
    EntityConfig e;
    e.id = "demo";
    demo = engine->CreateEntity(e, 0, &error);
    EXPECT_NE(demo, 0u) << error;
  }
  void Subscribe(uint64_t session, std::shared_ptr<Outbox> outbox, protocol::Encoding encoding) {
    Command c;
    c.kind = Command::Kind::kSubscribe;
    c.session_id = session;
    c.outbox = std::move(outbox);
    c.encoding = encoding;
    engine->Push(std::move(c));
  }
};

// Decodes every block of a framed PaletteFrame message with the rig's codec.
struct Decoder {
  const protocol::RigCodec* codec;
  protocol::PoseHistory history;
  protocol::QuantizedPose staging;
  std::vector<glm::mat4> palette, scratch;
  glm::mat4 model{1.0f};
  std::vector<float> morphs;
  explicit Decoder(const protocol::RigCodec& c)
      : codec(&c), history(c, 64), palette(static_cast<size_t>(c.num_joints())),
        scratch(palette.size()), morphs(static_cast<size_t>(c.num_morph_weights)) {
    staging.Resize(c);
  }
  // Returns the decoded tick, or -1.
  int64_t Decode(std::span<const uint8_t> message) {
    protocol::MessageView view;
    protocol::FrameView frame;
    if (protocol::ReadMessage(message, view) != protocol::WireError::kNone ||
        view.type != protocol::MessageType::kPaletteFrame ||
        protocol::ReadFrame(view.payload, frame) != protocol::WireError::kNone || frame.block_count != 1) {
      return -1;
    }
    protocol::ByteReader reader(frame.blocks);
    protocol::BlockHeader h;
    if (!protocol::ReadBlockHeader(reader, h)) return -1;
    if (h.encoding == protocol::Encoding::kRaw) {
      return protocol::DecodeRawBlock(*codec, h, palette, model, morphs) == protocol::WireError::kNone
                 ? frame.tick : -1;
    }
    protocol::Baselines base;
    if (h.baseline_count >= 1) base.a = history.Find(frame.tick - h.age_a);
    if (h.baseline_count >= 2) base.b = history.Find(frame.tick - h.age_a - h.gap_b);
    const protocol::WireError e = protocol::DecodeCompactBlock(*codec, h, frame.tick, base, staging);
    EXPECT_EQ(e, protocol::WireError::kNone) << protocol::ToString(e);
    if (e != protocol::WireError::kNone) return -1;
    *history.Insert(frame.tick) = staging;
    protocol::ReconstructPalette(*codec, staging, palette, scratch);
    return frame.tick;
  }
};

// One queued slot: its PaletteFrame message (framed) and any Events messages after it, decoded.
std::vector<uint8_t> TakeFrame(Outbox& outbox, std::vector<protocol::Event>* events = nullptr) {
  Outbox::Slot* slot = outbox.TakeOldest();
  if (slot == nullptr) return {};
  const std::vector<uint8_t> bytes(slot->data.begin(), slot->data.begin() + static_cast<long>(slot->size));
  outbox.Release(slot);
  std::vector<uint8_t> frame;
  size_t at = 0;
  while (at < bytes.size()) {
    protocol::MessageView view;
    size_t consumed = 0;
    protocol::WireError error = protocol::WireError::kNone;
    const auto status = protocol::ParseStreamMessage(std::span<const uint8_t>(bytes).subspan(at),
                                                     protocol::kMaxMessageBytes, view, consumed, error);
    EXPECT_EQ(status, protocol::ParseStatus::kComplete) << "slot holds whole messages only";
    if (status != protocol::ParseStatus::kComplete) return {};
    if (view.type == protocol::MessageType::kPaletteFrame && frame.empty()) {
      frame.assign(bytes.begin() + static_cast<long>(at), bytes.begin() + static_cast<long>(at + consumed));
    } else if (view.type == protocol::MessageType::kEvents) {
      protocol::Events decoded;
      EXPECT_EQ(protocol::DecodeMessage(view, decoded), protocol::WireError::kNone);
      if (events != nullptr) events->insert(events->end(), decoded.events.begin(), decoded.events.end());
    } else {
      ADD_FAILURE() << "unexpected message in a frame slot: " << protocol::ToString(view.type);
    }
    at += consumed;
  }
  return frame;
}

TEST(Engine, RawFramesEqualTheEvaluatedPalette) {
  Fixture f;
  auto outbox = std::make_shared<Outbox>(4, 64);
  f.Subscribe(1, outbox, protocol::Encoding::kRaw);
  const protocol::RigCodec& codec = f.engine->catalog()->entities.front().rig_asset->codec;
  Decoder decoder(codec);
  for (int t = 0; t < 30; ++t) {
    f.engine->RunTick(t, 1);
    const std::vector<uint8_t> frame = TakeFrame(*outbox);
    ASSERT_EQ(decoder.Decode(frame), t);
    const std::span<const glm::mat4> exact = f.engine->palette(f.demo);
    ASSERT_EQ(exact.size(), decoder.palette.size());
    for (size_t j = 0; j < exact.size(); ++j) {
      for (int c = 0; c < 4; ++c) {
        for (int r = 0; r < 3; ++r) EXPECT_EQ(exact[j][c][r], decoder.palette[j][c][r]);
      }
    }
  }
}

TEST(Engine, CompactFramesDecodeWithinTheBoundAndUseAcknowledgedBaselines) {
  Fixture f;
  auto outbox = std::make_shared<Outbox>(4, 64);
  f.Subscribe(1, outbox, protocol::Encoding::kCompact);
  const auto& rig = *f.engine->catalog()->entities.front().rig_asset;
  Decoder decoder(rig.codec);
  // Walk so joints move.
  Command set;
  set.kind = Command::Kind::kSetParam;
  set.entity_id = f.demo;
  set.param = rig.rig ? 0 : 0;
  graph::Value speed;
  speed.x = 2.0f;
  set.value = speed;
  set.param = f.engine->catalog()->entities.front().def->FindParam("speed");
  f.engine->Push(set);
  size_t first_bytes = 0, later_bytes = 0;
  for (int t = 0; t < 60; ++t) {
    f.engine->RunTick(t, 1);
    const std::vector<uint8_t> frame = TakeFrame(*outbox);
    ASSERT_EQ(decoder.Decode(frame), t);
    if (t == 0) first_bytes = frame.size();
    if (t == 59) later_bytes = frame.size();
    const protocol::FrameAckEntry ack{f.demo, static_cast<uint32_t>(t)};
    outbox->PushAcks(std::span<const protocol::FrameAckEntry>(&ack, 1));
    // Max distance of any joint's palette column vs the exact palette, scaled by H.
    const std::span<const glm::mat4> exact = f.engine->palette(f.demo);
    for (size_t j = 0; j < exact.size(); ++j) {
      // A point at the rig's size from the joint bounds the skinned-vertex error there.
      const glm::vec4 probe(0.1f, 0.5f, 0.1f, 1.0f);
      const float err = glm::length(glm::vec3(exact[j] * probe - decoder.palette[j] * probe));
      EXPECT_LE(err, 1e-4f * rig.size_h * 2.0f) << "joint " << j << " tick " << t;
    }
  }
  // Acknowledged baselines make steady frames smaller than the keyframe.
  EXPECT_LT(later_bytes, first_bytes);
  EXPECT_GT(f.engine->counters().keyframes.load(), 0u);
}

TEST(Engine, ParameterSetChangesThePoseOnTheNextTick) {
  Fixture f;
  for (int t = 0; t < 10; ++t) f.engine->RunTick(t, 1);
  // Reference run without the change.
  Fixture g;
  for (int t = 0; t < 10; ++t) g.engine->RunTick(t, 1);
  Command set;
  set.kind = Command::Kind::kSetParam;
  set.entity_id = f.demo;
  set.param = f.engine->catalog()->entities.front().def->FindParam("speed");
  set.value.x = 6.0f;
  f.engine->Push(set);
  f.engine->RunTick(10, 1);
  g.engine->RunTick(10, 1);
  const auto a = f.engine->palette(f.demo);
  const auto b = g.engine->palette(g.demo);
  bool differs = false;
  for (size_t j = 0; j < a.size(); ++j) differs = differs || a[j] != b[j];
  EXPECT_TRUE(differs);
}

TEST(Engine, SlowSubscriberLosesOldFramesOnly) {
  Fixture f;
  auto slow = std::make_shared<Outbox>(3, 64);
  auto fast = std::make_shared<Outbox>(3, 64);
  f.Subscribe(1, slow, protocol::Encoding::kRaw);
  f.Subscribe(2, fast, protocol::Encoding::kRaw);
  Decoder decoder(f.engine->catalog()->entities.front().rig_asset->codec);
  for (int t = 0; t < 20; ++t) {
    f.engine->RunTick(t, 1);
    EXPECT_EQ(decoder.Decode(TakeFrame(*fast)), t);
  }
  // The slow one kept the three newest frames, oldest first.
  EXPECT_EQ(decoder.Decode(TakeFrame(*slow)), 17);
  EXPECT_EQ(decoder.Decode(TakeFrame(*slow)), 18);
  EXPECT_EQ(decoder.Decode(TakeFrame(*slow)), 19);
  EXPECT_EQ(slow->dropped(), 17u);
  EXPECT_EQ(fast->dropped(), 0u);
}

TEST(Engine, TicksDoNotAllocateAfterWarmUp) {
  Fixture f(1);
  auto raw = std::make_shared<Outbox>(4, 64);
  auto compact = std::make_shared<Outbox>(4, 64);
  f.Subscribe(1, raw, protocol::Encoding::kRaw);
  f.Subscribe(2, compact, protocol::Encoding::kCompact);
  std::vector<protocol::FrameAckEntry> acks(1);
  auto step = [&](int t) {
    f.engine->RunTick(t, 1);
    for (Outbox* o : {raw.get(), compact.get()}) {
      if (Outbox::Slot* s = o->TakeOldest()) o->Release(s);
    }
    acks[0] = {f.demo, static_cast<uint32_t>(t)};
    compact->PushAcks(acks);
  };
  for (int t = 0; t < 70; ++t) step(t);  // warm-up: pose history rings fill
  const long before = posecast::test::AllocationCount();
  for (int t = 70; t < 1070; ++t) step(t);
  EXPECT_EQ(posecast::test::AllocationCount(), before);
}

TEST(Engine, RunOnSimulatedTimeKeepsTheScheduleInTicks) {
  Fixture f;
  std::atomic<bool> stop{false};
  // 2 s at 60 Hz on a clock that only moves when the loop sleeps: one tick per deadline before
  // the end, i.e. every k with k * period < 2 s (the integer period makes that 121, not 120).
  const int64_t duration = 2'000'000'000;
  f.engine->Run(stop, duration);
  const uint64_t expected = static_cast<uint64_t>((duration + f.engine->period_ns() - 1) / f.engine->period_ns());
  EXPECT_EQ(f.engine->counters().ticks.load(), expected);
  EXPECT_EQ(f.engine->overruns(), 0u);
  EXPECT_EQ(f.engine->current_tick(), expected - 1);
}

TEST(Engine, OverrunsSkipTicksOnSimulatedTime) {
  Fixture f;
  std::atomic<bool> stop{false};
  // Every tick costs 2.5 periods of simulated time: each one overruns and the loop runs the
  // tick whose slot the clock is in, never running time faster. Starts at 0, 2.5, 5, ... periods
  // give ticks 0, 2, 5, 7, 10, ..., 27: 12 ticks in 30 periods, the other 18 skipped.
  f.engine->set_tick_hook([&] { f.clock.Advance(f.engine->period_ns() * 5 / 2); });
  f.engine->Run(stop, 30 * f.engine->period_ns());
  EXPECT_EQ(f.engine->counters().ticks.load(), 12u);
  EXPECT_EQ(f.engine->overruns(), 12u);
  EXPECT_EQ(f.engine->skipped_ticks(), 18u);
  EXPECT_EQ(f.engine->current_tick(), 27u);
}

TEST(Engine, CompactDecodesWithTheCodecARigInfoCarries) {
  Fixture f;
  auto outbox = std::make_shared<Outbox>(4, 64);
  f.Subscribe(1, outbox, protocol::Encoding::kCompact);
  const auto& rig = *f.engine->catalog()->entities.front().rig_asset;
  protocol::RigInfo info;
  info.rig = rig.name;
  info.content_hash = rig.hash;
  info.joint_names = rig.joint_names;
  info.codec = rig.codec;
  const std::vector<uint8_t> bytes = protocol::EncodeMessage(info);
  protocol::MessageView view;
  ASSERT_EQ(protocol::ReadMessage(bytes, view), protocol::WireError::kNone);
  protocol::RigInfo received;
  ASSERT_EQ(protocol::DecodeMessage(view, received), protocol::WireError::kNone);
  Decoder decoder(received.codec);
  for (int t = 0; t < 5; ++t) {
    f.engine->RunTick(t, 1);
    EXPECT_EQ(decoder.Decode(TakeFrame(*outbox)), t);
  }
}

}  // namespace
}  // namespace posecast::daemon
