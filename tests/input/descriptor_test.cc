// The report-descriptor parser on every real descriptor in ../shared/hid and on hand-made
// descriptors exercising the odd encodings real devices use.
#include <gtest/gtest.h>

#include "server/input/hid_descriptor.h"
#include "tests/input/test_files.h"

namespace posecast::input {
namespace {

using testing::HidDir;
using testing::HidFiles;
using testing::ParseShared;

uint32_t WireBytes(const HidDescriptor& d, ReportType type, uint8_t id) {
  const HidReportInfo* r = d.FindReport(type, id);
  return r == nullptr ? 0 : r->WireBytes(d.uses_report_ids);
}

TEST(HidDescriptor, EveryDescriptorInSharedParses) {
  POSECAST_REQUIRE_SHARED("hid");
  int parsed = 0;
  for (const auto& path : HidFiles(".desc.hex")) {
    HidDescriptor d = ParseShared(path.filename().string());
    EXPECT_FALSE(d.fields.empty()) << path;
    EXPECT_NE(d.FindReport(ReportType::kInput, d.uses_report_ids ? d.reports[0].id : 0), nullptr)
        << path;
    ++parsed;
  }
  for (const auto& path : HidFiles(".hidrecord")) {
    const HidRecording recording = testing::LoadRecording(path.filename().string());
    ASSERT_TRUE(recording.has_descriptor) << path;
    HidDescriptor d;
    std::string error;
    EXPECT_TRUE(ParseHidDescriptor(recording.descriptor, d, error)) << path << ": " << error;
    ++parsed;
  }
  EXPECT_EQ(parsed, 19 + 4);  // the *.desc.hex and *.hidrecord files listed in README.md
}

// Sizes from ../shared/hid/NOTES.md §6.1 (decoded by hand there, independently of this parser).
TEST(HidDescriptor, ReportSizesMatchTheNotes) {
  POSECAST_REQUIRE_SHARED("hid");
  const HidDescriptor ds4 = ParseShared("dualshock4_usb.desc.hex");
  EXPECT_TRUE(ds4.uses_report_ids);
  EXPECT_EQ(WireBytes(ds4, ReportType::kInput, 0x01), 64u);
  EXPECT_EQ(WireBytes(ds4, ReportType::kOutput, 0x05), 32u);
  EXPECT_EQ(WireBytes(ds4, ReportType::kFeature, 0x02), 37u);
  const HidDescriptor ds4v2 = ParseShared("dualshock4_usb_09cc_variant.desc.hex");
  EXPECT_EQ(WireBytes(ds4v2, ReportType::kInput, 0x01), 64u);
  EXPECT_EQ(WireBytes(ds4v2, ReportType::kOutput, 0x05), 32u);
  EXPECT_EQ(WireBytes(ParseShared("dualsense_usb.desc.hex"), ReportType::kInput, 0x01), 64u);
  EXPECT_EQ(WireBytes(ParseShared("dualshock4_bt.desc.hex"), ReportType::kInput, 0x01), 10u);
  EXPECT_EQ(WireBytes(ParseShared("dualsense_bt.desc.hex"), ReportType::kInput, 0x01), 10u);
  EXPECT_EQ(WireBytes(ParseShared("xbox_series_bt_0b13.desc.hex"), ReportType::kInput, 0x01), 17u);
  EXPECT_EQ(WireBytes(ParseShared("xbox_one_s_bt_02fd_linux.desc.hex"), ReportType::kInput, 1),
            17u);
  EXPECT_EQ(WireBytes(ParseShared("xbox_elite2_bt_0b22.desc.hex"), ReportType::kInput, 0x01), 20u);
  EXPECT_EQ(WireBytes(ParseShared("switch_pro_usb.desc.hex"), ReportType::kInput, 0x30), 64u);
  const HidDescriptor f310 = ParseShared("logitech_f310_dinput.desc.hex");
  EXPECT_FALSE(f310.uses_report_ids);
  EXPECT_EQ(WireBytes(f310, ReportType::kInput, 0), 8u);
  const HidDescriptor raptor = ParseShared("fr_tec_raptor_mach2_11c0_5606.desc.hex");
  EXPECT_EQ(WireBytes(raptor, ReportType::kInput, 0x01), 64u);
  EXPECT_EQ(WireBytes(raptor, ReportType::kFeature, 0x59), 129u);
}

TEST(HidDescriptor, SwitchProExtendedUsagesCarryTheirPage) {
  POSECAST_REQUIRE_SHARED("hid");
  const HidDescriptor d = ParseShared("switch_pro_usb.desc.hex");
  bool found_x = false;
  for (const HidField& f : d.fields) {
    for (const uint32_t u : f.usages) found_x = found_x || u == MakeUsage(0x01, 0x30);
  }
  EXPECT_TRUE(found_x);  // written as `0b 30 00 01 00`
}

TEST(HidDescriptor, RaptorRepeatsTheLastButtonUsage) {
  POSECAST_REQUIRE_SHARED("hid");
  const HidDescriptor d = ParseShared("fr_tec_raptor_mach2_11c0_5606.desc.hex");
  const HidField* buttons = nullptr;
  for (const HidField& f : d.fields) {
    if (f.type == ReportType::kInput && f.count == 128) buttons = &f;
  }
  ASSERT_NE(buttons, nullptr);
  EXPECT_EQ(buttons->usages.size(), 29u);
  EXPECT_EQ(buttons->VariableUsage(127), buttons->usages.back());
}

HidDescriptor ParseOk(std::vector<uint8_t> bytes) {
  HidDescriptor d;
  std::string error;
  EXPECT_TRUE(ParseHidDescriptor(bytes, d, error)) << error;
  return d;
}

std::string ParseError(std::vector<uint8_t> bytes) {
  HidDescriptor d;
  std::string error;
  EXPECT_FALSE(ParseHidDescriptor(bytes, d, error));
  return error;
}

TEST(HidDescriptor, AcceptsOddRealEncodings) {
  // End Collection with a data byte (SideWinder), a trailing 0x00 item (Xbox BT), a long item.
  const HidDescriptor d =
      ParseOk({0x05, 0x01, 0x09, 0x05, 0xa1, 0x01, 0x09, 0x30, 0x15, 0x00, 0x25, 0x7f, 0x75,
               0x08, 0x95, 0x01, 0x81, 0x02, 0xfe, 0x02, 0x10, 0xaa, 0xbb, 0xc1, 0x00, 0x00});
  ASSERT_EQ(d.fields.size(), 1u);
  EXPECT_EQ(d.fields[0].usages[0], MakeUsage(0x01, 0x30));
  EXPECT_EQ(d.application_usages, std::vector<uint32_t>{MakeUsage(0x01, 0x05)});
  EXPECT_GE(d.warnings.size(), 3u);
}

TEST(HidDescriptor, LogicalMaximumIsUnsignedWhenMinimumIsNot) {
  // `25 ff` after `15 00` is 255 (as Linux reads it); after `15 81` it is -1.
  const HidDescriptor d = ParseOk({0x09, 0x30, 0x15, 0x00, 0x25, 0xff, 0x75, 0x08, 0x95, 0x01,
                                   0x81, 0x02, 0x09, 0x31, 0x15, 0x81, 0x25, 0x7f, 0x81, 0x02});
  ASSERT_EQ(d.fields.size(), 2u);
  EXPECT_EQ(d.fields[0].logical_max, 255);
  EXPECT_EQ(d.fields[1].logical_min, -127);
  EXPECT_EQ(d.fields[1].logical_max, 127);
  EXPECT_EQ(d.fields[1].bit_offset, 8u);
}

TEST(HidDescriptor, PushPopRestoresGlobals) {
  const HidDescriptor d = ParseOk({0x05, 0x01, 0x75, 0x08, 0x95, 0x01, 0xa4, 0x75, 0x04, 0x09, 0x30,
                                   0x81, 0x02, 0xb4, 0x09, 0x31, 0x81, 0x02});
  ASSERT_EQ(d.fields.size(), 2u);
  EXPECT_EQ(d.fields[0].bit_size, 4u);
  EXPECT_EQ(d.fields[1].bit_size, 8u);
  EXPECT_EQ(d.fields[1].bit_offset, 4u);
  EXPECT_NE(ParseError({0xb4}).find("Pop without Push"), std::string::npos);
}

TEST(HidDescriptor, ReportIdsSplitLayouts) {
  const HidDescriptor d = ParseOk({0x85, 0x01, 0x09, 0x30, 0x75, 0x08, 0x95, 0x02, 0x81, 0x02,
                                   0x85, 0x02, 0x09, 0x31, 0x95, 0x03, 0x81, 0x02, 0x91, 0x02});
  EXPECT_TRUE(d.uses_report_ids);
  EXPECT_EQ(WireBytes(d, ReportType::kInput, 1), 3u);
  EXPECT_EQ(WireBytes(d, ReportType::kInput, 2), 4u);
  EXPECT_EQ(WireBytes(d, ReportType::kOutput, 2), 4u);
  EXPECT_EQ(d.fields[1].bit_offset, 0u);  // offsets restart after each report's ID byte
}

TEST(HidDescriptor, RejectsTruncatedAndAbsurdItems) {
  EXPECT_NE(ParseError({0x05}).find("past the end"), std::string::npos);
  EXPECT_NE(ParseError({0x27, 0xff, 0xff}).find("offset 0x0000"), std::string::npos);
  EXPECT_NE(ParseError({0xfe, 0x05, 0x00, 0x01}).find("long item"), std::string::npos);
  EXPECT_FALSE(ParseError({0x85, 0x00}).empty());        // report ID 0 is reserved
  EXPECT_FALSE(ParseError({0x76, 0x00, 0x10}).empty());  // report size 4096
  std::vector<uint8_t> deep;
  for (int i = 0; i < 100; ++i) deep.insert(deep.end(), {0xa1, 0x00});
  EXPECT_NE(ParseError(deep).find("nested"), std::string::npos);
}

TEST(HidDescriptor, UsageRangesExpandInOrder) {
  const HidDescriptor d = ParseOk({0x05, 0x09, 0x09, 0x07, 0x19, 0x01, 0x29, 0x03, 0x15, 0x00, 0x25,
                                   0x01, 0x75, 0x01, 0x95, 0x04, 0x81, 0x02});
  ASSERT_EQ(d.fields.size(), 1u);
  const std::vector<uint32_t> expected = {MakeUsage(9, 7), MakeUsage(9, 1), MakeUsage(9, 2),
                                          MakeUsage(9, 3)};
  EXPECT_EQ(d.fields[0].usages, expected);
}

}  // namespace
}  // namespace posecast::input
