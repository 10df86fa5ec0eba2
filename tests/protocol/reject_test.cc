// One test per "receiver must reject" rule of PROTOCOL.md §9: the test name starts with the
// rule id, and each checks the exact WireError the rule names.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <functional>
#include <limits>
#include <random>

#include "protocol/datagram.h"
#include "protocol/frame.h"
#include "protocol/message_serialize.h"
#include "protocol/model_codec.h"
#include "protocol/palette_codec.h"
#include "tests/protocol/synthetic_rig.h"

namespace posecast::protocol {
namespace {

// Little-endian byte builder for hand-made (hostile) inputs.
struct Bytes {
  std::vector<uint8_t> b;
  Bytes& u8(uint8_t v) {
    b.push_back(v);
    return *this;
  }
  Bytes& u16(uint16_t v) { return u8(v & 0xFF).u8(v >> 8); }
  Bytes& u32(uint32_t v) { return u16(v & 0xFFFF).u16(v >> 16); }
  Bytes& u64(uint64_t v) {
    return u32(static_cast<uint32_t>(v)).u32(static_cast<uint32_t>(v >> 32));
  }
  Bytes& f32(float v) { return u32(std::bit_cast<uint32_t>(v)); }
  Bytes& str(const std::string& s) {
    u16(static_cast<uint16_t>(s.size()));
    b.insert(b.end(), s.begin(), s.end());
    return *this;
  }
  Bytes& raw(std::span<const uint8_t> r) {
    b.insert(b.end(), r.begin(), r.end());
    return *this;
  }
  std::vector<uint8_t> Framed(MessageType type) const {
    std::vector<uint8_t> out(kMessageHeaderBytes + b.size());
    std::copy(b.begin(), b.end(), out.begin() + kMessageHeaderBytes);
    WriteMessageHeader(type, b.size(), out);
    return out;
  }
};

template <class M>
WireError Decode(const Bytes& payload) {
  const auto bytes = payload.Framed(M::kType);
  MessageView view;
  const WireError e = ReadMessage(bytes, view);
  if (e != WireError::kNone) return e;
  M m;
  return DecodeMessage(view, m);
}

Bytes HelloBytes(uint16_t min_v, uint16_t max_v, uint8_t role, const std::string& token) {
  Bytes b;
  b.u16(min_v).u16(max_v).u8(role).str(token).str("c");
  return b;
}

TEST(Reject, R01_LengthPrefixZeroOrAboveLimit) {
  MessageView view;
  size_t consumed = 0;
  WireError error = WireError::kNone;
  const uint8_t zero[] = {0, 0, 0, 0, 4};
  EXPECT_EQ(ParseStreamMessage(zero, kMaxMessageBytes, view, consumed, error),
            ParseStatus::kMalformed);
  EXPECT_EQ(error, WireError::kTooLarge);
  Bytes huge;
  huge.u32(static_cast<uint32_t>(kMaxMessageBytes + 1)).u8(4);
  EXPECT_EQ(ParseStreamMessage(huge.b, kMaxMessageBytes, view, consumed, error),
            ParseStatus::kMalformed);
  Bytes over_config;  // above a receiver's configured limit, decided from the 4 length bytes
  over_config.u32(5000);
  EXPECT_EQ(ParseStreamMessage(over_config.b, 4096, view, consumed, error),
            ParseStatus::kMalformed);
  EXPECT_EQ(error, WireError::kTooLarge);
}

TEST(Reject, R02_UnknownMessageType) {
  const uint8_t msg[] = {1, 0, 0, 0, 7};
  MessageView view;
  EXPECT_EQ(ReadMessage(msg, view), WireError::kUnknownType);
  EXPECT_EQ(DecodeMessage(MessageView{MessageType::kOk, {}}, *std::make_unique<Ping>()),
            WireError::kUnknownType);  // payload decoded as the wrong type
}

TEST(Reject, R03_FieldRunsPastEnd) {
  Bytes b;
  b.u8(1).u8(2).u8(3);  // ping needs 12 bytes
  EXPECT_EQ(Decode<Ping>(b), WireError::kTruncated);
}

TEST(Reject, R04_TrailingBytes) {
  Bytes b;
  b.u32(1).u8(0);
  EXPECT_EQ(Decode<Ok>(b), WireError::kTrailingBytes);
}

TEST(Reject, R05_IntegerOutOfRange) {
  Bytes answer;
  answer.u16(1).u8(1).u64(5).u16(0).u32(0).u32(1 << 20).u16(0);  // tick rate 0
  for (int i = 0; i < 16; ++i) answer.u8(0);
  EXPECT_EQ(Decode<HelloAnswer>(answer), WireError::kOutOfRange);
  Bytes sub;
  sub.u32(1).u8(1).u8(61).u8(0).u16(0);  // rate divisor 61
  EXPECT_EQ(Decode<Subscribe>(sub), WireError::kOutOfRange);
  Bytes error;
  error.u32(0).u16(0).str("x");  // error code 0
  EXPECT_EQ(Decode<Error>(error), WireError::kOutOfRange);
}

TEST(Reject, R06_UnknownEnumValue) {
  EXPECT_EQ(Decode<Hello>(HelloBytes(1, 1, 3, "")), WireError::kUnknownType);
  Bytes p;
  p.u32(1).u32(1).str("speed").u8(7);
  EXPECT_EQ(Decode<SetParameter>(p), WireError::kUnknownType);
}

TEST(Reject, R07_BoolNotZeroOrOne) {
  Bytes b;
  b.u32(1).u32(1).str("arm").u8(2).f32(0).f32(0).f32(0).f32(1);
  EXPECT_EQ(Decode<SetIkTarget>(b), WireError::kBadBool);
}

TEST(Reject, R08_NonFiniteFloat) {
  Bytes b;
  b.u32(1).u32(1).str("speed").u8(1).f32(std::numeric_limits<float>::quiet_NaN());
  EXPECT_EQ(Decode<SetParameter>(b), WireError::kNotFinite);
  Bytes inf;
  inf.u32(1).u32(1).str("speed").u8(1).f32(std::numeric_limits<float>::infinity());
  EXPECT_EQ(Decode<SetParameter>(inf), WireError::kNotFinite);
}

TEST(Reject, R09_StringOrBlobOverLimit) {
  EXPECT_EQ(Decode<Hello>(HelloBytes(1, 1, 1, std::string(kMaxTokenBytes + 1, 't'))),
            WireError::kTooLarge);
  Bytes chunk;
  chunk.u32(1);
  for (int i = 0; i < 32; ++i) chunk.u8(0);
  chunk.u32(kMaxAssetBytes).u32(0).u32(kMaxAssetChunkBytes + 1);
  EXPECT_EQ(Decode<AssetChunk>(chunk), WireError::kTooLarge);
}

TEST(Reject, R10_CountOverLimitOrBytesLeft) {
  Bytes over;
  over.u32(1).u8(1).u8(1).u8(0).u16(kMaxListIds + 1);
  EXPECT_EQ(Decode<Subscribe>(over), WireError::kTooLarge);
  Bytes short_list;
  short_list.u32(1).u8(1).u8(1).u8(0).u16(10).u32(1);  // 10 ids announced, 1 present
  EXPECT_EQ(Decode<Subscribe>(short_list), WireError::kTruncated);
}

TEST(Reject, R11_NonMinimalOrOverlongVarint) {
  const uint8_t non_minimal[] = {0x81, 0x00, 0x00, 0x00};
  ByteReader r(non_minimal);
  uint32_t v = 0;
  EXPECT_FALSE(r.Varint(v, 0xFFFFFFFFu));
  EXPECT_EQ(r.error(), WireError::kOutOfRange);
  const uint8_t overlong[] = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0x01};
  ByteReader r2(overlong);
  EXPECT_FALSE(r2.Varint(v, 0xFFFFFFFFu));
  EXPECT_EQ(r2.error(), WireError::kOutOfRange);
}

TEST(Reject, R12_VersionRangeInverted) {
  EXPECT_EQ(Decode<Hello>(HelloBytes(3, 2, 1, "")), WireError::kOutOfRange);
}

TEST(Reject, R13_NonUnitQuaternion) {
  Bytes b;
  b.u32(1).str("npc").str("default").str("g").f32(0).f32(0).f32(0);
  b.f32(0).f32(0).f32(0).f32(2).f32(1);
  EXPECT_EQ(Decode<EntityCreate>(b), WireError::kOutOfRange);
}

TEST(Reject, R14_WeightOrSubTickOutOfRange) {
  Bytes ik;
  ik.u32(1).u32(1).str("arm").u8(1).f32(0).f32(0).f32(0).f32(1.5f);
  EXPECT_EQ(Decode<SetIkTarget>(ik), WireError::kOutOfRange);
  Bytes ev;
  ev.u16(1).u32(10).f32(1.0f).u32(1).u8(0).str("step");
  EXPECT_EQ(Decode<Events>(ev), WireError::kOutOfRange);
}

TEST(Reject, R15_AssetChunkPastTotal) {
  Bytes b;
  b.u32(1);
  for (int i = 0; i < 32; ++i) b.u8(0);
  b.u32(100).u32(90).u32(20);
  for (int i = 0; i < 20; ++i) b.u8(1);
  EXPECT_EQ(Decode<AssetChunk>(b), WireError::kOutOfRange);
}

TEST(Reject, R16_RigInfoCodecInconsistent) {
  RigInfo info;
  info.rig = "r";
  info.codec = testing::MakeSyntheticRig().codec;
  info.joint_names.assign(info.codec.num_joints(), "j");
  std::swap(info.codec.order[0], info.codec.order[1]);  // a child before its parent
  auto bytes = EncodeMessage(info);
  ASSERT_FALSE(bytes.empty());
  MessageView view;
  ASSERT_EQ(ReadMessage(bytes, view), WireError::kNone);
  RigInfo out;
  EXPECT_EQ(DecodeMessage(view, out), WireError::kInvalidRig);
  info.codec = testing::MakeSyntheticRig().codec;
  info.codec.rotation_steps[2] = 0.0f;  // a zero quantum
  bytes = EncodeMessage(info);
  ASSERT_EQ(ReadMessage(bytes, view), WireError::kNone);
  EXPECT_EQ(DecodeMessage(view, out), WireError::kInvalidRig);
}

// A valid keyframe block of the synthetic rig, and the rig.
struct BlockFixture {
  testing::SyntheticRig rig = testing::MakeSyntheticRig();
  QuantizedPose pose;
  std::vector<uint8_t> block;
  BlockFixture() {
    std::vector<glm::mat4> palette, scratch(rig.num_joints());
    rig.Palette(0.2, palette);
    pose.Resize(rig.codec);
    PoseInput in;
    in.tick = 100;
    in.palette = palette;
    EXPECT_EQ(QuantizePose(rig.codec, in, nullptr, scratch, pose), WireError::kNone);
    block.resize(4096);
    size_t written = 0;
    EXPECT_EQ(WriteCompactBlock(rig.codec, 1, pose, {}, {}, block, written), WireError::kNone);
    block.resize(written);
  }
  // Decodes a hand-made keyframe block whose compact payload is `payload`.
  WireError DecodePayload(const std::vector<uint8_t>& payload) {
    Bytes b;
    b.u8(1).u8(0x01);
    uint32_t len = static_cast<uint32_t>(payload.size());
    for (; len >= 0x80; len >>= 7) b.u8(static_cast<uint8_t>(len | 0x80));
    b.u8(static_cast<uint8_t>(len)).raw(payload);
    ByteReader r(b.b);
    BlockHeader h;
    if (!ReadBlockHeader(r, h)) return r.error();
    QuantizedPose out;
    out.Resize(rig.codec);
    return DecodeCompactBlock(rig.codec, h, 100, {}, out);
  }
  // Compact keyframe payload start: identity model, then the scale-present bit.
  static void IdentityModel(BitWriter& w) {
    const float m[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
    for (float f : m) w.Bits(std::bit_cast<uint32_t>(f), 32);
    w.Bits(0, 1);
  }
};

TEST(Reject, R17_FrameBytesAfterLastBlock) {
  BlockFixture f;
  std::vector<uint8_t> body(8192);
  FrameBuilder frame(body, 100);
  std::copy(f.block.begin(), f.block.end(), frame.remaining().begin());
  ASSERT_TRUE(frame.Commit(f.block.size()));
  body.resize(frame.Finish());
  FrameView view;
  ASSERT_EQ(ReadFrame(body, view), WireError::kNone);
  body.push_back(0);
  EXPECT_EQ(ReadFrame(body, view), WireError::kTrailingBytes);
  body.pop_back();
  body[4] = 2;  // announces two blocks, holds one
  EXPECT_EQ(ReadFrame(body, view), WireError::kTruncated);
}

TEST(Reject, R18_BlockFlagsInvalid) {
  for (uint8_t flags :
       {uint8_t{0x10}, uint8_t{0x0D}, uint8_t{0x04}}) {  // reserved; 3 bases; raw+base
    Bytes b;
    b.u8(1).u8(flags).u8(1).u8(1).u8(0);
    ByteReader r(b.b);
    BlockHeader h;
    EXPECT_FALSE(ReadBlockHeader(r, h));
    EXPECT_EQ(r.error(), WireError::kOutOfRange) << int(flags);
  }
}

TEST(Reject, R19_PieceOutsideRig) {
  BlockFixture f;
  const uint16_t n = static_cast<uint16_t>(f.rig.num_joints());
  for (auto [first, count] : {std::pair<uint16_t, uint16_t>{n - 1, 2}, {0, n}}) {
    Bytes b;
    b.u8(1).u8(0x03).u16(first).u16(count).u8(0);
    ByteReader r(b.b);
    BlockHeader h;
    ASSERT_TRUE(ReadBlockHeader(r, h));
    QuantizedPose out;
    out.Resize(f.rig.codec);
    EXPECT_EQ(DecodeCompactBlock(f.rig.codec, h, 100, {}, out), WireError::kRigMismatch);
  }
}

TEST(Reject, R20_BaselineAgeZero) {
  Bytes b;
  b.u8(1).u8(0x05).u8(0).u8(0);  // compact, one baseline, age 0
  ByteReader r(b.b);
  BlockHeader h;
  EXPECT_FALSE(ReadBlockHeader(r, h));
  EXPECT_EQ(r.error(), WireError::kOutOfRange);
}

TEST(Reject, R21_BaselineNotHeld) {
  BlockFixture f;
  std::vector<uint8_t> buf(4096);
  size_t written = 0;
  QuantizedPose cur = f.pose;
  cur.tick = 103;
  ASSERT_EQ(WriteCompactBlock(f.rig.codec, 1, cur, {&f.pose, nullptr}, {}, buf, written),
            WireError::kNone);
  ByteReader r(std::span<const uint8_t>(buf.data(), written));
  BlockHeader h;
  ASSERT_TRUE(ReadBlockHeader(r, h));
  QuantizedPose out;
  out.Resize(f.rig.codec);
  EXPECT_EQ(DecodeCompactBlock(f.rig.codec, h, 103, {}, out), WireError::kMissingBaseline);
}

TEST(Reject, R22_CompactCodeInvalid) {
  BlockFixture f;
  std::vector<uint8_t> payload(128);
  {  // rotation code above the escape
    BitWriter w(payload);
    BlockFixture::IdentityModel(w);
    w.Bits(1, 1);
    w.Gamma(35);
    payload.resize(w.Finish());
    EXPECT_EQ(f.DecodePayload(payload), WireError::kOutOfRange);
  }
  payload.assign(128, 0);
  {  // escape to the index the prediction already has
    BitWriter w(payload);
    BlockFixture::IdentityModel(w);
    w.Bits(1, 1);
    w.Gamma(34);
    w.Bits(f.rig.codec.bind_reference[f.rig.codec.order[0]].rotation_index, 2);
    w.Gamma(1);
    payload.resize(w.Finish());
    EXPECT_EQ(f.DecodePayload(payload), WireError::kOutOfRange);
  }
  payload.assign(128, 0);
  {  // "changed" joint whose residuals are all zero (unchanged has one encoding)
    BitWriter w(payload);
    BlockFixture::IdentityModel(w);
    w.Bits(1, 1);
    w.Gamma(1);
    w.Bits(0, 1);
    payload.resize(w.Finish());
    EXPECT_EQ(f.DecodePayload(payload), WireError::kOutOfRange);
  }
}

TEST(Reject, R23_DecodedIntegerOutOfRange) {
  BlockFixture f;
  std::vector<uint8_t> payload(128);
  BitWriter w(payload);
  BlockFixture::IdentityModel(w);
  w.Bits(1, 1);
  w.Gamma(2 + 26);  // Exp-Golomb order 26
  for (int c = 0; c < 3; ++c) {
    w.Gamma(2);     // (z >> 26) + 1 = 2
    w.Bits(0, 26);  // z = 2^26: residual +2^25, beyond 2^24
  }
  payload.resize(w.Finish());
  EXPECT_EQ(f.DecodePayload(payload), WireError::kOutOfRange);
}

TEST(Reject, R24_CompactPaddingOrTrailingByte) {
  BlockFixture f;
  ByteReader r(f.block);
  BlockHeader h;
  ASSERT_TRUE(ReadBlockHeader(r, h));
  std::vector<uint8_t> payload(h.payload.begin(), h.payload.end());
  EXPECT_EQ(f.DecodePayload(payload), WireError::kNone);
  payload.push_back(0);
  EXPECT_EQ(f.DecodePayload(payload), WireError::kTrailingBytes);
  payload.pop_back();
  payload.back() |= 0x80;  // the last bit is padding unless the payload ends exactly on a byte
  const WireError e = f.DecodePayload(payload);
  EXPECT_TRUE(e == WireError::kBadPadding || e == WireError::kOutOfRange) << ToString(e);
}

TEST(Reject, R25_RawPayloadLengthWrong) {
  BlockFixture f;
  std::vector<glm::mat4> palette(f.rig.num_joints(), glm::mat4(1.0f)), out(palette.size());
  glm::mat4 model;
  std::vector<float> morphs;
  const size_t expected = 48 + 48 * palette.size();
  for (size_t len : {expected - 4, expected + 4}) {
    Bytes b;
    b.u8(1)
        .u8(0x00)
        .u8(static_cast<uint8_t>(0x80 | (len & 0x7F)))
        .u8(static_cast<uint8_t>(len >> 7));
    for (size_t i = 0; i < len / 4; ++i) b.f32(0.0f);
    ByteReader r(b.b);
    BlockHeader h;
    ASSERT_TRUE(ReadBlockHeader(r, h));
    EXPECT_EQ(DecodeRawBlock(f.rig.codec, h, out, model, morphs),
              len < expected ? WireError::kTruncated : WireError::kTrailingBytes);
  }
}

TEST(Reject, R26_NonFiniteInBlock) {
  BlockFixture f;
  std::vector<glm::mat4> out(f.rig.num_joints());
  glm::mat4 model;
  std::vector<float> morphs;
  const size_t len = 48 + 48 * out.size();
  Bytes b;
  b.u8(1).u8(0x00).u8(static_cast<uint8_t>(0x80 | (len & 0x7F))).u8(static_cast<uint8_t>(len >> 7));
  for (size_t i = 0; i < len / 4; ++i)
    b.f32(i == 20 ? std::numeric_limits<float>::infinity() : 0.0f);
  ByteReader r(b.b);
  BlockHeader h;
  ASSERT_TRUE(ReadBlockHeader(r, h));
  EXPECT_EQ(DecodeRawBlock(f.rig.codec, h, out, model, morphs), WireError::kNotFinite);
  std::vector<uint8_t> payload(64);
  BitWriter w(payload);
  w.Bits(std::bit_cast<uint32_t>(std::numeric_limits<float>::quiet_NaN()), 32);
  for (int i = 0; i < 11; ++i) w.Bits(0, 32);
  payload.resize(w.Finish());
  EXPECT_EQ(f.DecodePayload(payload), WireError::kNotFinite);
}

// A compact block against one baseline (the fixture's pose as tick 99) whose model field is
// `model_bits`: changed, predicted, four groups; every joint unchanged.
WireError DecodeModelAgainstA(BlockFixture& f, const std::function<void(BitWriter&)>& model_bits) {
  QuantizedPose a = f.pose;
  a.tick = 99;
  std::vector<uint8_t> payload(256);
  BitWriter w(payload);
  model_bits(w);
  w.Bits(0, 1);  // scale_present
  for (int j = 0; j < f.rig.num_joints(); ++j) w.Bits(0, 1);
  payload.resize(w.Finish());
  Bytes b;
  b.u8(1).u8(0x05).u8(1).u8(static_cast<uint8_t>(payload.size())).raw(payload);
  ByteReader r(b.b);
  BlockHeader h;
  if (!ReadBlockHeader(r, h)) return r.error();
  QuantizedPose out;
  out.Resize(f.rig.codec);
  return DecodeCompactBlock(f.rig.codec, h, 100, {&a, nullptr}, out);
}

TEST(Reject, R32_PredictedModelKeyInvalidOrUnchanged) {
  BlockFixture f;
  // a's model is the identity: key 1 is 0.0f (key 0), so its residual is the decoded key.
  auto with_key1 = [](uint32_t zigzag) {
    return [zigzag](BitWriter& w) {
      w.Bits(1, 1);
      w.Bits(1, 1);
      w.Gamma(33);  // order 31
      for (int c = 0; c < 3; ++c) compact::WriteExpGolomb(w, c == 1 ? zigzag : 0u, 31);
      for (int g = 1; g < 4; ++g) w.Gamma(1);
    };
  };
  EXPECT_EQ(DecodeModelAgainstA(f, with_key1(ZigZag(1))), WireError::kNone);
  EXPECT_EQ(DecodeModelAgainstA(f, with_key1(ZigZag(0x7F800000))), WireError::kNotFinite);
  EXPECT_EQ(DecodeModelAgainstA(f, with_key1(ZigZag(0x7FC00001))), WireError::kNotFinite);
  // Key 0 is 1.0f: a residual of 2^31 - 1 takes it beyond int32.
  EXPECT_EQ(DecodeModelAgainstA(f,
                                [](BitWriter& w) {
                                  w.Bits(1, 1);
                                  w.Bits(1, 1);
                                  w.Gamma(33);
                                  compact::WriteExpGolomb(w, ZigZag(INT32_MAX), 31);
                                  compact::WriteExpGolomb(w, 0, 31);
                                  compact::WriteExpGolomb(w, 0, 31);
                                  for (int g = 1; g < 4; ++g) w.Gamma(1);
                                }),
            WireError::kOutOfRange);
  // "Changed" with every residual zero: the model is a's, which has one encoding (bit 0).
  EXPECT_EQ(DecodeModelAgainstA(f,
                                [](BitWriter& w) {
                                  w.Bits(1, 1);
                                  w.Bits(1, 1);
                                  for (int g = 0; g < 4; ++g) w.Gamma(1);
                                }),
            WireError::kOutOfRange);
  EXPECT_EQ(DecodeModelAgainstA(f, [](BitWriter& w) { w.Bits(0, 1); }), WireError::kNone);
}

// A sealed frame_ack datagram carrying `acks` acknowledgements.
std::vector<uint8_t> SealedFrameAck(int acks, uint16_t sequence = 7) {
  DatagramFrameAck a;
  for (int i = 0; i < 16; ++i) a.cookie[i] = static_cast<uint8_t>(i * 17);
  for (int i = 0; i < acks; ++i)
    a.acks.push_back({static_cast<uint32_t>(i + 1), 1000u + static_cast<uint32_t>(i)});
  std::vector<uint8_t> d(kMaxDatagramBytes);
  const size_t n = WriteFrameAck(a, std::span<uint8_t>(d).subspan(kDatagramHeaderBytes));
  d.resize(kDatagramHeaderBytes + n);
  DatagramHeader h{DatagramType::kFrameAck, sequence, 3, 0x55u};
  EXPECT_TRUE(SealDatagram(h, d));
  return d;
}

TEST(Reject, R27_DatagramSize) {
  std::vector<uint8_t> d(kMaxDatagramBytes, 0);
  DatagramHeader h;
  std::span<const uint8_t> payload;
  ASSERT_TRUE(SealDatagram(h, d));
  EXPECT_EQ(ReadDatagram(d, h, payload), WireError::kNone);
  d.push_back(0);
  EXPECT_FALSE(SealDatagram(h, d));  // the writer refuses it too
  EXPECT_EQ(ReadDatagram(d, h, payload), WireError::kTooLarge);
  d.resize(kDatagramHeaderBytes - 1);
  EXPECT_FALSE(SealDatagram(h, d));
  EXPECT_EQ(ReadDatagram(d, h, payload), WireError::kTruncated);
}

TEST(Reject, R28_DatagramProtocolIdOrVersion) {
  std::vector<uint8_t> d(kDatagramHeaderBytes);
  DatagramHeader h;
  std::span<const uint8_t> payload;
  ASSERT_TRUE(SealDatagram(h, d));
  d[0] = 'X';
  ASSERT_TRUE(StampDatagramChecksum(d));  // only the changed field is wrong
  EXPECT_EQ(ReadDatagram(d, h, payload), WireError::kBadMagic);
  d[0] = 'P';
  d[2] = 1;                               // version 1 had no checksum
  ASSERT_TRUE(StampDatagramChecksum(d));  // only the changed field is wrong
  EXPECT_EQ(ReadDatagram(d, h, payload), WireError::kUnsupportedVersion);
}

TEST(Reject, R29_DatagramUnknownType) {
  std::vector<uint8_t> d(kDatagramHeaderBytes);
  DatagramHeader h;
  std::span<const uint8_t> payload;
  ASSERT_TRUE(SealDatagram(h, d));
  d[3] = 9;
  ASSERT_TRUE(StampDatagramChecksum(d));  // only the changed field is wrong
  EXPECT_EQ(ReadDatagram(d, h, payload), WireError::kUnknownType);
  d[3] = 0;
  ASSERT_TRUE(StampDatagramChecksum(d));  // only the changed field is wrong
  EXPECT_EQ(ReadDatagram(d, h, payload), WireError::kUnknownType);
}

// The checksum of PROTOCOL.md §8's test vector, computed outside this code (Python's
// zlib.crc32 over b"posecast" + the datagram without its checksum field).
TEST(Reject, R31_DatagramChecksumMatchesTheSpecVector) {
  std::vector<uint8_t> d = {0x50, 0x43, 2,    4,    0,    0,    0,    0,
                            0x34, 0x12, 0x02, 0x01, 0xD0, 0xC0, 0xB0, 0xA0};
  for (uint8_t i = 0; i < 16; ++i) d.push_back(i);
  d.push_back(0);
  d.push_back(0);
  EXPECT_EQ(DatagramChecksum(d), 0xB3EBC7F9u);
  DatagramHeader h{DatagramType::kFrameAck, 0x1234, 0x0102, 0xA0B0C0D0u};
  std::vector<uint8_t> sealed = d;
  ASSERT_TRUE(SealDatagram(h, sealed));
  EXPECT_EQ(sealed[4], 0xF9);
  EXPECT_EQ(sealed[7], 0xB3);
  std::span<const uint8_t> payload;
  DatagramHeader back;
  EXPECT_EQ(ReadDatagram(sealed, back, payload), WireError::kNone);
  EXPECT_EQ(ReadDatagram(d, back, payload), WireError::kBadChecksum);  // checksum field 0
}

TEST(Reject, R31_EverySingleBitFlipIsRefused) {
  const std::vector<uint8_t> good = SealedFrameAck(20);
  DatagramHeader h;
  std::span<const uint8_t> payload;
  ASSERT_EQ(ReadDatagram(good, h, payload), WireError::kNone);
  int refused = 0;
  for (size_t bit = 0; bit < good.size() * 8; ++bit) {
    std::vector<uint8_t> d = good;
    d[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
    const WireError e = ReadDatagram(d, h, payload);
    const size_t byte = bit / 8;
    const WireError expected = byte < 2    ? WireError::kBadMagic
                               : byte == 2 ? WireError::kUnsupportedVersion
                                           : WireError::kBadChecksum;
    EXPECT_EQ(e, expected) << "bit " << bit;
    refused += e != WireError::kNone;
  }
  EXPECT_EQ(refused, static_cast<int>(good.size() * 8));
}

// What UDP's ones'-complement sum cannot see: two 16-bit words trading places, or a word and
// its complement-equivalent changing together. The CRC sees both.
TEST(Reject, R31_DamageThatKeepsTheUdpSumIsRefused) {
  const std::vector<uint8_t> good = SealedFrameAck(8);
  DatagramHeader h;
  std::span<const uint8_t> payload;
  std::vector<uint8_t> swapped = good;
  std::swap(swapped[20], swapped[22]);  // the words at 20 and 22 exchange (both bytes)
  std::swap(swapped[21], swapped[23]);
  ASSERT_NE(swapped, good);
  EXPECT_EQ(ReadDatagram(swapped, h, payload), WireError::kBadChecksum);
  std::vector<uint8_t> balanced = good;
  // +1 in one 16-bit word and -1 in another leave the ones'-complement sum as it was.
  // (Bytes 24 and 26 are the high bytes of two words; neither is 0x00 or 0xFF, so no carry.)
  ASSERT_TRUE(balanced[24] != 0xFF && balanced[26] != 0x00);
  balanced[24] = static_cast<uint8_t>(balanced[24] + 1);
  balanced[26] = static_cast<uint8_t>(balanced[26] - 1);
  EXPECT_EQ(ReadDatagram(balanced, h, payload), WireError::kBadChecksum);
}

// The fault proxy's damage (1..3 random bytes replaced), many times over: nothing gets through.
TEST(Reject, R31_RandomByteDamageIsRefused) {
  std::mt19937_64 next(0x9E3779B97F4A7C15ull);
  DatagramHeader h;
  std::span<const uint8_t> payload;
  int damaged = 0, accepted = 0;
  for (int round = 0; round < 20000; ++round) {
    std::vector<uint8_t> d =
        SealedFrameAck(static_cast<int>(next() % 65), static_cast<uint16_t>(round));
    const std::vector<uint8_t> good = d;
    const int bytes = 1 + static_cast<int>(next() % 3);
    for (int k = 0; k < bytes; ++k) d[next() % d.size()] = static_cast<uint8_t>(next());
    if (d == good) continue;
    ++damaged;
    accepted += ReadDatagram(d, h, payload) == WireError::kNone;
  }
  EXPECT_GT(damaged, 19000);
  EXPECT_EQ(accepted, 0);
}

TEST(Reject, R30_DatagramPayloadMalformed) {
  std::vector<uint8_t> bind(kMinBindBytes - kDatagramHeaderBytes, 0);
  DatagramBind b;
  EXPECT_EQ(ReadBind(bind, b), WireError::kNone);
  bind.back() = 1;
  EXPECT_EQ(ReadBind(bind, b), WireError::kBadPadding);
  bind.pop_back();
  EXPECT_EQ(ReadBind(bind, b), WireError::kTruncated);
  Bytes ack;
  for (int i = 0; i < 16; ++i) ack.u8(0);
  ack.u16(kMaxDatagramAcks + 1);
  DatagramFrameAck a;
  EXPECT_EQ(ReadFrameAck(ack.b, a), WireError::kTooLarge);
}

}  // namespace
}  // namespace posecast::protocol
