// Devices behind a small source interface: a source enumerates what is plugged in and opens a
// connection; the connection is only ever used by that device's reading thread. Backends:
// hidapi (hidraw; descriptor from sysfs), libusb (Xbox 360 wired, Xbox One GIP), and a fake
// source for tests whose devices can appear, vanish and return.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "server/input/protocol_decoders.h"
#include "server/input/report_decoder.h"

namespace posecast::input {

enum class DeviceProtocol : uint8_t { kHid, kXbox360, kXboxOneGip };
enum class DeviceBus : uint8_t { kUnknown, kUsb, kBluetooth };

std::string_view ProtocolName(DeviceProtocol protocol);
std::string_view BusName(DeviceBus bus);

struct DeviceInfo {
  std::string path;  // unique per plugged device: "/dev/hidraw3", "usb:3-1.2:0", "fake:1"
  uint16_t vendor_id = 0;
  uint16_t product_id = 0;
  std::string serial;
  std::string manufacturer;
  std::string product;
  DeviceBus bus = DeviceBus::kUnknown;
  DeviceProtocol protocol = DeviceProtocol::kHid;
  std::string backend;  // "hidraw", "libusb", "fake"
};

// Which device a slot wants: everything empty = the first game controller found.
struct DeviceSelector {
  std::optional<uint16_t> vendor_id, product_id;
  std::string serial;
  std::string path;

  // "054c:05c4", "054c:05c4:SERIAL", "serial=ABC", "path=/dev/hidraw3", "/dev/hidraw3", "" (any).
  static bool Parse(std::string_view text, DeviceSelector& out, std::string& error);
  bool Matches(const DeviceInfo& device) const;
  std::string ToString() const;
};

class DeviceConnection {
 public:
  virtual ~DeviceConnection() = default;
  // Blocks at most `timeout_ms`. Returns the number of bytes read (> 0), 0 on timeout, -1 when
  // the device is gone or failed (the connection is then dead).
  virtual int Read(std::span<uint8_t> buffer, int timeout_ms) = 0;
  virtual bool Write(std::span<const uint8_t> packet) = 0;
  // The HID report descriptor (empty for non-HID protocols).
  virtual const std::vector<uint8_t>& descriptor() const = 0;
};

class DeviceSource {
 public:
  virtual ~DeviceSource() = default;
  virtual std::string_view name() const = 0;
  // Devices present now. Called from one thread (the hub's scanner) only.
  virtual std::vector<DeviceInfo> Enumerate() = 0;
  virtual std::unique_ptr<DeviceConnection> Open(const DeviceInfo& device, std::string& error) = 0;
};

// The decoder for a device: the Switch Pro (057e:2009) gets its own because its descriptor
// lies; Xbox protocols get theirs; everything else is decoded from its descriptor.
std::unique_ptr<ReportDecoder> MakeDecoder(const DeviceInfo& device,
                                           std::span<const uint8_t> descriptor, std::string& error);
// The handshake a device needs, or nullptr.
std::unique_ptr<ProtocolSession> MakeSession(const DeviceInfo& device);

bool IsSwitchPro(uint16_t vendor_id, uint16_t product_id);

// The real backends (may fail to initialise, e.g. libusb without /dev/bus/usb: error set).
std::unique_ptr<DeviceSource> MakeHidapiSource(std::string& error);
std::unique_ptr<DeviceSource> MakeLibusbSource(std::string& error);

}  // namespace posecast::input
