// Engine on simulated time: evaluation, encoding into outboxes and decoding with the client
// library's codecs, control commands, slow subscribers, allocation-free ticks.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <filesystem>

#include "protocol/frame.h"
#include "protocol/message_serialize.h"
#include "protocol/stream_receiver.h"
#include "server/daemon/engine.h"
#include "server/daemon/state_store.h"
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

// Decodes a framed PaletteFrame message of one block with the stream's receiver (the client
// library's decoder) and keeps the palette it shows.
struct Decoder {
  protocol::StreamReceiver receiver;
  std::vector<glm::mat4> palette;
  explicit Decoder(const protocol::RigCodec& c) : palette(static_cast<size_t>(c.num_joints())) {
    receiver.Add(1, c);  // the engine fixtures stream entity id 1 (or 2, added on demand)
    codec = &c;
  }
  const protocol::RigCodec* codec;
  // Returns the decoded tick, or -1.
  int64_t Decode(std::span<const uint8_t> message) {
    protocol::MessageView view;
    if (protocol::ReadMessage(message, view) != protocol::WireError::kNone ||
        view.type != protocol::MessageType::kPaletteFrame) {
      return -1;
    }
    protocol::FrameView frame;
    if (protocol::ReadFrame(view.payload, frame) != protocol::WireError::kNone || frame.block_count != 1) return -1;
    protocol::ByteReader reader(frame.blocks);
    protocol::BlockHeader h;
    if (!protocol::ReadBlockHeader(reader, h)) return -1;
    if (receiver.Find(h.entity_id) == nullptr) receiver.Add(h.entity_id, *codec);
    int64_t tick = -1;
    protocol::StreamReceiver::FrameStats stats;
    receiver.AcceptFrame(view.payload, message.size(), [&](const protocol::ReceivedPose& pose) {
      std::copy(pose.palette.begin(), pose.palette.end(), palette.begin());
      tick = pose.tick;
    }, &stats);
    EXPECT_EQ(stats.rejected, 0) << protocol::ToString(stats.last_error);
    return tick;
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
  const protocol::RigCodec& codec = f.engine->catalog()->entities.front().rig_asset->codec;
  Decoder fast_client(codec), slow_client(codec);
  for (int t = 0; t < 20; ++t) {
    f.engine->RunTick(t, 1);
    EXPECT_EQ(fast_client.Decode(TakeFrame(*fast)), t);
  }
  // The slow one kept the three newest frames, oldest first.
  EXPECT_EQ(slow_client.Decode(TakeFrame(*slow)), 17);
  EXPECT_EQ(slow_client.Decode(TakeFrame(*slow)), 18);
  EXPECT_EQ(slow_client.Decode(TakeFrame(*slow)), 19);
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

TEST(Engine, TickZeroIsFixedBeforeTheLoopRunsSoEarlyPongsCarryItsTime) {
  // The server answers pings as soon as its io thread runs, which may be before the tick loop
  // starts: tick 0's time must already be the clock's, never 0 (a client would then compute a
  // latency of the machine's uptime).
  Fixture f;
  const int64_t start = f.clock.NowNs();
  f.engine->StartClock();
  EXPECT_EQ(f.engine->TickStartNs(0), start);
  f.clock.Advance(f.engine->period_ns() / 2);  // the loop starts a little later
  f.engine->StartClock();                      // and a second call changes nothing
  std::atomic<bool> stop{false};
  f.engine->Run(stop, 10 * f.engine->period_ns());
  EXPECT_EQ(f.engine->TickStartNs(0), start);
  EXPECT_EQ(f.engine->TickStartNs(3), start + 3 * f.engine->period_ns());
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

namespace posecast::daemon {
namespace {

int BlockCount(const std::vector<uint8_t>& message) {
  protocol::MessageView view;
  protocol::FrameView frame;
  if (message.empty() || protocol::ReadMessage(message, view) != protocol::WireError::kNone ||
      protocol::ReadFrame(view.payload, frame) != protocol::WireError::kNone) {
    return -1;
  }
  return frame.block_count;
}

Command SpeedCommand(const Fixture& f, uint32_t id, float speed) {
  Command set;
  set.kind = Command::Kind::kSetParam;
  set.entity_id = id;
  set.param = f.engine->catalog()->entities.front().def->FindParam("speed");
  set.value.x = speed;
  return set;
}

TEST(Engine, CreatedEntitiesReachEveryEntitySubscribersAndDestroyRemovesThem) {
  Fixture f;
  auto all = std::make_shared<Outbox>(4, 64);
  auto only_demo = std::make_shared<Outbox>(4, 64);
  f.Subscribe(1, all, protocol::Encoding::kCompact);
  Command explicit_ids;
  explicit_ids.kind = Command::Kind::kSubscribe;
  explicit_ids.session_id = 2;
  explicit_ids.outbox = only_demo;
  explicit_ids.entity_ids = {f.demo};
  f.engine->Push(std::move(explicit_ids));
  f.engine->RunTick(0, 1);
  EXPECT_EQ(BlockCount(TakeFrame(*all)), 1);
  EXPECT_EQ(BlockCount(TakeFrame(*only_demo)), 1);

  EntityConfig b;
  b.id = "b";
  CreateOptions options;
  options.rig = "default";
  const CreateResult created = f.engine->Create(b, options);
  ASSERT_NE(created.id, 0u) << created.error;
  EXPECT_NE(created.id, f.demo);
  // Visible to the I/O side at once (lists, validation), streamed from the next tick on.
  ASSERT_NE(f.engine->catalog()->FindEntity(created.id), nullptr);
  EXPECT_EQ(f.engine->FindEntityByName("b"), created.id);
  f.engine->RunTick(1, 1);
  EXPECT_EQ(BlockCount(TakeFrame(*all)), 2);        // "every entity" includes new ones
  EXPECT_EQ(BlockCount(TakeFrame(*only_demo)), 1);  // an explicit list does not
  EXPECT_FALSE(f.engine->palette(created.id).empty());

  // Refusals name their reason.
  EXPECT_EQ(f.engine->Create(b, {}).code, protocol::ErrorCode::kDuplicateName);
  EntityConfig bad_graph;
  bad_graph.id = "c";
  bad_graph.graph = "nope";
  EXPECT_EQ(f.engine->Create(bad_graph, {}).code, protocol::ErrorCode::kUnknownGraph);
  EntityConfig c;
  c.id = "c";
  CreateOptions bad_rig;
  bad_rig.rig = "nope";
  EXPECT_EQ(f.engine->Create(c, bad_rig).code, protocol::ErrorCode::kUnknownRig);
  EntityConfig unnamed;
  EXPECT_EQ(f.engine->Create(unnamed, {}).code, protocol::ErrorCode::kBadValue);

  ASSERT_TRUE(f.engine->DestroyEntity(created.id));
  EXPECT_FALSE(f.engine->DestroyEntity(created.id));
  EXPECT_EQ(f.engine->catalog()->FindEntity(created.id), nullptr);
  // A command for the destroyed entity queued after the destroy is ignored, not dangling.
  f.engine->Push(SpeedCommand(f, created.id, 3.0f));
  f.engine->RunTick(2, 1);
  EXPECT_EQ(BlockCount(TakeFrame(*all)), 1);
  EXPECT_TRUE(f.engine->palette(created.id).empty());
  EXPECT_EQ(f.engine->counters().entities.load(), 1);
  // Ids are not reused: a new entity never inherits a destroyed one's baselines.
  const CreateResult again = f.engine->Create(b, {});
  ASSERT_NE(again.id, 0u) << again.error;
  EXPECT_GT(again.id, created.id);
}

TEST(Engine, EntityLimitIsEnforced) {
  ManualClock clock{0};
  EngineOptions options;
  options.limits.max_entities = 2;
  Engine engine(clock, options, nullptr);
  std::string error;
  ASSERT_TRUE(engine.AddRig({"default", "default"}, &error)) << error;
  std::vector<std::string> problems;
  ASSERT_TRUE(engine.AddGraph({"default", "default", "default"}, &problems));
  for (const char* name : {"a", "b"}) {
    EntityConfig e;
    e.id = name;
    EXPECT_NE(engine.Create(e, {}).id, 0u);
  }
  EntityConfig third;
  third.id = "c";
  const CreateResult r = engine.Create(third, {});
  EXPECT_EQ(r.id, 0u);
  EXPECT_EQ(r.code, protocol::ErrorCode::kLimitExceeded);
  ASSERT_TRUE(engine.DestroyEntity(engine.FindEntityByName("a")));
  EXPECT_NE(engine.Create(third, {}).id, 0u);
}

TEST(Engine, JointOverrideChangesThePoseOnTheNextTick) {
  Fixture f, g;
  for (int t = 0; t < 10; ++t) {
    f.engine->RunTick(t, 1);
    g.engine->RunTick(t, 1);
  }
  const auto& names = f.engine->catalog()->entities.front().def->rig->skeleton.names;
  const auto head = std::find(names.begin(), names.end(), "head");
  ASSERT_NE(head, names.end());
  Command o;
  o.kind = Command::Kind::kSetJointOverride;
  o.entity_id = f.demo;
  o.param = static_cast<int>(head - names.begin());
  o.rotation = glm::angleAxis(0.8f, glm::vec3(0.0f, 1.0f, 0.0f));
  f.engine->Push(o);
  f.engine->RunTick(10, 1);
  g.engine->RunTick(10, 1);
  EXPECT_NE(f.engine->instance(f.demo)->PoseHash(), g.engine->instance(g.demo)->PoseHash());
  // Clearing it brings the pose back to the untouched twin's.
  Command clear;
  clear.kind = Command::Kind::kClearJointOverride;
  clear.entity_id = f.demo;
  clear.param = o.param;
  f.engine->Push(clear);
  f.engine->RunTick(11, 1);
  g.engine->RunTick(11, 1);
  EXPECT_EQ(f.engine->instance(f.demo)->PoseHash(), g.engine->instance(g.demo)->PoseHash());
}

TEST(Engine, GraphEventsReachSubscribersInEventsMessages) {
  Fixture f;
  auto outbox = std::make_shared<Outbox>(8, 64);
  f.Subscribe(1, outbox, protocol::Encoding::kCompact);
  f.engine->Push(SpeedCommand(f, f.demo, 2.0f));
  std::vector<protocol::Event> events;
  for (int t = 0; t < 120; ++t) {
    f.engine->RunTick(t, 1);
    std::vector<protocol::Event> now;
    ASSERT_GE(BlockCount(TakeFrame(*outbox, &now)), 1);
    for (const protocol::Event& e : now) {
      EXPECT_EQ(e.entity_id, f.demo);
      EXPECT_LE(e.tick, static_cast<uint32_t>(t));  // never from the future
      EXPECT_GE(e.sub_tick, 0.0f);
      EXPECT_LT(e.sub_tick, 1.0f);
    }
    events.insert(events.end(), now.begin(), now.end());
    if (t == 60) {
      Command fire;
      fire.kind = Command::Kind::kFire;
      fire.entity_id = f.demo;
      fire.param = f.engine->catalog()->entities.front().def->FindParam("wave");
      f.engine->Push(fire);
    }
  }
  // State events name the transition ("layer:from->to"): enter when it fires, exit when its
  // fade has finished and the state it left is gone.
  int footsteps = 0, enter_locomotion = 0, exit_idle = 0, enter_wave = 0;
  uint32_t entered_at = 0, exited_at = 0;
  for (const protocol::Event& e : events) {
    if (e.kind == protocol::EventKind::kMarker && e.name.rfind("footstep_", 0) == 0) ++footsteps;
    if (e.kind == protocol::EventKind::kStateEnter && e.name == "base:idle->locomotion") {
      ++enter_locomotion;
      entered_at = e.tick;
    }
    if (e.kind == protocol::EventKind::kStateExit && e.name == "base:idle->locomotion") {
      ++exit_idle;
      exited_at = e.tick;
    }
    if (e.kind == protocol::EventKind::kStateEnter && e.name == "upper_body:none->wave" && e.tick > 60) ++enter_wave;
  }
  EXPECT_GE(footsteps, 2);  // walking for two seconds
  EXPECT_EQ(enter_locomotion, 1);
  EXPECT_EQ(exit_idle, 1);
  EXPECT_GE(exited_at, entered_at);  // inertialized: the old state goes on the firing tick
  EXPECT_EQ(enter_wave, 1);
  EXPECT_EQ(f.engine->counters().events_sent.load(), events.size());
}

TEST(Engine, StateDirRestoreContinuesTheGraphExactly) {
  Fixture f;
  f.engine->Push(SpeedCommand(f, f.demo, 3.0f));
  for (int t = 0; t < 97; ++t) f.engine->RunTick(t, 1);
  // Through the state file, as a restart does.
  const auto dir = std::filesystem::temp_directory_path() /
                   ("posecast_engine_restore_" + std::to_string(::getpid()));
  std::string error;
  ASSERT_TRUE(WriteStateFile(dir, f.engine->Snapshot(), &error)) << error;
  const std::optional<EngineSnapshot> state = ReadStateFile(dir, &error);
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(state) << error;
  ASSERT_EQ(state->entities.size(), 1u);
  ASSERT_FALSE(state->entities[0].graph_state.empty());

  ManualClock clock{0};
  Engine restored(clock, EngineOptions{}, nullptr);
  ASSERT_TRUE(restored.AddRig({"default", "default"}, &error)) << error;
  std::vector<std::string> problems;
  ASSERT_TRUE(restored.AddGraph({"default", "default", "default"}, &problems));
  CreateOptions options;
  options.id = state->entities[0].id;
  options.graph_state = state->entities[0].graph_state;
  const CreateResult r = restored.Create(state->entities[0].config, options);
  ASSERT_EQ(r.id, f.demo) << r.error;
  EXPECT_TRUE(r.graph_state_restored) << r.warning;
  // A fresh instance with the same parameters (what restoring parameters alone gives) differs.
  Engine fresh(clock, EngineOptions{}, nullptr);
  ASSERT_TRUE(fresh.AddRig({"default", "default"}, &error));
  ASSERT_TRUE(fresh.AddGraph({"default", "default", "default"}, &problems));
  ASSERT_NE(fresh.CreateEntity(state->entities[0].config, 0, &error), 0u) << error;
  for (int t = 97; t < 160; ++t) {
    f.engine->RunTick(t, 1);
    restored.RunTick(t - 97, 1);  // the restarted daemon counts its own ticks from 0
    fresh.RunTick(t - 97, 1);
    ASSERT_EQ(restored.instance(r.id)->PoseHash(), f.engine->instance(f.demo)->PoseHash()) << "tick " << t;
  }
  EXPECT_NE(fresh.instance(1)->PoseHash(), f.engine->instance(f.demo)->PoseHash());
}

TEST(Engine, StateKeepsTheParameterValueSetNotTheOneOnItsWay) {
  // A set reaches the graph's value at its next tick, and smoothed parameters (the soak's
  // fox.graph.toml) only over several: the state file must hold what was set (the soak found
  // 162.9986 for a set of 163). Snapshot() applies queued commands without running a tick.
  Fixture f;
  f.engine->RunTick(0, 1);
  f.engine->Push(SpeedCommand(f, f.demo, 3.0f));
  const EngineSnapshot snap = f.engine->Snapshot();
  const auto* inst = f.engine->instance(f.demo);
  const int speed = inst->graph().FindParam("speed");
  ASSERT_GE(speed, 0);
  ASSERT_NE(inst->param_value(speed).x, 3.0f);  // on its way: the premise of this test
  ASSERT_EQ(snap.entities.size(), 1u);
  bool found = false;
  for (const EntityConfig::Param& p : snap.entities[0].config.params) {
    if (p.name != "speed") continue;
    found = true;
    EXPECT_EQ(p.number, 3.0);
  }
  EXPECT_TRUE(found);
}

TEST(Engine, DamagedGraphStateStartsFreshWithAWarning) {
  Fixture f;
  for (int t = 0; t < 10; ++t) f.engine->RunTick(t, 1);
  EngineSnapshot snap = f.engine->Snapshot();
  ASSERT_EQ(snap.entities.size(), 1u);
  std::string bytes = snap.entities[0].graph_state;
  ASSERT_GT(bytes.size(), 8u);
  bytes[bytes.size() / 2] ^= 0x5a;
  bytes.resize(bytes.size() - 3);
  ManualClock clock{0};
  Engine engine(clock, EngineOptions{}, nullptr);
  std::string error;
  ASSERT_TRUE(engine.AddRig({"default", "default"}, &error));
  std::vector<std::string> problems;
  ASSERT_TRUE(engine.AddGraph({"default", "default", "default"}, &problems));
  CreateOptions options;
  options.graph_state = bytes;
  const CreateResult r = engine.Create(snap.entities[0].config, options);
  ASSERT_NE(r.id, 0u) << r.error;
  EXPECT_FALSE(r.graph_state_restored);
  EXPECT_NE(r.warning.find("graph state refused"), std::string::npos) << r.warning;
  engine.RunTick(0, 1);
  EXPECT_EQ(engine.instance(r.id)->tick(), 0);  // a fresh instance
}

TEST(Engine, StructuralChangesEventsAndStateCapturesDoNotAllocateOnTheTickThread) {
  Fixture f(1);
  auto raw = std::make_shared<Outbox>(4, 64);
  auto compact = std::make_shared<Outbox>(4, 64);
  f.Subscribe(1, raw, protocol::Encoding::kRaw);
  f.Subscribe(2, compact, protocol::Encoding::kCompact);
  f.engine->Push(SpeedCommand(f, f.demo, 2.5f));  // walking: footstep events every second
  std::vector<protocol::FrameAckEntry> acks(1);
  long tick_allocations = 0;
  int captures = 0, collected = 0;
  auto step = [&](int t) {
    const long before = posecast::test::AllocationCount();
    f.engine->RunTick(t, 1);
    if (t % 30 == 0 && f.engine->CaptureShadows()) ++captures;  // the tick thread's share
    tick_allocations += posecast::test::AllocationCount() - before;
    for (Outbox* o : {raw.get(), compact.get()}) {
      if (Outbox::Slot* s = o->TakeOldest()) o->Release(s);
    }
    acks[0] = {f.demo, static_cast<uint32_t>(t)};
    compact->PushAcks(acks);
    if (t % 30 == 5 && f.engine->CollectSnapshot()) ++collected;  // the writer thread's share
  };
  // Warm-up with the one entity only: the frame slots for two entities are reserved by
  // Create on the control side (Outbox::Reserve), not grown by the tick.
  for (int t = 0; t <= 70; ++t) step(t);
  tick_allocations = 0;
  for (int t = 71; t < 671; ++t) {
    // Names via append: GCC 12 misreports `"e" + std::to_string(t)` under -Wrestrict.
    std::string name = "e";
    // Off the re-subscribe ticks, so the frame slots' growth is Create's doing.
    if (t % 50 == 10) {
      EntityConfig e;
      e.id = name.append(std::to_string(t));
      ASSERT_NE(f.engine->Create(e, {}).id, 0u);  // built here, inserted by the next tick
    }
    if (t % 50 == 30 && t > 110) {
      name.append(std::to_string(t - 20));
      ASSERT_TRUE(f.engine->DestroyEntity(f.engine->FindEntityByName(name)));
    }
    if (t % 100 == 0) {  // re-subscribe with other settings and a narrower list
      Command c;
      c.kind = Command::Kind::kSubscribe;
      c.session_id = 2;
      c.outbox = compact;
      c.entity_ids = {f.demo};
      f.engine->Push(std::move(c));
    }
    if (t % 100 == 50) f.Subscribe(2, compact, protocol::Encoding::kCompact);
    step(t);
  }
  EXPECT_EQ(tick_allocations, 0);
  EXPECT_GE(captures, 10);
  EXPECT_EQ(collected, captures);
  EXPECT_GT(f.engine->counters().events_sent.load(), 0u);
}

}  // namespace
}  // namespace posecast::daemon

namespace posecast::daemon {
namespace {

TEST(Engine, IkTargetChangesThePoseAndClearingRestoresIt) {
  Fixture f, g;
  const graph::GraphDef& def = *f.engine->catalog()->entities.front().def;
  const int look = FindTargetSlot(def, "look");
  ASSERT_GE(look, 0) << "the default graph declares a look target";
  EXPECT_EQ(FindTargetSlot(def, "nope"), -1);
  for (int t = 0; t < 5; ++t) {
    f.engine->RunTick(t, 1);
    g.engine->RunTick(t, 1);
  }
  EXPECT_EQ(f.engine->instance(f.demo)->FindTarget("look"), look);
  Command set;
  set.kind = Command::Kind::kSetTarget;
  set.entity_id = f.demo;
  set.param = look;
  set.target = glm::vec3(1.5f, 1.6f, 0.3f);  // off to the side, head height
  f.engine->Push(set);
  f.engine->RunTick(5, 1);
  g.engine->RunTick(5, 1);
  EXPECT_NE(f.engine->instance(f.demo)->PoseHash(), g.engine->instance(g.demo)->PoseHash());
  Command clear = set;
  clear.kind = Command::Kind::kClearTarget;
  f.engine->Push(clear);
  for (int t = 6; t < 40; ++t) {
    f.engine->RunTick(t, 1);
    g.engine->RunTick(t, 1);
  }
  EXPECT_EQ(f.engine->instance(f.demo)->PoseHash(), g.engine->instance(g.demo)->PoseHash());
}

}  // namespace
}  // namespace posecast::daemon

namespace posecast::daemon {
namespace {

EntityConfig Named(const std::string& name) {
  EntityConfig e;
  e.id = name;
  return e;
}

// The ids of the entities a slot's PaletteFrame messages carry, in order.
std::vector<uint32_t> BlockIds(Outbox& outbox) {
  std::vector<uint32_t> ids;
  const std::vector<uint8_t> frame = TakeFrame(outbox);
  protocol::MessageView view;
  protocol::FrameView body;
  if (frame.empty() || protocol::ReadMessage(frame, view) != protocol::WireError::kNone ||
      protocol::ReadFrame(view.payload, body) != protocol::WireError::kNone) {
    return ids;
  }
  protocol::ByteReader r(body.blocks);
  for (int k = 0; k < body.block_count; ++k) {
    protocol::BlockHeader h;
    if (!protocol::ReadBlockHeader(r, h)) break;
    ids.push_back(h.entity_id);
  }
  return ids;
}

TEST(Engine, OnlyEntitiesSomebodyStreamsCompactAreQuantisedAndOnlyOnTicksTheyAreSent) {
  Fixture f;
  std::string error;
  const uint32_t other = f.engine->CreateEntity(Named("other"), 0, &error);
  ASSERT_NE(other, 0u) << error;
  for (int t = 0; t < 10; ++t) f.engine->RunTick(t, 1);
  EXPECT_EQ(f.engine->counters().quantised.load(), 0u);  // nobody subscribed: nothing quantised
  auto outbox = std::make_shared<Outbox>(4, 64);
  Command c;
  c.kind = Command::Kind::kSubscribe;
  c.session_id = 1;
  c.outbox = outbox;
  c.entity_ids = {other};
  c.rate_divisor = 2;
  f.engine->Push(std::move(c));
  for (int t = 10; t < 30; ++t) {
    f.engine->RunTick(t, 1);
    if (Outbox::Slot* s = outbox->TakeOldest()) outbox->Release(s);
  }
  // One entity, every second tick.
  EXPECT_EQ(f.engine->counters().quantised.load(), 10u);
  // A raw stream needs no quantisation at all.
  Command raw;
  raw.kind = Command::Kind::kSubscribe;
  raw.session_id = 1;
  raw.outbox = outbox;
  raw.encoding = protocol::Encoding::kRaw;
  raw.entity_ids = {other};
  f.engine->Push(std::move(raw));
  for (int t = 30; t < 40; ++t) {
    f.engine->RunTick(t, 1);
    if (Outbox::Slot* s = outbox->TakeOldest()) outbox->Release(s);
  }
  EXPECT_EQ(f.engine->counters().quantised.load(), 10u);
}

TEST(Engine, SubscribeAddsUnsubscribeRemovesAndAnEmptyUnsubscribeEndsTheStream) {
  Fixture f;
  std::string error;
  const uint32_t b = f.engine->CreateEntity(Named("b"), 0, &error);
  const uint32_t c3 = f.engine->CreateEntity(Named("c"), 0, &error);
  ASSERT_NE(c3, 0u) << error;
  auto outbox = std::make_shared<Outbox>(4, 64);
  auto push = [&](Command::Kind kind, std::vector<uint32_t> ids) {
    Command c;
    c.kind = kind;
    c.session_id = 1;
    c.outbox = outbox;
    c.entity_ids = std::move(ids);
    f.engine->Push(std::move(c));
  };
  push(Command::Kind::kSubscribe, {f.demo});
  f.engine->RunTick(0, 1);
  EXPECT_EQ(BlockIds(*outbox), (std::vector<uint32_t>{f.demo}));
  push(Command::Kind::kSubscribe, {c3});
  f.engine->RunTick(1, 1);
  EXPECT_EQ(BlockIds(*outbox), (std::vector<uint32_t>{f.demo, c3}));  // added, in id order
  push(Command::Kind::kUnsubscribe, {f.demo});
  f.engine->RunTick(2, 1);
  EXPECT_EQ(BlockIds(*outbox), (std::vector<uint32_t>{c3}));
  push(Command::Kind::kSubscribe, {});  // every entity
  f.engine->RunTick(3, 1);
  EXPECT_EQ(BlockIds(*outbox), (std::vector<uint32_t>{f.demo, b, c3}));
  push(Command::Kind::kUnsubscribe, {b});  // every entity but b, created ones included later
  f.engine->RunTick(4, 1);
  EXPECT_EQ(BlockIds(*outbox), (std::vector<uint32_t>{f.demo, c3}));
  push(Command::Kind::kUnsubscribe, {});
  f.engine->RunTick(5, 1);
  EXPECT_EQ(outbox->TakeOldest(), nullptr);  // the stream ended
  EXPECT_EQ(f.engine->counters().subscriptions.load(), 0);
}

TEST(Engine, AUdpStreamSendsItsEventsOverTcpAndItsFramesAsDatagrams) {
  Fixture f;
  auto udp = std::make_shared<Outbox>(4, 64);
  auto tcp = std::make_shared<Outbox>(4, 64);
  Command c;
  c.kind = Command::Kind::kSubscribe;
  c.session_id = 1;
  c.outbox = udp;
  c.events_outbox = tcp;
  c.transport = protocol::Transport::kUdp;
  f.engine->Push(std::move(c));
  const int wave = f.engine->catalog()->entities.front().def->FindParam("wave");
  ASSERT_GE(wave, 0);
  Command fire;
  fire.kind = Command::Kind::kFire;
  fire.entity_id = f.demo;
  fire.param = wave;
  f.engine->Push(fire);
  std::vector<protocol::Event> events;
  int datagrams = 0;
  for (int t = 0; t < 120; ++t) {
    f.engine->RunTick(t, 1);
    while (Outbox::Slot* s = udp->TakeOldest()) {
      size_t offset = 0;
      std::span<uint8_t> d;
      while (protocol::NextDatagramRecord(std::span<uint8_t>(s->data.data(), s->size), offset, d)) {
        ++datagrams;
        EXPECT_LE(d.size(), protocol::kMaxDatagramBytes);
      }
      EXPECT_EQ(offset, s->size) << "a UDP slot holds datagram records only";
      udp->Release(s);
    }
    while (tcp->HasQueued()) TakeFrame(*tcp, &events);  // Events messages only
  }
  EXPECT_EQ(datagrams, 120);
  ASSERT_FALSE(events.empty());
  for (const protocol::Event& e : events) EXPECT_EQ(e.entity_id, f.demo);
}

TEST(Engine, SixteenThousandLiveEntitiesFitAndStream) {
  ManualClock clock{1'000'000'000};
  EngineOptions options;
  options.workers = 1;
  options.limits.max_entities = 16384;
  options.limits.history_ticks = 2;  // the window is not what this test is about
  Engine engine(clock, options, nullptr);
  std::string error;
  ASSERT_TRUE(engine.AddRig({"default", "default"}, &error)) << error;
  std::vector<std::string> problems;
  ASSERT_TRUE(engine.AddGraph({"default", "default", "default"}, &problems));
  for (int i = 0; i < 16384; ++i) {
    std::string name = std::to_string(i);  // (not "e" + ...: GCC 12's -Wrestrict false positive)
    name.insert(0, 1, 'e');
    ASSERT_NE(engine.CreateEntity(Named(name), 0, &error), 0u) << i << ": " << error;
  }
  EXPECT_EQ(engine.CreateEntity(Named("one more"), 0, &error), 0u);
  EXPECT_NE(error.find("entity limit"), std::string::npos) << error;
  EXPECT_EQ(engine.catalog()->entities.size(), 16384u);
  auto outbox = std::make_shared<Outbox>(4, 64);
  Command c;
  c.kind = Command::Kind::kSubscribe;
  c.session_id = 1;
  c.outbox = outbox;
  c.entity_ids = {1, 8192, 16384};
  engine.Push(std::move(c));
  engine.RunTick(0, 1);
  EXPECT_EQ(BlockIds(*outbox), (std::vector<uint32_t>{1, 8192, 16384}));
  EXPECT_EQ(engine.counters().entities.load(), 16384);
}

}  // namespace
}  // namespace posecast::daemon
