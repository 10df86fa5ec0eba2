// hidapi (hidraw backend) device source. hidapi 0.13.1 has no hid_get_report_descriptor, so the
// descriptor is read from sysfs: /sys/class/hidraw/hidrawN/device/report_descriptor.
#include <hidapi/hidapi.h>

#include <cwchar>
#include <mutex>

#include "server/input/device_source.h"
#include "server/input/recordings.h"

namespace posecast::input {
namespace {

std::string Utf8(const wchar_t* text) {
  std::string out;
  if (text == nullptr) return out;
  for (; *text != L'\0'; ++text) {
    const auto c = static_cast<uint32_t>(*text);
    if (c < 0x80) {
      out += static_cast<char>(c);
    } else if (c < 0x800) {
      out += static_cast<char>(0xc0 | (c >> 6));
      out += static_cast<char>(0x80 | (c & 0x3f));
    } else if (c < 0x10000) {
      out += static_cast<char>(0xe0 | (c >> 12));
      out += static_cast<char>(0x80 | ((c >> 6) & 0x3f));
      out += static_cast<char>(0x80 | (c & 0x3f));
    } else {
      out += static_cast<char>(0xf0 | (c >> 18));
      out += static_cast<char>(0x80 | ((c >> 12) & 0x3f));
      out += static_cast<char>(0x80 | ((c >> 6) & 0x3f));
      out += static_cast<char>(0x80 | (c & 0x3f));
    }
  }
  return out;
}

std::mutex g_init_mutex;
int g_init_count = 0;

class HidapiConnection final : public DeviceConnection {
 public:
  HidapiConnection(hid_device* device, std::vector<uint8_t> descriptor)
      : device_(device), descriptor_(std::move(descriptor)) {}
  ~HidapiConnection() override { hid_close(device_); }

  int Read(std::span<uint8_t> buffer, int timeout_ms) override {
    const int n = hid_read_timeout(device_, buffer.data(), buffer.size(), timeout_ms);
    return n < 0 ? -1 : n;
  }
  bool Write(std::span<const uint8_t> packet) override {
    return hid_write(device_, packet.data(), packet.size()) == static_cast<int>(packet.size());
  }
  const std::vector<uint8_t>& descriptor() const override { return descriptor_; }

 private:
  hid_device* device_;
  std::vector<uint8_t> descriptor_;
};

class HidapiSource final : public DeviceSource {
 public:
  ~HidapiSource() override {
    std::lock_guard lock(g_init_mutex);
    if (--g_init_count == 0) hid_exit();
  }
  std::string_view name() const override { return "hidraw"; }

  std::vector<DeviceInfo> Enumerate() override {
    std::vector<DeviceInfo> devices;
    hid_device_info* list = hid_enumerate(0, 0);
    for (const hid_device_info* d = list; d != nullptr; d = d->next) {
      const bool controller =
          d->usage_page == 0x01 && (d->usage == 0x04 || d->usage == 0x05 || d->usage == 0x08);
      if (!controller && !IsSwitchPro(d->vendor_id, d->product_id)) continue;
      DeviceInfo info;
      info.path = d->path != nullptr ? d->path : "";
      info.vendor_id = d->vendor_id;
      info.product_id = d->product_id;
      info.serial = Utf8(d->serial_number);
      info.manufacturer = Utf8(d->manufacturer_string);
      info.product = Utf8(d->product_string);
      info.bus = d->bus_type == HID_API_BUS_USB         ? DeviceBus::kUsb
                 : d->bus_type == HID_API_BUS_BLUETOOTH ? DeviceBus::kBluetooth
                                                        : DeviceBus::kUnknown;
      info.protocol = DeviceProtocol::kHid;
      info.backend = "hidraw";
      devices.push_back(std::move(info));
    }
    hid_free_enumeration(list);
    return devices;
  }

  std::unique_ptr<DeviceConnection> Open(const DeviceInfo& device, std::string& error) override {
    std::vector<uint8_t> descriptor;
    const size_t slash = device.path.rfind('/');
    const std::string node = device.path.substr(slash == std::string::npos ? 0 : slash + 1);
    const std::string sysfs = "/sys/class/hidraw/" + node + "/device/report_descriptor";
    if (!LoadDescriptorFile(sysfs, descriptor, error)) return nullptr;
    hid_device* handle = hid_open_path(device.path.c_str());
    if (handle == nullptr) {
      error = "hid_open_path(" + device.path + ") failed: " + Utf8(hid_error(nullptr));
      return nullptr;
    }
    return std::make_unique<HidapiConnection>(handle, std::move(descriptor));
  }
};

}  // namespace

std::unique_ptr<DeviceSource> MakeHidapiSource(std::string& error) {
  std::lock_guard lock(g_init_mutex);
  if (g_init_count == 0 && hid_init() != 0) {
    error = "hid_init failed: " + Utf8(hid_error(nullptr));
    return nullptr;
  }
  ++g_init_count;
  return std::make_unique<HidapiSource>();
}

}  // namespace posecast::input
