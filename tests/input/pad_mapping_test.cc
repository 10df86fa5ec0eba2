// The shipped pads.toml loads, maps real reports to the standard layout, and bad files fail
// with their place.
#include "server/input/pad_mapping.h"

#include <gtest/gtest.h>

#include "server/input/device_source.h"
#include "server/input/protocol_decoders.h"
#include "tests/input/test_files.h"

namespace posecast::input {
namespace {

PadMappingSet Shipped() {
  PadMappingSet set;
  std::string error;
  EXPECT_TRUE(LoadPadMappings(DefaultPadsFile(), set, error)) << error;
  return set;
}

DeviceInfo Device(uint16_t vid, uint16_t pid, DeviceProtocol protocol = DeviceProtocol::kHid) {
  DeviceInfo d;
  d.vendor_id = vid;
  d.product_id = pid;
  d.protocol = protocol;
  return d;
}

TEST(PadMapping, ShippedFileLoadsAndCoversTheKnownPads) {
  const PadMappingSet set = Shipped();
  ASSERT_GE(set.pads.size(), 6u);
  EXPECT_EQ(set.Find(Device(0x054c, 0x05c4))->name, "Sony DualShock 4 / DualSense");
  EXPECT_EQ(set.Find(Device(0x057e, 0x2009))->name, "Nintendo Switch Pro Controller");
  EXPECT_EQ(set.Find(Device(0x045e, 0x028e, DeviceProtocol::kXbox360))->name, "Xbox 360 wired");
  EXPECT_EQ(set.Find(Device(0x1111, 0x2222))->name, "Generic HID game pad");
}

TEST(PadMapping, PdpRemoteButtonsReachTheStandardLayout) {
  POSECAST_REQUIRE_SHARED("hid");
  const PadMappingSet set = Shipped();
  const HidRecording recording = testing::LoadRecording("pdp_ps4_media_remote_bt.hidrecord");
  std::string error;
  auto decoder = MakeDecoder(Device(0x0e6f, 0x026f), recording.descriptor, error);
  ASSERT_NE(decoder, nullptr) << error;
  PadMapper mapper(set.Find(Device(0x0e6f, 0x026f)));
  // Labels from the capture -> the standard button each must press.
  const std::pair<const char*, PadButton> presses[] = {
      {"BLUE X button", PadButton::kA},        {"ORANGE CIRCLE button", PadButton::kB},
      {"PINK SQUARE button", PadButton::kX},   {"GREEN TRIANGLE button", PadButton::kY},
      {"SHARE button", PadButton::kBack},      {"OPTIONS button", PadButton::kStart},
      {"PS button", PadButton::kGuide},        {"L1 button", PadButton::kLeftShoulder},
      {"UP ARROW button", PadButton::kDpadUp}, {"LEFT ARROW button", PadButton::kDpadLeft}};
  DecodedReport out;
  for (const auto& [label, button] : presses) {
    PadState state;
    for (size_t i = 0; i + 1 < recording.reports.size(); ++i) {
      if (recording.reports[i].label != label) continue;
      ASSERT_EQ(decoder->Decode(recording.reports[i].bytes, out), DecodeStatus::kOk);
      mapper.Apply(out, state);
      EXPECT_EQ(state.buttons, 1u << static_cast<unsigned>(button)) << label;
      ASSERT_EQ(decoder->Decode(recording.reports[i + 1].bytes, out), DecodeStatus::kOk);
      mapper.Apply(out, state);
      EXPECT_EQ(state.buttons, 0u) << label << " release";
    }
  }
}

TEST(PadMapping, Xbox360SticksAreInvertedToUpNegative) {
  const PadMappingSet set = Shipped();
  PadMapper mapper(set.Find(Device(0x045e, 0x028e, DeviceProtocol::kXbox360)));
  const Xbox360Decoder decoder;
  std::vector<uint8_t> msg(20, 0);
  msg[1] = 0x14;
  msg[3] = 0x10;  // A
  msg[5] = 0xff;  // RT full
  msg[8] = 0xff;  // LY = 32767: stick up
  msg[9] = 0x7f;
  DecodedReport out;
  ASSERT_EQ(decoder.Decode(msg, out), DecodeStatus::kOk);
  PadState state;
  mapper.Apply(out, state);
  EXPECT_FLOAT_EQ(state.axis(PadAxis::kLeftY), -1.0f);
  EXPECT_FLOAT_EQ(state.axis(PadAxis::kRightTrigger), 1.0f);
  EXPECT_FLOAT_EQ(state.axis(PadAxis::kLeftTrigger), 0.0f);
  EXPECT_TRUE(state.pressed(PadButton::kA));
}

TEST(PadMapping, ReportsWithoutAControlLeaveItAlone) {
  PadMappingSet set;
  std::string error;
  ASSERT_TRUE(
      ParsePadMappings("[[pad]]\nprotocol = \"hid\"\na = \"b1\"\nguide = \"ac_home\"\n"
                       "lefttrigger = \"+z\"\n",
                       "t.toml", set, error))
      << error;
  PadMapper mapper(&set.pads[0]);
  PadState state;
  DecodedReport buttons;
  buttons.buttons = {1};
  buttons.button_first = 1;
  buttons.button_last = 8;
  mapper.Apply(buttons, state);
  EXPECT_TRUE(state.pressed(PadButton::kA));
  DecodedReport other;  // e.g. report 0x02 with only AC Home
  other.usages.push_back({"ac_home", 0, 1});
  mapper.Apply(other, state);
  EXPECT_TRUE(state.pressed(PadButton::kA));
  EXPECT_TRUE(state.pressed(PadButton::kGuide));
  DecodedReport axis;
  axis.axes.push_back({"z", 0, -0.5});
  mapper.Apply(axis, state);
  EXPECT_FLOAT_EQ(state.axis(PadAxis::kLeftTrigger), 0.0f);  // "+z": negative half reads 0
  axis.axes[0].value = 0.25;
  mapper.Apply(axis, state);
  EXPECT_FLOAT_EQ(state.axis(PadAxis::kLeftTrigger), 0.25f);
}

TEST(PadMapping, ErrorsNameTheLineAndKey) {
  PadMappingSet set;
  std::string error;
  EXPECT_FALSE(
      ParsePadMappings("[[pad]]\nprotocol = \"hid\"\nshoulder = \"b1\"\n", "p.toml", set, error));
  EXPECT_NE(error.find("p.toml:3"), std::string::npos) << error;
  EXPECT_NE(error.find("shoulder"), std::string::npos) << error;
  EXPECT_FALSE(ParsePadMappings("[[pad]]\ndevices = [\"54c:5c4\"]\n", "p.toml", set, error));
  EXPECT_NE(error.find("054c:05c4"), std::string::npos) << error;
  EXPECT_FALSE(ParsePadMappings("[[pad]]\nprotocol = \"hid\"\na = \"b0\"\n", "p.toml", set, error));
  EXPECT_FALSE(
      ParsePadMappings("[[pad]]\nprotocol = \"hid\"\na = \"hat.north\"\n", "p.toml", set, error));
  EXPECT_FALSE(ParsePadMappings("[[pad]]\nname = \"x\"\n", "p.toml", set, error));
  EXPECT_NE(error.find("needs devices or protocol"), std::string::npos);
  EXPECT_FALSE(ParsePadMappings("[[pad]\n", "p.toml", set, error));
  EXPECT_NE(error.find("p.toml:1"), std::string::npos) << error;
}

TEST(PadSource, ParsesTheSyntax) {
  PadSource s;
  std::string error;
  ASSERT_TRUE(PadSource::Parse("-~ry", s, error)) << error;
  EXPECT_EQ(s.kind, PadSource::Kind::kUsage);
  EXPECT_EQ(s.name, "ry");
  EXPECT_TRUE(s.invert);
  EXPECT_EQ(s.half, -1);
  ASSERT_TRUE(PadSource::Parse("b12", s, error));
  EXPECT_EQ(s.button, 12u);
  ASSERT_TRUE(PadSource::Parse("hat_switch.left", s, error));
  EXPECT_EQ(s.hat_direction, 3);
  EXPECT_FALSE(PadSource::Parse("X", s, error));
  EXPECT_FALSE(PadSource::Parse("~b3", s, error));
}

}  // namespace
}  // namespace posecast::input
