// The stream's two halves (protocol/stream_sender.h, stream_receiver.h) through both frame
// sinks: what the sender writes the receiver reads back exactly (compact poses as the sender
// quantised them, raw poses bit for bit), with pieces, loss, reordering, duplicates and blocks
// of entities the receiver does not know.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <map>
#include <random>
#include <vector>

#include "protocol/frame_sink.h"
#include "protocol/message_serialize.h"
#include "protocol/stream_receiver.h"
#include "protocol/stream_sender.h"
#include "tests/protocol/synthetic_rig.h"

namespace posecast::protocol {
namespace {

using testing::MakeSyntheticRig;
using testing::SyntheticRig;

// One entity's exact poses of the synthetic motion, one per tick.
struct Motion {
  const SyntheticRig& rig;
  std::vector<glm::mat4> palette;
  std::vector<float> morphs;
  PoseInput At(uint32_t tick) {
    rig.Palette(tick / 60.0, palette);
    PoseInput in;
    in.tick = tick;
    in.palette = palette;
    in.morph_weights = morphs;
    in.model[3] = glm::vec4(0.5f, 0.0f, static_cast<float>(tick) * 0.01f, 1.0f);
    return in;
  }
};

// The frame bodies a sink wrote: PaletteFrame payloads (TCP) or frame datagram payloads (UDP,
// sealed as the network thread would).
std::vector<std::vector<uint8_t>> Bodies(std::span<uint8_t> out, size_t bytes, bool udp) {
  std::vector<std::vector<uint8_t>> bodies;
  if (udp) {
    size_t offset = 0;
    std::span<uint8_t> d;
    uint16_t sequence = 0;
    while (NextDatagramRecord(out.first(bytes), offset, d)) {
      DatagramHeader h;
      h.sequence = sequence++;
      EXPECT_TRUE(SealDatagram(h, d));
      std::span<const uint8_t> payload;
      EXPECT_EQ(ReadDatagram(d, h, payload), WireError::kNone);
      bodies.emplace_back(payload.begin(), payload.end());
    }
    EXPECT_EQ(offset, bytes);
    return bodies;
  }
  size_t at = 0;
  while (at < bytes) {
    MessageView view;
    size_t consumed = 0;
    WireError error = WireError::kNone;
    EXPECT_EQ(
        ParseStreamMessage(out.subspan(at, bytes - at), kMaxMessageBytes, view, consumed, error),
        ParseStatus::kComplete);
    if (consumed == 0) break;
    EXPECT_EQ(view.type, MessageType::kPaletteFrame);
    bodies.emplace_back(view.payload.begin(), view.payload.end());
    at += consumed;
  }
  return bodies;
}

void ExpectSamePalette(std::span<const glm::mat4> a, std::span<const glm::mat4> b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t j = 0; j < a.size(); ++j) {
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 4; ++r) ASSERT_EQ(a[j][c][r], b[j][c][r]) << "joint " << j;
    }
  }
}

class StreamRoundTrip : public ::testing::TestWithParam<bool> {};

