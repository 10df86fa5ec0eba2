// The libusb / Switch Pro decoders and handshakes on the *.usbtrace.txt captures.
#include <gtest/gtest.h>

#include "server/input/protocol_decoders.h"
#include "server/input/recordings.h"
#include "tests/input/test_files.h"

namespace posecast::input {
namespace {

std::vector<UsbTransfer> LoadTrace(const std::string& name) {
  std::string text, error;
  std::vector<UsbTransfer> out;
  EXPECT_TRUE(ReadTextFile((testing::HidDir() / name).string(), text, error)) << error;
  EXPECT_TRUE(ParseUsbTrace(text, out, error)) << error;
  return out;
}

int64_t Raw(const DecodedReport& r, std::string_view name) {
  for (const UsageValue& u : r.usages) {
    if (u.name == name) return u.raw;
  }
  ADD_FAILURE() << "no usage " << name;
  return 0;
}

double Axis(const DecodedReport& r, std::string_view name) {
  for (const AxisValue& a : r.axes) {
    if (a.name == name) return a.value;
  }
  ADD_FAILURE() << "no axis " << name;
  return 0;
}

TEST(Xbox360, TraceDecodes) {
  POSECAST_REQUIRE_SHARED("hid");
  const Xbox360Decoder decoder;
  DecodedReport out;
  decoder.Reserve(out);
  std::vector<DecodedReport> inputs;
  int not_input = 0;
  for (const UsbTransfer& t : LoadTrace("xbox360_wired_usb.usbtrace.txt")) {
    if (!t.in) continue;
    const DecodeStatus status = decoder.Decode(t.bytes, out);
    ASSERT_NE(status, DecodeStatus::kError) << "line " << t.line << ": " << out.message();
    if (status == DecodeStatus::kOk) {
      inputs.push_back(out);
    } else {
      ++not_input;
    }
  }
  EXPECT_EQ(not_input, 8);  // LED, two status and headset messages, twice
  ASSERT_EQ(inputs.size(), 3u);
  // Values from the trace's comments (xboxdrv / tattiebogle captures).
  EXPECT_EQ(Raw(inputs[0], "x"), -4759);
  EXPECT_EQ(Raw(inputs[0], "y"), -221);
  EXPECT_EQ(Raw(inputs[0], "rx"), 107);
  EXPECT_EQ(Raw(inputs[0], "ry"), 789);
  EXPECT_EQ(Raw(inputs[1], "x"), -4868);
  EXPECT_EQ(Raw(inputs[2], "x"), -4350);
  EXPECT_EQ(Raw(inputs[2], "y"), -505);
  EXPECT_EQ(Raw(inputs[2], "rx"), 1934);
  EXPECT_EQ(Raw(inputs[2], "ry"), -558);
  EXPECT_EQ(Raw(inputs[0], "z"), 0);
  EXPECT_DOUBLE_EQ(Axis(inputs[0], "z"), -1.0);
  EXPECT_NEAR(Axis(inputs[0], "x"), 2.0 * (-4759 + 32768) / 65535.0 - 1.0, 1e-12);
  EXPECT_TRUE(inputs[0].buttons.empty());
  EXPECT_TRUE(inputs[0].hats.empty());
}

TEST(Xbox360, ButtonsAreBitPositionsAndShortMessagesFail) {
  const Xbox360Decoder decoder;
  DecodedReport out;
  // Synthetic input: A (byte 3 bit 4) and d-pad up (byte 2 bit 0), LT 255.
  std::vector<uint8_t> msg(20, 0);
  msg[1] = 0x14;
  msg[2] = 0x01;
  msg[3] = 0x10;
  msg[4] = 0xff;
  ASSERT_EQ(decoder.Decode(msg, out), DecodeStatus::kOk);
  EXPECT_EQ(out.buttons, (std::vector<uint32_t>{1, 13}));
  EXPECT_DOUBLE_EQ(Axis(out, "z"), 1.0);
  EXPECT_EQ(decoder.Decode(std::span(msg).first(12), out), DecodeStatus::kError);
  EXPECT_EQ(decoder.Decode(std::vector<uint8_t>{0x00}, out), DecodeStatus::kError);
  EXPECT_EQ(decoder.Decode(std::vector<uint8_t>{0x42, 0x03, 0x00}, out), DecodeStatus::kError);
}

TEST(XboxOneGip, AnnounceIsNotInputAndInitPacketsMatchXpad) {
  POSECAST_REQUIRE_SHARED("hid");
  const XboxOneGipDecoder decoder;
  DecodedReport out;
  std::vector<Packet> trace_out;
  for (const UsbTransfer& t : LoadTrace("xbox_one_gip_usb.usbtrace.txt")) {
    if (t.in) {
      EXPECT_EQ(decoder.Decode(t.bytes, out), DecodeStatus::kNotInput) << out.message();
      EXPECT_EQ(t.bytes[0], 0x02);
    } else {
      trace_out.push_back(t.bytes);
    }
  }
  ASSERT_GE(trace_out.size(), 6u);
  auto same_but_sequence = [](Packet a, Packet b) {
    if (a.size() != b.size() || a.size() < 3) return false;
    a[2] = b[2] = 0;
    return a == b;
  };
  // Every pad: the power-on packet only.
  XboxOneGipSession plain(0x045e, 0x02d1);
  std::vector<Packet> sent;
  plain.Start(sent);
  ASSERT_EQ(sent.size(), 1u);
  EXPECT_TRUE(same_but_sequence(sent[0], trace_out[0]));
  // Hori 0f0d:0067 adds xboxone_hori_init; PowerA 24c6:541a the rumble begin / end pair.
  XboxOneGipSession hori(0x0f0d, 0x0067);
  sent.clear();
  hori.Start(sent);
  ASSERT_EQ(sent.size(), 2u);
  EXPECT_TRUE(same_but_sequence(sent[1], trace_out[1]));
  XboxOneGipSession powera(0x24c6, 0x541a);
  sent.clear();
  powera.Start(sent);
  ASSERT_EQ(sent.size(), 3u);
  EXPECT_TRUE(same_but_sequence(sent[1], trace_out[2]));
  EXPECT_TRUE(same_but_sequence(sent[2], trace_out[3]));
  // Sequence numbers run.
  EXPECT_NE(sent[0][2], sent[1][2]);
  // A guide message flagged 0x30 is acked with its own sequence number (template in the trace).
  sent.clear();
  powera.OnInput(std::vector<uint8_t>{0x07, 0x30, 0x2a, 0x02, 0x01, 0x5b}, sent);
  ASSERT_EQ(sent.size(), 1u);
  Packet expected_ack = trace_out[4];
  expected_ack[2] = 0x2a;
  EXPECT_EQ(sent[0], expected_ack);
  // Announcing again resends the init.
  sent.clear();
  powera.OnInput(std::vector<uint8_t>{0x02, 0x20, 0x03, 0x1c}, sent);
  EXPECT_EQ(sent.size(), 3u);
}

TEST(XboxOneGip, InputAndGuideDecode) {
  // Synthetic input built from the format in the trace / xpad.c (no real capture exists):
  // A + LB, LT 1023, LX -32768, RY 32767.
  const XboxOneGipDecoder decoder;
  DecodedReport out;
  std::vector<uint8_t> msg = {0x20, 0x00, 0x05, 0x0e, 0x10, 0x10, 0xff, 0x03, 0x00,
                              0x00, 0x00, 0x80, 0x00, 0x00, 0x00, 0x00, 0xff, 0x7f};
  ASSERT_EQ(decoder.Decode(msg, out), DecodeStatus::kOk) << out.message();
  EXPECT_EQ(out.report_id, 0x20);
  EXPECT_EQ(out.buttons, (std::vector<uint32_t>{5, 13}));
  EXPECT_EQ(Raw(out, "z"), 1023);
  EXPECT_EQ(Raw(out, "x"), -32768);
  EXPECT_EQ(Raw(out, "ry"), 32767);
  EXPECT_DOUBLE_EQ(Axis(out, "x"), -1.0);
  EXPECT_DOUBLE_EQ(Axis(out, "ry"), 1.0);
  msg[3] = 0x20;  // claims more payload than sent
  EXPECT_EQ(decoder.Decode(msg, out), DecodeStatus::kError);
  ASSERT_EQ(decoder.Decode(std::vector<uint8_t>{0x07, 0x30, 0x01, 0x02, 0x01, 0x5b}, out),
            DecodeStatus::kOk);
  EXPECT_EQ(Raw(out, "system_main_menu"), 1);
}

TEST(SwitchPro, FullReportAndRepliesDecode) {
  POSECAST_REQUIRE_SHARED("hid");
  const SwitchProDecoder decoder;
  DecodedReport out;
  decoder.Reserve(out);
  int replies = 0, full = 0, handshake = 0;
  for (const UsbTransfer& t : LoadTrace("switch_pro_usb.usbtrace.txt")) {
    if (!t.in) continue;
    const DecodeStatus status = decoder.Decode(t.bytes, out);
    ASSERT_NE(status, DecodeStatus::kError) << "line " << t.line << ": " << out.message();
    if (t.bytes[0] == 0x81) {
      EXPECT_EQ(status, DecodeStatus::kNotInput);
      ++handshake;
    } else if (t.bytes[0] == 0x21) {
      // Every reply carries the input header; nothing pressed (byte 4 0x80 is the charging-grip
      // status bit, not a button).
      EXPECT_TRUE(out.buttons.empty()) << "line " << t.line;
      EXPECT_EQ(t.bytes[4], 0x80);
      ++replies;
    } else {
      ASSERT_EQ(t.bytes[0], 0x30);
      // NOTES.md 3.4: L (2097, 1986), R (2012, 1971), no buttons.
      EXPECT_EQ(Raw(out, "x"), 2097);
      EXPECT_EQ(Raw(out, "y"), 1986);
      EXPECT_EQ(Raw(out, "z"), 2012);
      EXPECT_EQ(Raw(out, "rz"), 1971);
      EXPECT_TRUE(out.buttons.empty());
      EXPECT_NEAR(Axis(out, "x"), 2.0 * 2097 / 4095.0 - 1.0, 1e-12);
      ++full;
    }
  }
  EXPECT_EQ(handshake, 3);
  EXPECT_EQ(replies, 18);  // README: 20 IN = 2 x 0x81 + 18 x 0x21, plus 0x30 and a second 0x81
  EXPECT_EQ(full, 1);
  EXPECT_EQ(decoder.Decode(std::vector<uint8_t>{0x30, 0x00, 0x91}, out), DecodeStatus::kError);
  EXPECT_EQ(decoder.Decode(std::vector<uint8_t>{0x99, 0x00}, out), DecodeStatus::kError);
}

TEST(SwitchPro, HandshakeFollowsTheCapturedExchange) {
  POSECAST_REQUIRE_SHARED("hid");
  const std::vector<UsbTransfer> trace = LoadTrace("switch_pro_usb.usbtrace.txt");
  std::vector<Packet> console_out, replies;
  for (const UsbTransfer& t : trace) (t.in ? replies : console_out).push_back(t.bytes);
  auto console_sent = [&](const Packet& p) {
    for (const Packet& c : console_out) {
      if (c.size() == p.size() && c[0] == p[0] &&
          (p[0] != 0x01 ? c == p : (c[10] == p[10] && c[11] == p[11]))) {
        return true;
      }
    }
    return false;
  };
  SwitchProUsbSession session;
  std::vector<Packet> sent;
  session.Start(sent);
  ASSERT_EQ(sent, (std::vector<Packet>{{0x80, 0x01}}));
  // Feed the pad's real replies in order; every packet we send must be one the console sent
  // (same command, same subcommand and argument, same length).
  std::vector<Packet> all = sent;
  for (const Packet& reply : replies) {
    sent.clear();
    session.OnInput(reply, sent);
    all.insert(all.end(), sent.begin(), sent.end());
    if (session.streaming()) break;
  }
  EXPECT_TRUE(session.streaming());
  ASSERT_EQ(all.size(), 5u);
  EXPECT_EQ(all[1], (Packet{0x80, 0x02}));
  EXPECT_EQ(all[2], (Packet{0x80, 0x04}));
  EXPECT_EQ(all[3][10], 0x03);  // set input report mode
  EXPECT_EQ(all[3][11], 0x30);  // full mode
  EXPECT_EQ(all[4][10], 0x30);  // player LEDs
  for (const Packet& p : all) EXPECT_TRUE(console_sent(p)) << "packet 0x" << std::hex << +p[0];
  EXPECT_NE(all[3][1], all[4][1]);  // the counter advances
}

TEST(SwitchPro, HandshakeStepIsResentWhenTheReplyIsLost) {
  SwitchProUsbSession session;
  std::vector<Packet> sent;
  session.Start(sent);
  sent.clear();
  for (int i = 0; i < 19; ++i) session.OnIdle(sent);
  EXPECT_TRUE(sent.empty());
  session.OnIdle(sent);
  EXPECT_EQ(sent, (std::vector<Packet>{{0x80, 0x01}}));
}

}  // namespace
}  // namespace posecast::input
