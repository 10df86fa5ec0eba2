// Full Bluetooth reports of Sony pads (sony_bt_decoder.h): DS4 0x11 and DualSense 0x31 decode to
// the same usages as the simple report 0x01 with the same stick, trigger, hat and button bytes,
// using the pads' real Bluetooth descriptors from ../shared/hid; short ones are refused.
#include <gtest/gtest.h>

#include <vector>

#include "server/input/device_source.h"
#include "test_files.h"

namespace posecast::input {
namespace {

std::unique_ptr<ReportDecoder> Decoder(const char* descriptor_file, uint16_t product) {
  DeviceInfo device;
  device.vendor_id = 0x054c;
  device.product_id = product;
  device.bus = DeviceBus::kBluetooth;
  std::string error;
  auto decoder = MakeDecoder(device, testing::LoadDescriptor(descriptor_file), error);
  EXPECT_NE(decoder, nullptr) << error;
  return decoder;
}

struct Decoded {
  DecodeStatus status;
  uint8_t id;
  std::vector<std::pair<std::string, int64_t>> usages;
  std::vector<uint32_t> buttons;
  int hat;
};

Decoded Decode(const ReportDecoder& d, const std::vector<uint8_t>& bytes) {
  DecodedReport r;
  d.Reserve(r);
  Decoded out{
      d.Decode(bytes, r), r.report_id, {}, r.buttons, r.hats.empty() ? -2 : r.hats[0].direction};
  for (const UsageValue& u : r.usages) out.usages.emplace_back(std::string(u.name), u.raw);
  return out;
}

int64_t Usage(const Decoded& d, const std::string& name) {
  for (const auto& [n, v] : d.usages) {
    if (n == name) return v;
  }
  return -999;
}

TEST(SonyBluetooth, DualShock4FullReportDecodesLikeTheSimpleOne) {
  POSECAST_REQUIRE_SHARED("hid");
  auto d = Decoder("dualshock4_bt.desc.hex", 0x05c4);
  ASSERT_NE(d, nullptr);
  // LX 0x10, LY 0xf0, RX 0x80, RY 0x7f, hat 2 (right) + Cross, L1, PS, L2 0x40, R2 0xff.
  const std::vector<uint8_t> simple = {0x01, 0x10, 0xf0, 0x80, 0x7f, 0x22, 0x01, 0x01, 0x40, 0xff};
  std::vector<uint8_t> full(78, 0);
  full[0] = 0x11;
  full[1] = 0xc0;
  for (size_t k = 1; k < simple.size(); ++k) full[k + 2] = simple[k];
  const Decoded a = Decode(*d, simple), b = Decode(*d, full);
  ASSERT_EQ(a.status, DecodeStatus::kOk);
  ASSERT_EQ(b.status, DecodeStatus::kOk);
  EXPECT_EQ(b.id, 0x11);
  EXPECT_EQ(a.usages, b.usages);
  EXPECT_EQ(a.buttons, b.buttons);
  EXPECT_EQ(Usage(b, "x"), 0x10);
  EXPECT_EQ(Usage(b, "y"), 0xf0);
  EXPECT_EQ(Usage(b, "rx"), 0x40);
  EXPECT_EQ(Usage(b, "ry"), 0xff);
  EXPECT_EQ(b.hat, 2);
  EXPECT_EQ(b.buttons, (std::vector<uint32_t>{2, 5, 13}));
  std::vector<uint8_t> short_report(full.begin(), full.begin() + 10);
  EXPECT_EQ(Decode(*d, short_report).status, DecodeStatus::kError);
}

TEST(SonyBluetooth, DualSenseFullReportDecodesLikeTheSimpleOne) {
  POSECAST_REQUIRE_SHARED("hid");
  auto d = Decoder("dualsense_bt.desc.hex", 0x0ce6);
  ASSERT_NE(d, nullptr);
  const std::vector<uint8_t> simple = {0x01, 0x7d, 0x7e, 0x83, 0x82, 0x86, 0x02, 0x00, 0x20, 0x30};
  // USB body: 1-4 sticks, 5 L2, 6 R2, 7 sequence, 8 hat + face, 9 shoulders, 10 PS.
  std::vector<uint8_t> full(78, 0);
  full[0] = 0x31;
  full[1] = 0x5a;  // sequence / tag
  const uint8_t usb[11] = {0, 0x7d, 0x7e, 0x83, 0x82, 0x20, 0x30, 0x99, 0x86, 0x02, 0x00};
  for (size_t k = 1; k < 11; ++k) full[k + 1] = usb[k];
  const Decoded a = Decode(*d, simple), b = Decode(*d, full);
  ASSERT_EQ(a.status, DecodeStatus::kOk);
  ASSERT_EQ(b.status, DecodeStatus::kOk);
  EXPECT_EQ(b.id, 0x31);
  EXPECT_EQ(a.usages, b.usages);
  EXPECT_EQ(a.buttons, b.buttons);
  EXPECT_EQ(b.hat, 6);  // left
  EXPECT_EQ(Usage(b, "x"), 0x7d);
  EXPECT_EQ(Usage(b, "rx"), 0x20);
  EXPECT_EQ(Usage(b, "ry"), 0x30);
  EXPECT_FALSE(b.buttons.empty());
  // The fixture's real simple report still decodes as before.
  const Decoded fixture = Decode(*d, {0x01, 0x7d, 0x7e, 0x83, 0x82, 0x08, 0x00, 0x00, 0x00, 0x00});
  EXPECT_EQ(fixture.status, DecodeStatus::kOk);
  EXPECT_EQ(fixture.hat, -1);
}

}  // namespace
}  // namespace posecast::input