TEST_P(StreamRoundTrip, EveryPoseArrivesAsTheSenderQuantisedItAndAcksTurnKeyframesIntoDeltas) {
  const bool udp = GetParam();
  const SyntheticRig rig = MakeSyntheticRig();
  Motion motion{rig, {}, {}};
  StreamSource source(rig.codec, 7);
  StreamSender sender;
  StreamReceiver receiver;
  receiver.Add(7, rig.codec);
  std::vector<glm::mat4> scratch(static_cast<size_t>(rig.num_joints())), rebuilt(scratch.size());
  std::vector<uint8_t> buffer(64 * 1024);
  std::vector<FrameAckEntry> in_flight;  // acks reach the sender one tick later
  int keyframes = 0, deltas = 0, decoded = 0;
  for (uint32_t tick = 100; tick < 220; ++tick) {
    for (const FrameAckEntry& a : in_flight) sender.OnAck(a.tick);
    in_flight.clear();
    source.Begin(motion.At(tick));
    ASSERT_TRUE(source.Quantize(scratch));
    DatagramFrameSink datagrams(buffer, tick);
    TcpFrameSink messages(buffer, tick);
    FrameSink& sink = udp ? static_cast<FrameSink&>(datagrams) : static_cast<FrameSink&>(messages);
    const SentAs sent = sender.Send(source, Encoding::kCompact, sink);
    ASSERT_TRUE(sent == SentAs::kCompact || sent == SentAs::kKeyframe);
    (sent == SentAs::kKeyframe ? keyframes : deltas) += 1;
    const size_t bytes = sink.Finish();
    ASSERT_GT(bytes, 0u);
    ASSERT_TRUE(ReconstructPalette(rig.codec, *source.compact(), rebuilt, scratch));
    for (const auto& body : Bodies(buffer, bytes, udp)) {
      ASSERT_TRUE(receiver.AcceptFrame(body, body.size(), [&](const ReceivedPose& pose) {
        ++decoded;
        EXPECT_EQ(pose.tick, tick);
        EXPECT_EQ(pose.encoding, Encoding::kCompact);
        ExpectSamePalette(pose.palette, rebuilt);
        EXPECT_EQ(pose.model[3][2], static_cast<float>(tick) * 0.01f);
      }));
      for (const FrameAckEntry& a : receiver.acks()) in_flight.push_back(a);
    }
  }
  EXPECT_EQ(decoded, 120);
  EXPECT_EQ(keyframes, 1);  // only before the first acknowledgement
  EXPECT_EQ(deltas, 119);
}

INSTANTIATE_TEST_SUITE_P(Tcp, StreamRoundTrip, ::testing::Values(false));
INSTANTIATE_TEST_SUITE_P(Udp, StreamRoundTrip, ::testing::Values(true));

TEST(DatagramFrameSink, SplitsOversizedBlocksIntoPiecesThatCoverEveryJointWithinTheLimit) {
  const SyntheticRig rig = MakeSyntheticRig();
  Motion motion{rig, {}, {}};
  std::vector<uint8_t> buffer(64 * 1024);
  // A 400-byte datagram limit makes this rig's raw pose need pieces, as bigger rigs do at 1200.
  constexpr size_t kLimit = 400;
  DatagramFrameSink sink(buffer, 50, kLimit);
  std::vector<StreamSource> sources;
  for (uint32_t id = 1; id <= 5; ++id) sources.emplace_back(rig.codec, id);
  std::vector<StreamSender> senders(5);
  for (size_t i = 0; i < 5; ++i) {
    sources[i].Begin(motion.At(50));
    ASSERT_EQ(senders[i].Send(sources[i], Encoding::kRaw, sink), SentAs::kRaw);
  }
  const size_t bytes = sink.Finish();
  StreamReceiver receiver;
  for (uint32_t id = 1; id <= 5; ++id) receiver.Add(id, rig.codec);
  std::map<uint32_t, int> completed;
  size_t offset = 0;
  std::span<uint8_t> d;
  int datagrams = 0;
  while (NextDatagramRecord(std::span<uint8_t>(buffer).first(bytes), offset, d)) {
    ++datagrams;
    EXPECT_LE(d.size(), kLimit);
  }
  EXPECT_EQ(datagrams, sink.datagrams());
  EXPECT_GE(sink.pieces(), 5 * 2);
  for (const auto& body : Bodies(buffer, bytes, true)) {
    ASSERT_TRUE(receiver.AcceptFrame(body, body.size(), [&](const ReceivedPose& pose) {
      ++completed[pose.entity_id];
      ExpectSamePalette(pose.palette, motion.palette);  // raw: bit for bit
    }));
  }
  ASSERT_EQ(completed.size(), 5u);
  for (const auto& [id, n] : completed) EXPECT_EQ(n, 1) << "entity " << id;
}

