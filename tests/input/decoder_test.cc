// Decoding real reports with their own descriptors: every "# expect:" line in ../shared/hid,
// the idle DS4 clone reports, hats' null states, and bad reports (truncated, unknown IDs).
#include <gtest/gtest.h>

#include <cctype>
#include <charconv>
#include <sstream>

#include "server/input/hid_report_decoder.h"
#include "server/input/hid_usages.h"
#include "tests/input/test_files.h"

namespace posecast::input {
namespace {

using testing::HidFiles;
using testing::LoadRecording;
using testing::ParseShared;

std::unique_ptr<HidReportDecoder> DecoderFor(const std::vector<uint8_t>& descriptor) {
  HidDescriptor d;
  std::string error;
  EXPECT_TRUE(ParseHidDescriptor(descriptor, d, error)) << error;
  auto decoder = HidReportDecoder::Create(d, error);
  EXPECT_NE(decoder, nullptr) << error;
  return decoder;
}

const UsageValue* FindUsage(const DecodedReport& r, uint32_t usage) {
  for (const UsageValue& u : r.usages) {
    if (u.usage == usage) return &u;
  }
  return nullptr;
}

// Resolves an expect-line name ("X", "Hat_switch", "Brake", "Consumer:0xb2") to a usage without
// going through UsageName, so the check does not assume the naming it tests.
uint32_t ExpectUsage(const std::string& name) {
  static const std::pair<const char*, uint32_t> kNames[] = {
      {"x", MakeUsage(1, 0x30)},           {"y", MakeUsage(1, 0x31)},
      {"z", MakeUsage(1, 0x32)},           {"rx", MakeUsage(1, 0x33)},
      {"ry", MakeUsage(1, 0x34)},          {"rz", MakeUsage(1, 0x35)},
      {"hat_switch", MakeUsage(1, 0x39)},  {"brake", MakeUsage(2, 0xc5)},
      {"accelerator", MakeUsage(2, 0xc4)},
  };
  std::string lower;
  for (const char c : name) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const auto& [n, u] : kNames) {
    if (lower == n) return u;
  }
  if (lower.starts_with("consumer:0x")) {
    return MakeUsage(0x0c, static_cast<uint16_t>(std::stoul(lower.substr(11), nullptr, 16)));
  }
  ADD_FAILURE() << "expect name not understood: " << name;
  return 0;
}

void CheckExpect(const std::string& file, const RecordedReport& report,
                 const HidReportDecoder& decoder) {
  DecodedReport out;
  ASSERT_EQ(decoder.Decode(report.bytes, out), DecodeStatus::kOk)
      << file << " line " << report.line << ": " << out.message();
  std::istringstream tokens(*report.expect);
  std::string token;
  int checked = 0;
  while (tokens >> token) {
    const size_t eq = token.find('=');
    ASSERT_NE(eq, std::string::npos) << token;
    const std::string key = token.substr(0, eq);
    std::string value = token.substr(eq + 1);
    SCOPED_TRACE(file + " line " + std::to_string(report.line) + " " + token);
    if (key == "id") {
      EXPECT_EQ(out.report_id, std::stoi(value));
    } else if (key == "buttons") {
      std::vector<uint32_t> expected;
      std::string inner = value.substr(1, value.size() - 2);
      std::replace(inner.begin(), inner.end(), ',', ' ');
      std::istringstream numbers(inner);
      for (uint32_t n; numbers >> n;) expected.push_back(n);
      EXPECT_EQ(out.buttons, expected);
    } else {
      const bool null_state = value.ends_with("(null)");
      if (null_state) value = value.substr(0, value.size() - 6);
      const uint32_t usage = ExpectUsage(key);
      const UsageValue* u = FindUsage(out, usage);
      ASSERT_NE(u, nullptr);
      EXPECT_EQ(u->raw, std::stoll(value));
      if (IsHatUsage(usage)) {
        ASSERT_FALSE(out.hats.empty());
        if (null_state) {
          EXPECT_EQ(out.hats[0].direction, -1);
        } else {
          EXPECT_GE(out.hats[0].direction, 0);
        }
      }
    }
    ++checked;
  }
  EXPECT_GE(checked, 2);
}

TEST(HidDecoder, EveryExpectLineInSharedHolds) {
  POSECAST_REQUIRE_SHARED("hid");
  int expects = 0;
  for (const auto& path : HidFiles(".hidrecord")) {
    const std::string file = path.filename().string();
    const HidRecording recording = LoadRecording(file);
    auto decoder = DecoderFor(recording.descriptor);
    ASSERT_NE(decoder, nullptr);
    for (const RecordedReport& report : recording.reports) {
      if (!report.expect) continue;
      CheckExpect(file, report, *decoder);
      ++expects;
    }
  }
  EXPECT_EQ(expects, 2 + 44 + 6);  // dualsense usb+bt, pdp remote, xbox series
}

TEST(HidDecoder, PdpHatDirectionsAndLabels) {
  POSECAST_REQUIRE_SHARED("hid");
  const HidRecording recording = LoadRecording("pdp_ps4_media_remote_bt.hidrecord");
  auto decoder = DecoderFor(recording.descriptor);
  DecodedReport out;
  decoder->Reserve(out);
  // Labelled presses from the mail (NOTES.md 3.1): arrows are hat 0/6/2/4, release is null.
  const std::pair<const char*, int> arrows[] = {{"UP ARROW button", 0},
                                                {"LEFT ARROW button", 6},
                                                {"RIGHT ARROW button", 2},
                                                {"DOWN ARROW button", 4}};
  for (const auto& [label, direction] : arrows) {
    bool found = false;
    for (size_t i = 0; i + 1 < recording.reports.size(); ++i) {
      if (recording.reports[i].label != label) continue;
      found = true;
      ASSERT_EQ(decoder->Decode(recording.reports[i].bytes, out), DecodeStatus::kOk);
      ASSERT_EQ(out.hats.size(), 1u);
      EXPECT_EQ(out.hats[0].name, "hat_switch");
      EXPECT_EQ(out.hats[0].direction, direction) << label;
      ASSERT_EQ(decoder->Decode(recording.reports[i + 1].bytes, out), DecodeStatus::kOk);
      EXPECT_EQ(out.hats[0].direction, -1) << label << " release";
    }
    EXPECT_TRUE(found) << label;
  }
}

TEST(HidDecoder, DualShock4CloneReportsAreIdle) {
  POSECAST_REQUIRE_SHARED("hid");
  auto decoder = DecoderFor(testing::LoadDescriptor("dualshock4_usb.desc.hex"));
  const HidRecording events = LoadRecording("dualshock4_clone_usb.events");
  ASSERT_EQ(events.reports.size(), 24u);
  DecodedReport out;
  for (const RecordedReport& r : events.reports) {
    ASSERT_EQ(decoder->Decode(r.bytes, out), DecodeStatus::kOk) << out.message();
    EXPECT_EQ(out.report_id, 1);
    for (const uint16_t id : {0x30, 0x31, 0x32, 0x35}) {
      ASSERT_NE(FindUsage(out, MakeUsage(1, id)), nullptr);
      EXPECT_EQ(FindUsage(out, MakeUsage(1, id))->raw, 128);
    }
    EXPECT_EQ(FindUsage(out, MakeUsage(1, 0x33))->raw, 0);
    EXPECT_EQ(FindUsage(out, MakeUsage(1, 0x34))->raw, 0);
    ASSERT_EQ(out.hats.size(), 1u);
    EXPECT_EQ(out.hats[0].direction, -1);
    EXPECT_TRUE(out.buttons.empty());
  }
  // First report's vendor bytes (usage 0xff00:0x21 elements = report bytes 10..63): sensor
  // timestamp le16 = 3110 and accel y = 8040 per NOTES.md.
  ASSERT_EQ(decoder->Decode(events.reports[0].bytes, out), DecodeStatus::kOk);
  std::vector<int64_t> vendor;
  for (const UsageValue& u : out.usages) {
    if (u.usage == MakeUsage(0xff00, 0x21)) vendor.push_back(u.raw);
  }
  ASSERT_EQ(vendor.size(), 54u);
  EXPECT_EQ(vendor[0] | (vendor[1] << 8), 3110);
  EXPECT_EQ(static_cast<int16_t>(vendor[11] | (vendor[12] << 8)), 8040);
  // Names: repeated usage gets _2, _3 ...
  EXPECT_EQ(out.usages.back().name, "usage_ff00_0021_54");
}

TEST(HidDecoder, NormalisesAroundTheMiddleOfTheLogicalRange) {
  EXPECT_DOUBLE_EQ(NormaliseAxis(0, 0, 255), -1.0);
  EXPECT_DOUBLE_EQ(NormaliseAxis(255, 0, 255), 1.0);
  EXPECT_NEAR(NormaliseAxis(128, 0, 255), 1.0 / 255.0, 1e-12);
  EXPECT_DOUBLE_EQ(NormaliseAxis(0, -100, 100), 0.0);
  EXPECT_DOUBLE_EQ(NormaliseAxis(500, -100, 100), 1.0);  // clamped
  EXPECT_DOUBLE_EQ(NormaliseAxis(3, 5, 5), 0.0);         // degenerate range
}

TEST(HidDecoder, HatNullStatesOfRealDevices) {
  EXPECT_EQ(HatDirection(8, 0, 7), -1);      // Sony, PDP, Logitech
  EXPECT_EQ(HatDirection(0, 1, 8), -1);      // Xbox BT, logical 1..8
  EXPECT_EQ(HatDirection(1, 1, 8), 0);       // Xbox up
  EXPECT_EQ(HatDirection(8, 1, 8), 7);       // Xbox up-left
  EXPECT_EQ(HatDirection(15, 0, 7), -1);     // LeafLabs
  EXPECT_EQ(HatDirection(240, 0, 239), -1);  // Raptor
  EXPECT_EQ(HatDirection(90, 0, 239), 3);    // Raptor 135 degrees (30 units per position)
  EXPECT_EQ(HatDirection(2, 0, 3), 4);       // four-position hat: down
}

TEST(HidDecoder, XboxSeriesHatZeroIsNull) {
  POSECAST_REQUIRE_SHARED("hid");
  const HidRecording recording = LoadRecording("xbox_series_bt_0b13.hidrecord");
  auto decoder = DecoderFor(recording.descriptor);
  std::vector<uint8_t> report = recording.reports[0].bytes;
  DecodedReport out;
  ASSERT_EQ(decoder->Decode(report, out), DecodeStatus::kOk);
  ASSERT_EQ(out.hats.size(), 1u);
  EXPECT_EQ(out.hats[0].direction, -1);
  report[13] = 0x03;  // synthetic: logical 3 = right (90 degrees)
  ASSERT_EQ(decoder->Decode(report, out), DecodeStatus::kOk);
  EXPECT_EQ(out.hats[0].direction, 2);
  // Triggers: Simulation Brake / Accelerator, 10 bit; synthetic full press of the brake.
  report[9] = 0xff;
  report[10] = 0x03;
  ASSERT_EQ(decoder->Decode(report, out), DecodeStatus::kOk);
  bool brake = false;
  for (const AxisValue& a : out.axes) {
    if (a.name == "brake") {
      brake = true;
      EXPECT_DOUBLE_EQ(a.value, 1.0);
    }
  }
  EXPECT_TRUE(brake);
}

TEST(HidDecoder, TruncatedEmptyAndUnknownReportsAreErrors) {
  POSECAST_REQUIRE_SHARED("hid");
  const HidRecording recording = LoadRecording("dualsense_usb.hidrecord");
  auto decoder = DecoderFor(recording.descriptor);
  DecodedReport out;
  std::vector<uint8_t> report = recording.reports[0].bytes;
  EXPECT_EQ(decoder->Decode(std::span(report).first(10), out), DecodeStatus::kError);
  EXPECT_NE(out.message().find("truncated report 0x01: 10 of 64"), std::string_view::npos);
  EXPECT_TRUE(out.usages.empty());
  EXPECT_EQ(decoder->Decode({}, out), DecodeStatus::kError);
  report[0] = 0x07;
  EXPECT_EQ(decoder->Decode(report, out), DecodeStatus::kError);
  EXPECT_NE(out.message().find("unknown input report id 0x07"), std::string_view::npos);
  report[0] = 0x02;  // an output-only report ID
  EXPECT_EQ(decoder->Decode(report, out), DecodeStatus::kError);
  // Longer than declared: accepted, extra bytes ignored.
  report = recording.reports[0].bytes;
  report.push_back(0xff);
  EXPECT_EQ(decoder->Decode(report, out), DecodeStatus::kOk);
}

TEST(HidDecoder, SignedFieldsStraddlingBytes) {
  // Synthetic: 4 bit padding, then X as a signed 10-bit field (bits 4..13), Y 10-bit unsigned.
  const std::vector<uint8_t> descriptor = {
      0x05, 0x01, 0x09, 0x04, 0xa1, 0x01, 0x75, 0x04, 0x95, 0x01, 0x81, 0x03, 0x09,
      0x30, 0x16, 0x00, 0xfe, 0x26, 0xff, 0x01, 0x75, 0x0a, 0x81, 0x02, 0x09, 0x31,
      0x15, 0x00, 0x26, 0xff, 0x03, 0x81, 0x02, 0x75, 0x06, 0x81, 0x03, 0xc0};
  auto decoder = DecoderFor(descriptor);
  ASSERT_NE(decoder, nullptr);
  EXPECT_FALSE(decoder->uses_report_ids());
  ASSERT_EQ(decoder->reports()[0].wire_bytes, 4u);
  // x = -3 (0x3fd), y = 700 (0x2bc): bits laid out LSB first after 4 padding bits.
  const uint32_t word = (0x3fdu << 4) | (700u << 14);
  const std::vector<uint8_t> report = {static_cast<uint8_t>(word), static_cast<uint8_t>(word >> 8),
                                       static_cast<uint8_t>(word >> 16),
                                       static_cast<uint8_t>(word >> 24)};
  DecodedReport out;
  ASSERT_EQ(decoder->Decode(report, out), DecodeStatus::kOk);
  ASSERT_EQ(out.usages.size(), 2u);
  EXPECT_EQ(out.usages[0].name, "x");
  EXPECT_EQ(out.usages[0].raw, -3);
  EXPECT_EQ(out.usages[1].raw, 700);
  EXPECT_EQ(out.report_id, 0);
  EXPECT_NEAR(out.axes[0].value, -5.0 / 1023.0, 1e-12);  // 2 * (-3 + 512) / 1023 - 1
}

TEST(HidDecoder, ArrayFieldsSelectUsages) {
  // Synthetic: a 2-slot button array (usages 1..8, 0 = none) and a consumer array.
  const std::vector<uint8_t> descriptor = {0x05, 0x09, 0x19, 0x01, 0x29, 0x08, 0x15, 0x01, 0x25,
                                           0x08, 0x75, 0x04, 0x95, 0x02, 0x81, 0x00, 0x05, 0x0c,
                                           0x0a, 0x23, 0x02, 0x0a, 0x24, 0x02, 0x15, 0x00, 0x25,
                                           0x01, 0x75, 0x08, 0x95, 0x01, 0x81, 0x00};
  auto decoder = DecoderFor(descriptor);
  DecodedReport out;
  decoder->Reserve(out);
  ASSERT_EQ(decoder->Decode(std::vector<uint8_t>{0x03 | (0x07 << 4), 0x01}, out),
            DecodeStatus::kOk);
  EXPECT_EQ(out.buttons, (std::vector<uint32_t>{3, 7}));
  ASSERT_EQ(out.usages.size(), 1u);
  EXPECT_EQ(out.usages[0].name, "ac_back");
  ASSERT_EQ(decoder->Decode(std::vector<uint8_t>{0x00, 0x05}, out), DecodeStatus::kOk);
  EXPECT_TRUE(out.buttons.empty());  // 0 and 5 are outside the logical range: nothing pressed
  EXPECT_TRUE(out.usages.empty());
}

TEST(HidDecoder, NamesFollowTheUsageTables) {
  EXPECT_EQ(UsageName(MakeUsage(1, 0x30)), "x");
  EXPECT_EQ(UsageName(MakeUsage(1, 0x36)), "slider");
  EXPECT_EQ(UsageName(MakeUsage(1, 0x39)), "hat_switch");
  EXPECT_EQ(UsageName(MakeUsage(2, 0xc4)), "accelerator");
  EXPECT_EQ(UsageName(MakeUsage(0x0c, 0xb2)), "record");
  EXPECT_EQ(UsageName(MakeUsage(0xff00, 0x21)), "usage_ff00_0021");
}

TEST(HidDecoder, EveryDescriptorBuildsADecoderThatSurvivesRandomReports) {
  POSECAST_REQUIRE_SHARED("hid");
  uint32_t seed = 12345;
  for (const auto& path : HidFiles(".desc.hex")) {
    auto decoder = DecoderFor(testing::LoadDescriptor(path.filename().string()));
    ASSERT_NE(decoder, nullptr) << path;
    DecodedReport out;
    decoder->Reserve(out);
    for (const auto& report : decoder->reports()) {
      for (uint32_t length = 0; length <= report.wire_bytes + 1; ++length) {
        std::vector<uint8_t> bytes(length);
        for (auto& b : bytes) b = static_cast<uint8_t>((seed = seed * 1103515245u + 12345u) >> 16);
        if (!bytes.empty() && decoder->uses_report_ids()) bytes[0] = report.id;
        const DecodeStatus status = decoder->Decode(bytes, out);
        EXPECT_EQ(status == DecodeStatus::kOk, length >= report.wire_bytes) << path;
        for (const AxisValue& a : out.axes) {
          EXPECT_GE(a.value, -1.0);
          EXPECT_LE(a.value, 1.0);
        }
      }
    }
  }
}

}  // namespace
}  // namespace posecast::input

namespace posecast::input {
namespace {

// The reading thread decodes into buffers sized once by Reserve(): no decode may grow them.
TEST(HidDecoder, DecodeNeverReallocatesAfterReserve) {
  POSECAST_REQUIRE_SHARED("hid");
  for (const auto& path : testing::HidFiles(".hidrecord")) {
    const HidRecording recording = testing::LoadRecording(path.filename().string());
    auto decoder = DecoderFor(recording.descriptor);
    DecodedReport out;
    decoder->Reserve(out);
    const auto* usages = out.usages.data();
    const auto* axes = out.axes.data();
    const auto* buttons = out.buttons.data();
    for (const RecordedReport& r : recording.reports) {
      ASSERT_EQ(decoder->Decode(r.bytes, out), DecodeStatus::kOk);
      EXPECT_EQ(out.usages.data(), usages) << path;
      EXPECT_EQ(out.axes.data(), axes) << path;
      EXPECT_EQ(out.buttons.data(), buttons) << path;
    }
  }
}

}  // namespace
}  // namespace posecast::input
