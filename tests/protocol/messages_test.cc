// Every message round-trips (measured size == bytes written; decode then encode gives the same
// bytes), every truncated prefix fails cleanly, and the stream parser frames back-to-back
// messages split at any byte.
#include <gtest/gtest.h>

#include "protocol/datagram.h"
#include "protocol/message_serialize.h"
#include "tests/protocol/sample_messages.h"

namespace posecast::protocol {
namespace {

TEST(Messages, EveryTypeHasASample) {
  const auto samples = testing::AllSampleMessages();
  std::vector<bool> seen(256, false);
  for (const auto& s : samples) {
    ASSERT_GE(s.bytes.size(), kMessageHeaderBytes) << s.name;
    seen[s.bytes[4]] = true;
  }
  for (int t = 0; t < 256; ++t) {
    if (IsKnownMessageType(static_cast<uint8_t>(t)) &&
        static_cast<MessageType>(t) != MessageType::kPaletteFrame) {
      EXPECT_TRUE(seen[t]) << "no sample for " << ToString(static_cast<MessageType>(t));
    }
  }
}

TEST(Messages, RoundTripMeasuredEqualsWritten) {
  for (const auto& s : testing::AllSampleMessages()) {
    SCOPED_TRACE(s.name);
    ASSERT_FALSE(s.bytes.empty());
    EXPECT_EQ(s.measured, s.bytes.size());
    MessageView view;
    ASSERT_EQ(ReadMessage(s.bytes, view), WireError::kNone);
    std::vector<uint8_t> again;
    ASSERT_EQ(s.reencode(view, again), WireError::kNone);
    EXPECT_EQ(again, s.bytes);
  }
}

TEST(Messages, DecodedFieldsMatch) {
  const Hello hello{1, 2, Role::kController, "tok", "me"};
  const auto bytes = EncodeMessage(hello);
  MessageView view;
  ASSERT_EQ(ReadMessage(bytes, view), WireError::kNone);
  Hello out;
  ASSERT_EQ(DecodeMessage(view, out), WireError::kNone);
  EXPECT_EQ(out.max_version, 2);
  EXPECT_EQ(out.role, Role::kController);
  EXPECT_EQ(out.token, "tok");
  EXPECT_EQ(out.client_name, "me");
  // RigInfo carries a codec table the receiver can decode frames with.
  const auto rig = testing::MakeSyntheticRig();
  RigInfo info;
  info.rig = "r";
  info.codec = rig.codec;
  info.joint_names.assign(rig.codec.num_joints(), "j");
  const auto info_bytes = EncodeMessage(info);
  ASSERT_EQ(ReadMessage(info_bytes, view), WireError::kNone);
  RigInfo decoded;
  ASSERT_EQ(DecodeMessage(view, decoded), WireError::kNone);
  EXPECT_EQ(decoded.codec.parents, rig.codec.parents);
  EXPECT_EQ(decoded.codec.rotation_steps, rig.codec.rotation_steps);
  EXPECT_EQ(decoded.codec.binds.size(), rig.codec.binds.size());
}

TEST(Messages, EveryTruncatedPrefixFailsCleanly) {
  for (const auto& s : testing::AllSampleMessages()) {
    SCOPED_TRACE(s.name);
    for (size_t len = 0; len < s.bytes.size(); ++len) {
      std::vector<uint8_t> prefix(s.bytes.begin(), s.bytes.begin() + static_cast<long>(len));
      MessageView view;
      EXPECT_NE(ReadMessage(prefix, view), WireError::kNone) << len;
      // The same prefix with a length header rewritten to claim exactly what is there.
      if (len > kMessageHeaderBytes) {
        std::vector<uint8_t> relabeled = prefix;
        WriteMessageHeader(static_cast<MessageType>(prefix[4]), len - kMessageHeaderBytes,
                           relabeled);
        ASSERT_EQ(ReadMessage(relabeled, view), WireError::kNone);
        std::vector<uint8_t> again;
        EXPECT_EQ(s.reencode(view, again), WireError::kTruncated) << len;
      }
    }
  }
}

TEST(StreamParser, FramesMessagesSplitAtAnyByte) {
  std::vector<uint8_t> stream;
  const auto samples = testing::AllSampleMessages();
  for (const auto& s : samples) stream.insert(stream.end(), s.bytes.begin(), s.bytes.end());
  for (size_t chunk : {1u, 3u, 7u, 64u, 1000u}) {
    std::vector<uint8_t> buffered;
    size_t fed = 0, parsed = 0;
    while (fed < stream.size() || !buffered.empty()) {
      const size_t take = std::min(chunk, stream.size() - fed);
      buffered.insert(buffered.end(), stream.begin() + static_cast<long>(fed),
                      stream.begin() + static_cast<long>(fed + take));
      fed += take;
      for (;;) {
        MessageView view;
        size_t consumed = 0;
        WireError error = WireError::kNone;
        const ParseStatus st =
            ParseStreamMessage(buffered, kMaxMessageBytes, view, consumed, error);
        ASSERT_NE(st, ParseStatus::kMalformed) << ToString(error);
        if (st == ParseStatus::kNeedMore) break;
        std::vector<uint8_t> again;
        ASSERT_EQ(samples[parsed].reencode(view, again), WireError::kNone);
        EXPECT_EQ(again, samples[parsed].bytes);
        ++parsed;
        buffered.erase(buffered.begin(), buffered.begin() + static_cast<long>(consumed));
      }
      if (take == 0 && !buffered.empty()) break;
    }
    EXPECT_EQ(parsed, samples.size()) << "chunk " << chunk;
  }
}

TEST(Datagrams, HeaderAndPayloadsRoundTrip) {
  std::vector<uint8_t> buf(kMaxDatagramBytes);
  DatagramHeader h{DatagramType::kFrameAck, 65535, 12, 0xF0F0F0F0u};
  DatagramFrameAck ack;
  ack.cookie[3] = 9;
  ack.acks = {{1, 100}, {2, 101}};
  const size_t n = WriteFrameAck(ack, std::span<uint8_t>(buf).subspan(kDatagramHeaderBytes));
  ASSERT_GT(n, 0u);
  const std::span<uint8_t> datagram(buf.data(), kDatagramHeaderBytes + n);
  ASSERT_TRUE(SealDatagram(h, datagram));
  DatagramHeader rh;
  std::span<const uint8_t> payload;
  ASSERT_EQ(ReadDatagram(datagram, rh, payload), WireError::kNone);
  EXPECT_EQ(rh.type, DatagramType::kFrameAck);
  EXPECT_EQ(rh.sequence, 65535);
  EXPECT_EQ(rh.ack, 12);
  EXPECT_EQ(rh.ack_bits, 0xF0F0F0F0u);
  DatagramFrameAck back;
  ASSERT_EQ(ReadFrameAck(payload, back), WireError::kNone);
  EXPECT_EQ(back.cookie, ack.cookie);
  ASSERT_EQ(back.acks.size(), 2u);
  EXPECT_EQ(back.acks[1].tick, 101u);
  // A bind is padded so the answer (bind ack) is never larger than the request.
  DatagramBind bind{77, ack.cookie};
  const size_t bind_bytes = WriteBind(bind, std::span<uint8_t>(buf).subspan(kDatagramHeaderBytes));
  const size_t ack_bytes = WriteBindAck({77}, std::span<uint8_t>(buf).subspan(200));
  EXPECT_EQ(bind_bytes + kDatagramHeaderBytes, kMinBindBytes);
  EXPECT_LE(ack_bytes, bind_bytes);
}

}  // namespace
}  // namespace posecast::protocol