TEST(StreamReceiver, PiecesCompleteInAnyOrderOnceAndDuplicatesAndUnknownEntitiesChangeNothing) {
  const SyntheticRig rig = MakeSyntheticRig();
  Motion motion{rig, {}, {}};
  std::vector<uint8_t> buffer(64 * 1024);
  std::vector<glm::mat4> scratch(static_cast<size_t>(rig.num_joints())), rebuilt(scratch.size());
  StreamSource source(rig.codec, 3), stranger(rig.codec, 99);
  StreamSender sender, stranger_sender;
  std::vector<std::vector<uint8_t>> bodies;
  std::vector<std::vector<glm::mat4>> expected;
  for (uint32_t tick = 10; tick < 13; ++tick) {
    DatagramFrameSink sink(buffer, tick, 160);  // small datagrams: every pose in pieces
    source.Begin(motion.At(tick));
    ASSERT_TRUE(source.Quantize(scratch));
    ASSERT_EQ(sender.Send(source, Encoding::kCompact, sink), SentAs::kKeyframe);
    stranger.Begin(motion.At(tick));
    ASSERT_TRUE(stranger.Quantize(scratch));
    ASSERT_NE(stranger_sender.Send(stranger, Encoding::kCompact, sink), SentAs::kNothing);
    ASSERT_TRUE(ReconstructPalette(rig.codec, *source.compact(), rebuilt, scratch));
    expected.push_back(rebuilt);
    for (auto& b : Bodies(buffer, sink.Finish(), true)) bodies.push_back(std::move(b));
  }
  ASSERT_GT(bodies.size(), 9u);
  std::mt19937 rng(5);
  std::shuffle(bodies.begin(), bodies.end(), rng);  // the three ticks' pieces interleave
  bodies.push_back(bodies.front());                 // and one arrives twice
  StreamReceiver receiver;
  receiver.Add(3, rig.codec);
  std::map<uint32_t, int> completed;
  int unknown = 0;
  for (const auto& body : bodies) {
    StreamReceiver::FrameStats stats;
    ASSERT_TRUE(receiver.AcceptFrame(
        body, body.size(),
        [&](const ReceivedPose& pose) {
          ++completed[pose.tick];
          ExpectSamePalette(pose.palette, expected[pose.tick - 10]);
        },
        &stats));
    EXPECT_EQ(stats.rejected, 0);
    unknown += stats.unknown_entity;
  }
  EXPECT_EQ(completed, (std::map<uint32_t, int>{{10, 1}, {11, 1}, {12, 1}}));
  EXPECT_GT(unknown, 0);  // entity 99's blocks, skipped by their length
}

TEST(StreamSender, AReceiverWhoseAcksAreFresherSharesTheBlockAnotherCodedThisTick) {
  const SyntheticRig rig = MakeSyntheticRig();
  Motion motion{rig, {}, {}};
  StreamSource source(rig.codec, 7);
  std::vector<glm::mat4> scratch(static_cast<size_t>(rig.num_joints())), rebuilt(scratch.size());
  std::vector<uint8_t> buffer(64 * 1024);
  // Receiver 0's acks reach the sender one tick after they were sent, receiver 1's three ticks
  // after; 1 is sent to first, so 0 (whose acknowledgements include 1's baselines) finds the
  // block against them coded already.
  struct Peer {
    StreamSender sender;
    StreamReceiver receiver;
    uint32_t lag = 0;
    std::vector<std::pair<uint32_t, uint32_t>> in_flight;  // (arrives at tick, acked tick)
    int decoded = 0;
  };
  std::array<Peer, 2> peers;
  peers[0].lag = 1;
  peers[1].lag = 3;
  for (Peer& p : peers) p.receiver.Add(7, rig.codec);
  uint64_t misses_before = 0;
  for (uint32_t tick = 100; tick < 160; ++tick) {
    if (tick == 110) misses_before = source.cache().misses();
    source.Begin(motion.At(tick));
    ASSERT_TRUE(source.Quantize(scratch));
    ASSERT_TRUE(ReconstructPalette(rig.codec, *source.compact(), rebuilt, scratch));
    for (int order : {1, 0}) {
      Peer& p = peers[static_cast<size_t>(order)];
      std::erase_if(p.in_flight, [&](const auto& a) {
        if (a.first > tick) return false;
        p.sender.OnAck(a.second);
        return true;
      });
      TcpFrameSink sink(buffer, tick);
      const SentAs sent = p.sender.Send(source, Encoding::kCompact, sink);
      ASSERT_TRUE(sent == SentAs::kCompact || sent == SentAs::kKeyframe);
      for (const auto& body : Bodies(buffer, sink.Finish(), false)) {
        ASSERT_TRUE(p.receiver.AcceptFrame(body, body.size(), [&](const ReceivedPose& pose) {
          ++p.decoded;
          ExpectSamePalette(pose.palette, rebuilt);
        }));
        for (const FrameAckEntry& a : p.receiver.acks())
          p.in_flight.push_back({tick + p.lag, a.tick});
      }
    }
  }
  EXPECT_EQ(peers[0].decoded, 60);
  EXPECT_EQ(peers[1].decoded, 60);
  // Once both have acknowledgements, one coding per tick serves both.
  EXPECT_EQ(source.cache().misses() - misses_before, 50u);
}

