// Sony DualShock 4 (054c:05c4, 054c:09cc) and DualSense (054c:0ce6) full Bluetooth reports.
// Over Bluetooth the pads send a 10-byte "simple" report 0x01 until the host reads their
// calibration, then full reports their descriptor declares only as vendor bytes: DS4 0x11
// (flags, one more byte, then the USB report 0x01 body: USB byte k at k + 2) and DualSense 0x31
// (a sequence byte, then the USB body: USB byte k at k + 1), CRC32 at the end (not checked).
// This decoder rebuilds the simple report 0x01 from the full one and decodes it with the
// device's own descriptor, so both give the same usages (x, y, z, rz, rx, ry, hat_switch,
// buttons 1-14) and the same pad mapping. Everything else goes to the descriptor decoder.
#pragma once

#include <memory>

#include "server/input/hid_report_decoder.h"

namespace posecast::input {

bool IsSonyPad(uint16_t vendor_id, uint16_t product_id);

class SonyBluetoothDecoder final : public ReportDecoder {
 public:
  SonyBluetoothDecoder(std::unique_ptr<HidReportDecoder> descriptor_decoder, bool dualsense)
      : inner_(std::move(descriptor_decoder)), dualsense_(dualsense) {}
  std::string_view protocol() const override { return "hid"; }
  void Reserve(DecodedReport& out) const override { inner_->Reserve(out); }
  DecodeStatus Decode(std::span<const uint8_t> report, DecodedReport& out) const override;

 private:
  std::unique_ptr<HidReportDecoder> inner_;
  bool dualsense_;
};

}  // namespace posecast::input
