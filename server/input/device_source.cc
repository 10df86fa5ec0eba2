#include "server/input/device_source.h"

#include <charconv>
#include <cstdio>

#include "server/input/hid_descriptor.h"
#include "server/input/hid_report_decoder.h"
#include "server/input/sony_bt_decoder.h"

namespace posecast::input {
namespace {

bool ParseHex16(std::string_view text, uint16_t& out) {
  if (text.empty() || text.size() > 4) return false;
  unsigned value = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value, 16);
  if (ec != std::errc() || ptr != text.data() + text.size()) return false;
  out = static_cast<uint16_t>(value);
  return true;
}

}  // namespace

std::string_view ProtocolName(DeviceProtocol protocol) {
  switch (protocol) {
    case DeviceProtocol::kHid:
      return "hid";
    case DeviceProtocol::kXbox360:
      return "xbox360";
    case DeviceProtocol::kXboxOneGip:
      return "xbox_one_gip";
  }
  return "?";
}

std::string_view BusName(DeviceBus bus) {
  switch (bus) {
    case DeviceBus::kUsb:
      return "usb";
    case DeviceBus::kBluetooth:
      return "bluetooth";
    case DeviceBus::kUnknown:
      break;
  }
  return "unknown";
}

bool DeviceSelector::Parse(std::string_view text, DeviceSelector& out, std::string& error) {
  out = DeviceSelector{};
  if (text.empty() || text == "any") return true;
  if (text.starts_with("serial=")) {
    out.serial = std::string(text.substr(7));
    return true;
  }
  if (text.starts_with("path=")) {
    out.path = std::string(text.substr(5));
    return true;
  }
  if (text.starts_with("/") || text.starts_with("usb:") || text.starts_with("fake:")) {
    out.path = std::string(text);
    return true;
  }
  const size_t colon = text.find(':');
  uint16_t vid = 0, pid = 0;
  if (colon != std::string_view::npos) {
    std::string_view rest = text.substr(colon + 1);
    const size_t second = rest.find(':');
    const std::string_view pid_text = rest.substr(0, second);
    if (ParseHex16(text.substr(0, colon), vid) && ParseHex16(pid_text, pid)) {
      out.vendor_id = vid;
      out.product_id = pid;
      if (second != std::string_view::npos) out.serial = std::string(rest.substr(second + 1));
      return true;
    }
  }
  error = "device selector '" + std::string(text) +
          "' is not VID:PID[:SERIAL] (hex), serial=S, path=P or a device path";
  return false;
}

bool DeviceSelector::Matches(const DeviceInfo& device) const {
  if (vendor_id && *vendor_id != device.vendor_id) return false;
  if (product_id && *product_id != device.product_id) return false;
  if (!serial.empty() && serial != device.serial) return false;
  if (!path.empty() && path != device.path) return false;
  return true;
}

std::string DeviceSelector::ToString() const {
  std::string text;
  if (vendor_id && product_id) {
    char buffer[16];
    std::snprintf(buffer, sizeof buffer, "%04x:%04x", *vendor_id, *product_id);
    text = buffer;
  }
  if (!serial.empty()) text += (text.empty() ? "serial=" : ":") + serial;
  if (!path.empty()) text += (text.empty() ? "" : " ") + path;
  return text.empty() ? "any" : text;
}

bool IsSwitchPro(uint16_t vendor_id, uint16_t product_id) {
  return vendor_id == 0x057e && product_id == 0x2009;
}

std::unique_ptr<ReportDecoder> MakeDecoder(const DeviceInfo& device,
                                           std::span<const uint8_t> descriptor,
                                           std::string& error) {
  switch (device.protocol) {
    case DeviceProtocol::kXbox360:
      return std::make_unique<Xbox360Decoder>();
    case DeviceProtocol::kXboxOneGip:
      return std::make_unique<XboxOneGipDecoder>();
    case DeviceProtocol::kHid:
      break;
  }
  std::unique_ptr<HidReportDecoder> hid;
  if (!descriptor.empty()) {
    HidDescriptor parsed;
    if (ParseHidDescriptor(descriptor, parsed, error)) {
      hid = HidReportDecoder::Create(parsed, error);
    }
  } else {
    error = "no report descriptor";
  }
  if (hid != nullptr && IsSonyPad(device.vendor_id, device.product_id)) {
    // Full Bluetooth reports (0x11 / 0x31) decode like the simple 0x01 (sony_bt_decoder.h).
    return std::make_unique<SonyBluetoothDecoder>(std::move(hid), device.product_id == 0x0ce6);
  }
  if (IsSwitchPro(device.vendor_id, device.product_id)) {
    error.clear();
    return std::make_unique<SwitchProDecoder>(std::move(hid));
  }
  return hid;
}

std::unique_ptr<ProtocolSession> MakeSession(const DeviceInfo& device) {
  switch (device.protocol) {
    case DeviceProtocol::kXbox360:
      return std::make_unique<Xbox360Session>();
    case DeviceProtocol::kXboxOneGip:
      return std::make_unique<XboxOneGipSession>(device.vendor_id, device.product_id);
    case DeviceProtocol::kHid:
      break;
  }
  // The USB handshake; over Bluetooth the pad streams without it.
  if (IsSwitchPro(device.vendor_id, device.product_id) && device.bus == DeviceBus::kUsb) {
    return std::make_unique<SwitchProUsbSession>();
  }
  return nullptr;
}

}  // namespace posecast::input