TEST(StreamSender, APoseThatCannotBeQuantisedGoesRawAndIsNeverABaseline) {
  const SyntheticRig rig = MakeSyntheticRig();
  Motion motion{rig, {}, {}};
  std::vector<uint8_t> buffer(64 * 1024);
  std::vector<glm::mat4> scratch(static_cast<size_t>(rig.num_joints()));
  StreamSource source(rig.codec, 1);
  StreamSender sender;
  StreamReceiver receiver;
  receiver.Add(1, rig.codec);
  auto send = [&](uint32_t tick, bool shear) {
    PoseInput in = motion.At(tick);
    if (shear) motion.palette[2][0][1] += 0.5f;  // a sheared joint: the compact code refuses it
    source.Begin(in);
    source.Quantize(scratch);
    TcpFrameSink sink(buffer, tick);
    const SentAs sent = sender.Send(source, Encoding::kCompact, sink);
    const auto bodies = Bodies(buffer, sink.Finish(), false);
    EXPECT_EQ(bodies.size(), 1u);
    for (const auto& body : bodies) {
      receiver.AcceptFrame(body, body.size(), [&](const ReceivedPose& pose) {
        if (shear) ExpectSamePalette(pose.palette, motion.palette);  // exact
      });
    }
    for (const FrameAckEntry& a : receiver.acks()) sender.OnAck(a.tick);
    return sent;
  };
  EXPECT_EQ(send(1, false), SentAs::kKeyframe);
  EXPECT_EQ(send(2, true), SentAs::kRawFallback);
  EXPECT_EQ(source.compact(), nullptr);
  // The next block predicts from tick 1 (acknowledged and compact), not from raw tick 2.
  source.Begin(motion.At(3));
  ASSERT_TRUE(source.Quantize(scratch));
  TcpFrameSink sink(buffer, 3);
  ASSERT_EQ(sender.Send(source, Encoding::kCompact, sink), SentAs::kCompact);
  const auto bodies = Bodies(buffer, sink.Finish(), false);
  FrameView frame;
  ASSERT_EQ(ReadFrame(bodies.at(0), frame), WireError::kNone);
  ByteReader r(frame.blocks);
  BlockHeader h;
  ASSERT_TRUE(ReadBlockHeader(r, h));
  EXPECT_EQ(h.baseline_count, 1);
  EXPECT_EQ(h.age_a, 2u);
}

