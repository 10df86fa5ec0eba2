// SDL gamecontrollerdb import: the Logitech Dual Action line quoted in NOTES.md §3.5 resolved
// against the real Dual Action descriptor.
#include "server/input/sdl_mapping.h"

#include <gtest/gtest.h>

#include "tests/input/test_files.h"

namespace posecast::input {
namespace {

TEST(SdlMapping, DualActionLineResolvesAgainstItsDescriptor) {
  POSECAST_REQUIRE_SHARED("hid");
  HidDescriptor d = testing::ParseShared("logitech_dual_action.desc.hex");
  std::string error;
  auto decoder = HidReportDecoder::Create(d, error);
  ASSERT_NE(decoder, nullptr) << error;
  const std::vector<std::string> axes = SdlAxisOrder(*decoder);
  EXPECT_EQ(axes, (std::vector<std::string>{"x", "y", "z", "rz"}));
  // SDL's entry (as in SDL's database): buttons are 0-based joystick indices.
  const std::string line =
      "030000006d04000016c2000011010000,Logitech Dual Action,a:b1,b:b2,back:b8,dpdown:h0.4,"
      "dpleft:h0.8,dpright:h0.2,dpup:h0.1,leftshoulder:b4,leftstick:b10,lefttrigger:b6,"
      "leftx:a0,lefty:a1,rightshoulder:b5,rightstick:b11,righttrigger:b7,rightx:a2,righty:a3,"
      "start:b9,x:b0,y:b3,platform:Linux,";
  PadMapping m;
  ASSERT_TRUE(ParseSdlMapping(line, axes, m, error)) << error;
  ASSERT_EQ(m.devices.size(), 1u);
  EXPECT_EQ(m.devices[0], (std::pair<uint16_t, uint16_t>{0x046d, 0xc216}));
  const auto& a = *m.buttons[static_cast<size_t>(PadButton::kA)];
  EXPECT_EQ(a.kind, PadSource::Kind::kButton);
  EXPECT_EQ(a.button, 2u);  // NOTES: button 2 = A
  EXPECT_EQ(m.buttons[static_cast<size_t>(PadButton::kX)]->button, 1u);
  EXPECT_EQ(m.axes[static_cast<size_t>(PadAxis::kRightX)]->name, "z");
  EXPECT_EQ(m.axes[static_cast<size_t>(PadAxis::kRightY)]->name, "rz");
  const auto& left = *m.buttons[static_cast<size_t>(PadButton::kDpadLeft)];
  EXPECT_EQ(left.kind, PadSource::Kind::kHat);
  EXPECT_EQ(left.name, "hat_switch");
  EXPECT_EQ(left.hat_direction, 3);
}

TEST(SdlMapping, RejectsWhatItCannotMap) {
  PadMapping m;
  std::string error;
  const std::vector<std::string> axes = {"x", "y"};
  EXPECT_FALSE(ParseSdlMapping("nope,Pad,a:b0", axes, m, error));
  const std::string guid = "03000000112200003344000000000000";
  EXPECT_FALSE(ParseSdlMapping(guid + ",Pad,leftx:a5", axes, m, error));
  EXPECT_NE(error.find("2 axes"), std::string::npos);
  EXPECT_FALSE(ParseSdlMapping(guid + ",Pad,+leftx:b0", axes, m, error));
  EXPECT_FALSE(ParseSdlMapping(guid + ",Pad,dpup:h0.3", axes, m, error));
  ASSERT_TRUE(ParseSdlMapping(guid + ",Pad,lefty:a1~,righttrigger:+a0,crc:1234", axes, m, error));
  EXPECT_TRUE(m.axes[static_cast<size_t>(PadAxis::kLeftY)]->invert);
  EXPECT_EQ(m.axes[static_cast<size_t>(PadAxis::kRightTrigger)]->half, 1);
  EXPECT_EQ(m.devices[0], (std::pair<uint16_t, uint16_t>{0x2211, 0x4433}));
}

}  // namespace
}  // namespace posecast::input
