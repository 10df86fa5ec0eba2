// Readers for the four recording formats.
#include "server/input/recordings.h"

#include <gtest/gtest.h>

#include <fstream>

#include "server/input/replay_track.h"
#include "tests/input/test_files.h"

namespace posecast::input {
namespace {

TEST(Recordings, HexBytesAcceptCommonSpellings) {
  std::vector<uint8_t> out;
  std::string error;
  ASSERT_TRUE(ParseHexBytes("05 01,0xa1\tff", out, error)) << error;
  EXPECT_EQ(out, (std::vector<uint8_t>{0x05, 0x01, 0xa1, 0xff}));
  EXPECT_FALSE(ParseHexBytes("05 zz", out, error));
  EXPECT_NE(error.find("zz"), std::string::npos);
  EXPECT_FALSE(ParseHexBytes("123", out, error));
}

TEST(Recordings, DescriptorHexSkipsCommentsAndNamesTheLine) {
  std::vector<uint8_t> out;
  std::string error;
  ASSERT_TRUE(ParseDescriptorHex("# header\n05 01 # usage page\n09 05\n", out, error));
  EXPECT_EQ(out, (std::vector<uint8_t>{0x05, 0x01, 0x09, 0x05}));
  EXPECT_FALSE(ParseDescriptorHex("05 01\n09 5g\n", out, error));
  EXPECT_NE(error.find("line 2"), std::string::npos);
}

TEST(Recordings, HidRecordKeepsExpectAndLabels) {
  const std::string text =
      "R: 2 05 01\nN: Pad\nI: 3 054c 05c4\n# SHARE button\n# expect: id=1 buttons=[9]\n"
      "E: 000001.500000 3 01 02 03\nE: 000002.000000 4 01 02\n";
  HidRecording r;
  std::string error;
  ASSERT_TRUE(ParseHidRecording(text, r, error)) << error;
  EXPECT_EQ(r.descriptor, (std::vector<uint8_t>{0x05, 0x01}));
  EXPECT_EQ(r.name, "Pad");
  EXPECT_EQ(*r.vendor_id, 0x054c);
  EXPECT_EQ(*r.bus, 3);
  ASSERT_EQ(r.reports.size(), 2u);
  EXPECT_EQ(r.reports[0].label, "SHARE button");
  EXPECT_EQ(*r.reports[0].expect, "id=1 buttons=[9]");
  EXPECT_DOUBLE_EQ(r.reports[0].time, 1.5);
  EXPECT_FALSE(r.reports[1].expect.has_value());
  ASSERT_EQ(r.warnings.size(), 1u);  // second E: declares 4 bytes, holds 2: kept, warned
  EXPECT_NE(r.warnings[0].find("line 7"), std::string::npos);
  EXPECT_FALSE(ParseHidRecording("I: 3 zz 1\n", r, error));
  EXPECT_NE(error.find("line 1"), std::string::npos);
}

TEST(Recordings, UsbTraceDirectionsAndComments) {
  std::vector<UsbTransfer> out;
  std::string error;
  ASSERT_TRUE(ParseUsbTrace("# c\nIN  01 03 0e   # LED\nOUT 80 01\n", out, error)) << error;
  ASSERT_EQ(out.size(), 2u);
  EXPECT_TRUE(out[0].in);
  EXPECT_EQ(out[0].comment, "LED");
  EXPECT_FALSE(out[1].in);
  EXPECT_EQ(out[1].line, 3);
  EXPECT_FALSE(ParseUsbTrace("SIDEWAYS 00\n", out, error));
}

TEST(Recordings, EverySharedFileLoads) {
  POSECAST_REQUIRE_SHARED("hid");
  int files = 0;
  for (const std::string suffix : {".hidrecord", ".events", ".usbtrace.txt"}) {
    for (const auto& path : testing::HidFiles(suffix)) {
      ReplayTrack track;
      std::string error;
      ASSERT_TRUE(LoadReplayTrack(path.string(), "", "", track, error)) << error;
      EXPECT_FALSE(track.messages.empty()) << path;
      EXPECT_TRUE(track.warnings.empty()) << path << ": " << track.warnings[0];
      ++files;
    }
  }
  EXPECT_EQ(files, 8);
}

TEST(Recordings, UsbProtocolIsDetectedFromTheMessages) {
  POSECAST_REQUIRE_SHARED("hid");
  const std::pair<const char*, DeviceProtocol> files[] = {
      {"xbox360_wired_usb.usbtrace.txt", DeviceProtocol::kXbox360},
      {"xbox_one_gip_usb.usbtrace.txt", DeviceProtocol::kXboxOneGip},
      {"switch_pro_usb.usbtrace.txt", DeviceProtocol::kHid}};
  for (const auto& [name, protocol] : files) {
    ReplayTrack track;
    std::string error;
    ASSERT_TRUE(LoadReplayTrack((testing::HidDir() / name).string(), "", "", track, error));
    EXPECT_EQ(track.device.protocol, protocol) << name;
  }
  ReplayTrack track;
  std::string error;
  ASSERT_TRUE(LoadReplayTrack((testing::HidDir() / "switch_pro_usb.usbtrace.txt").string(), "", "",
                              track, error));
  EXPECT_TRUE(IsSwitchPro(track.device.vendor_id, track.device.product_id));
}

TEST(Recordings, DescriptorFilesInEveryForm) {
  POSECAST_REQUIRE_SHARED("hid");
  const std::vector<uint8_t> from_hex = testing::LoadDescriptor("dualsense_usb.desc.hex");
  const std::vector<uint8_t> from_record = testing::LoadDescriptor("dualsense_usb.hidrecord");
  EXPECT_EQ(from_hex.size(), 273u);
  EXPECT_EQ(from_hex, from_record);
  // Binary, as in sysfs report_descriptor.
  const auto path = std::filesystem::temp_directory_path() / "posecast_input_desc.bin";
  {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(from_hex.data()),
              static_cast<std::streamsize>(from_hex.size()));
  }
  std::vector<uint8_t> from_binary;
  std::string error;
  ASSERT_TRUE(LoadDescriptorFile(path.string(), from_binary, error)) << error;
  EXPECT_EQ(from_binary, from_hex);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace posecast::input