TEST(StreamSource, ARelayFedQuantisedPosesSendsTheSameBytesAsTheOriginal) {
  const SyntheticRig rig = MakeSyntheticRig();
  Motion motion{rig, {}, {}};
  std::vector<glm::mat4> scratch(static_cast<size_t>(rig.num_joints()));
  std::vector<uint8_t> a(16384), b(16384);
  StreamSource origin(rig.codec, 4), relay(rig.codec, 4);
  StreamSender to_a, to_b;
  for (uint32_t tick = 1; tick < 40; ++tick) {
    origin.Begin(motion.At(tick));
    ASSERT_TRUE(origin.Quantize(scratch));
    relay.BeginCompact(tick);
    ASSERT_TRUE(relay.Store(*origin.compact()));
    TcpFrameSink sa(a, tick), sb(b, tick);
    ASSERT_EQ(to_a.Send(origin, Encoding::kCompact, sa), to_b.Send(relay, Encoding::kCompact, sb));
    const size_t na = sa.Finish(), nb = sb.Finish();
    ASSERT_EQ(na, nb);
    ASSERT_TRUE(std::equal(a.begin(), a.begin() + static_cast<long>(na), b.begin())) << tick;
    if (tick % 3 != 0) {  // the same acknowledgements reach both
      to_a.OnAck(tick);
      to_b.OnAck(tick);
    }
  }
  // A raw receiver of the relay gets the pose rebuilt from the compact one.
  relay.BeginCompact(40);
  origin.Begin(motion.At(40));
  ASSERT_TRUE(origin.Quantize(scratch));
  ASSERT_TRUE(relay.Store(*origin.compact()));
  TcpFrameSink sink(b, 40);
  EXPECT_EQ(to_b.Send(relay, Encoding::kRaw, sink), SentAs::kRaw);
}

// The daemon quantises neighbouring sources of one rig in one QuantizePoses call: the senders'
// bytes are the same as with one Quantize per source.
TEST(StreamSource, BatchedQuantisationSendsTheSameBytesAsOneSourceAtATime) {
  const SyntheticRig rig = MakeSyntheticRig();
  constexpr int kSources = 5;
  std::vector<Motion> motions(kSources, Motion{rig, {}, {}});
  std::vector<std::vector<glm::mat4>> scratch(
      kSources, std::vector<glm::mat4>(static_cast<size_t>(rig.num_joints())));
  std::vector<StreamSource> single, batched;
  for (int i = 0; i < kSources; ++i) {
    single.emplace_back(rig.codec, static_cast<uint32_t>(i + 1));
    batched.emplace_back(rig.codec, static_cast<uint32_t>(i + 1));
  }
  std::vector<StreamSender> to_single(kSources), to_batched(kSources);
  std::vector<uint8_t> a(16384), b(16384);
  for (uint32_t tick = 1; tick < 30; ++tick) {
    std::vector<PoseJob> jobs(kSources);
    for (int i = 0; i < kSources; ++i) {
      const PoseInput in = motions[static_cast<size_t>(i)].At(tick + 7 * static_cast<uint32_t>(i));
      PoseInput at_tick = in;
      at_tick.tick = tick;
      single[static_cast<size_t>(i)].Begin(at_tick);
      batched[static_cast<size_t>(i)].Begin(at_tick);
      ASSERT_TRUE(single[static_cast<size_t>(i)].Quantize(scratch[static_cast<size_t>(i)]));
    }
    std::vector<std::vector<glm::mat4>> batch_scratch = scratch;
    for (int i = 0; i < kSources; ++i) {
      ASSERT_TRUE(batched[static_cast<size_t>(i)].PrepareQuantize(
          batch_scratch[static_cast<size_t>(i)], jobs[static_cast<size_t>(i)]));
    }
    QuantizePoses(rig.codec, jobs);
    for (int i = 0; i < kSources; ++i) {
      const size_t k = static_cast<size_t>(i);
      ASSERT_TRUE(batched[k].FinishQuantize(jobs[k]));
      EXPECT_FALSE(batched[k].PrepareQuantize(batch_scratch[k], jobs[k]));  // once per tick
      TcpFrameSink sa(a, tick), sb(b, tick);
      ASSERT_EQ(to_single[k].Send(single[k], Encoding::kCompact, sa),
                to_batched[k].Send(batched[k], Encoding::kCompact, sb));
      const size_t na = sa.Finish(), nb = sb.Finish();
      ASSERT_EQ(na, nb) << tick << " " << i;
      ASSERT_TRUE(std::equal(a.begin(), a.begin() + static_cast<long>(na), b.begin())) << tick;
      if ((tick + k) % 4 != 0) {
        to_single[k].OnAck(tick);
        to_batched[k].OnAck(tick);
      }
    }
  }
}

}  // namespace
}  // namespace posecast::protocol
