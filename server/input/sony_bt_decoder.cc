#include "server/input/sony_bt_decoder.h"

#include <array>

namespace posecast::input {

bool IsSonyPad(uint16_t vendor_id, uint16_t product_id) {
  return vendor_id == 0x054c &&
         (product_id == 0x05c4 || product_id == 0x09cc || product_id == 0x0ce6);
}

DecodeStatus SonyBluetoothDecoder::Decode(std::span<const uint8_t> report,
                                          DecodedReport& out) const {
  const uint8_t id = report.empty() ? 0 : report[0];
  const bool full = dualsense_ ? id == 0x31 : id == 0x11;
  if (!full) return inner_->Decode(report, out);
  // USB body byte k is at k + shift; the simple report needs USB bytes 1..10 (DualSense) or
  // 1..9 (DualShock 4).
  const size_t shift = dualsense_ ? 1 : 2;
  const size_t last = dualsense_ ? 10 : 9;
  if (report.size() < last + shift + 1) {
    out.Clear();
    return out.Fail("report 0x%02x: %zu bytes, a full Bluetooth report needs at least %zu", id,
                    report.size(), last + shift + 1);
  }
  auto usb = [&](size_t k) { return report[k + shift]; };
  std::array<uint8_t, 10> simple{};
  simple[0] = 0x01;
  if (dualsense_) {
    // USB: 1-4 sticks, 5 L2, 6 R2, 7 sequence, 8 hat + face, 9 shoulders/options, 10 PS/pad/mute.
    // Simple: 1-4 sticks, 5 hat + face, 6 shoulders, 7 PS/pad (+counter), 8 L2, 9 R2.
    for (size_t k = 1; k <= 4; ++k) simple[k] = usb(k);
    simple[5] = usb(8);
    simple[6] = usb(9);
    simple[7] = usb(10);
    simple[8] = usb(5);
    simple[9] = usb(6);
  } else {
    for (size_t k = 1; k <= 9; ++k) simple[k] = usb(k);  // the USB body starts like the simple one
  }
  const DecodeStatus status = inner_->Decode(simple, out);
  if (status == DecodeStatus::kOk) out.report_id = id;
  return status;
}

}  // namespace posecast::input
