// The decoded form of one input report, shared by every device decoder (generic HID, Switch
// Pro, Xbox 360 wired, Xbox One GIP), and the decoder interface. DecodedReport's vectors are
// sized once by ReportDecoder::Reserve(); Decode() then only clears and refills them, so the
// reading thread does not allocate per report. Names are views into the decoder, valid while
// it lives.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace posecast::input {

struct UsageValue {
  std::string_view name;  // unique within the report: "x", "hat_switch", "usage_ff00_0021_2"
  uint32_t usage = 0;     // page << 16 | id (0 for protocol fields without a HID usage)
  int64_t raw = 0;        // logical value as sent
};

struct AxisValue {
  std::string_view name;
  uint32_t usage = 0;
  double value = 0.0;  // -1..1, 0 = middle of the logical range
};

struct HatValue {
  std::string_view name;
  int direction = -1;  // 0 = up, clockwise to 7; -1 = null state (outside the logical range)
};

enum class DecodeStatus : uint8_t {
  kOk,        // an input report, decoded
  kNotInput,  // a valid protocol message that carries no input (status, handshake reply)
  kError,     // undecodable: see DecodedReport::error()
};

struct DecodedReport {
  uint8_t report_id = 0;  // 0 for devices without report IDs; the message type for protocols
  std::vector<UsageValue> usages;
  std::vector<AxisValue> axes;
  std::vector<HatValue> hats;
  std::vector<uint32_t> buttons;  // pressed button numbers, ascending
  // Button numbers this report carries (pressed or not): first..last, 0..0 = none. A report
  // without buttons must not release buttons another report reported.
  uint32_t button_first = 0;
  uint32_t button_last = 0;

  void Clear();
  // printf-style message into a fixed buffer (no allocation); returns kError.
  DecodeStatus Fail(const char* format, ...) __attribute__((format(printf, 2, 3)));
  DecodeStatus NotInput(const char* format, ...) __attribute__((format(printf, 2, 3)));
  std::string_view message() const { return std::string_view(message_.data()); }
  // Sorted insert without duplicates.
  void PressButton(uint32_t number);

 private:
  std::array<char, 192> message_{};
};

class ReportDecoder {
 public:
  virtual ~ReportDecoder() = default;
  // "hid", "switch_pro", "xbox360", "xbox_one_gip"
  virtual std::string_view protocol() const = 0;
  // Gives `out` enough capacity that Decode never allocates.
  virtual void Reserve(DecodedReport& out) const = 0;
  // `report` as read: hidraw bytes (report ID first when the descriptor uses IDs) or one USB
  // interrupt transfer. Never reads outside `report`.
  virtual DecodeStatus Decode(std::span<const uint8_t> report, DecodedReport& out) const = 0;
};

}  // namespace posecast::input
