// libusb device source for pads that are not HID class: Xbox 360 wired (interface class
// ff/5d/01) and Xbox One GIP (ff/47/d0). The kernel's xpad driver is detached while we hold the
// interface (libusb_set_auto_detach_kernel_driver) and re-attached on release.
#include <libusb-1.0/libusb.h>

#include <cstdio>

#include "server/input/device_source.h"

namespace posecast::input {
namespace {

struct Match {
  DeviceProtocol protocol;
  int interface_number;
  uint8_t endpoint_in;
  uint8_t endpoint_out;
};

bool FindInterface(libusb_device* device, Match& match) {
  libusb_config_descriptor* config = nullptr;
  if (libusb_get_active_config_descriptor(device, &config) != 0) return false;
  bool found = false;
  for (int i = 0; i < config->bNumInterfaces && !found; ++i) {
    const libusb_interface& interface = config->interface[i];
    for (int a = 0; a < interface.num_altsetting && !found; ++a) {
      const libusb_interface_descriptor& alt = interface.altsetting[a];
      if (alt.bInterfaceClass != 0xff) continue;
      if (alt.bInterfaceSubClass == 0x5d && alt.bInterfaceProtocol == 0x01) {
        match.protocol = DeviceProtocol::kXbox360;
      } else if (alt.bInterfaceSubClass == 0x47 && alt.bInterfaceProtocol == 0xd0) {
        match.protocol = DeviceProtocol::kXboxOneGip;
      } else {
        continue;
      }
      match.interface_number = alt.bInterfaceNumber;
      match.endpoint_in = match.endpoint_out = 0;
      for (int e = 0; e < alt.bNumEndpoints; ++e) {
        const libusb_endpoint_descriptor& ep = alt.endpoint[e];
        if ((ep.bmAttributes & 0x03) != LIBUSB_TRANSFER_TYPE_INTERRUPT) continue;
        if (ep.bEndpointAddress & LIBUSB_ENDPOINT_IN) {
          if (match.endpoint_in == 0) match.endpoint_in = ep.bEndpointAddress;
        } else if (match.endpoint_out == 0) {
          match.endpoint_out = ep.bEndpointAddress;
        }
      }
      found = match.endpoint_in != 0;
    }
  }
  libusb_free_config_descriptor(config);
  return found;
}

std::string DevicePath(libusb_device* device, int interface_number) {
  uint8_t ports[8];
  const int n = libusb_get_port_numbers(device, ports, sizeof ports);
  std::string path = "usb:" + std::to_string(libusb_get_bus_number(device)) + "-";
  for (int i = 0; i < n; ++i) {
    if (i > 0) path += '.';
    path += std::to_string(ports[i]);
  }
  return path + ":" + std::to_string(interface_number);
}

class LibusbConnection final : public DeviceConnection {
 public:
  LibusbConnection(libusb_device_handle* handle, Match match) : handle_(handle), match_(match) {}
  ~LibusbConnection() override {
    libusb_release_interface(handle_, match_.interface_number);
    libusb_close(handle_);
  }

  int Read(std::span<uint8_t> buffer, int timeout_ms) override {
    int transferred = 0;
    const int rc = libusb_interrupt_transfer(handle_, match_.endpoint_in, buffer.data(),
                                             static_cast<int>(buffer.size()), &transferred,
                                             static_cast<unsigned>(timeout_ms));
    if (rc == LIBUSB_ERROR_TIMEOUT) return transferred;
    if (rc == LIBUSB_ERROR_OVERFLOW || rc == LIBUSB_ERROR_INTERRUPTED) return 0;
    return rc == 0 ? transferred : -1;
  }
  bool Write(std::span<const uint8_t> packet) override {
    if (match_.endpoint_out == 0) return false;
    int transferred = 0;
    const int rc =
        libusb_interrupt_transfer(handle_, match_.endpoint_out, const_cast<uint8_t*>(packet.data()),
                                  static_cast<int>(packet.size()), &transferred, 500);
    return rc == 0 && transferred == static_cast<int>(packet.size());
  }
  const std::vector<uint8_t>& descriptor() const override { return empty_; }

 private:
  libusb_device_handle* handle_;
  Match match_;
  std::vector<uint8_t> empty_;
};

class LibusbSource final : public DeviceSource {
 public:
  explicit LibusbSource(libusb_context* context) : context_(context) {}
  ~LibusbSource() override { libusb_exit(context_); }
  std::string_view name() const override { return "libusb"; }

  std::vector<DeviceInfo> Enumerate() override {
    std::vector<DeviceInfo> devices;
    libusb_device** list = nullptr;
    const ssize_t n = libusb_get_device_list(context_, &list);
    for (ssize_t i = 0; i < n; ++i) {
      libusb_device_descriptor desc{};
      if (libusb_get_device_descriptor(list[i], &desc) != 0) continue;
      Match match{};
      if (!FindInterface(list[i], match)) continue;
      DeviceInfo info;
      info.path = DevicePath(list[i], match.interface_number);
      info.vendor_id = desc.idVendor;
      info.product_id = desc.idProduct;
      info.bus = DeviceBus::kUsb;
      info.protocol = match.protocol;
      info.backend = "libusb";
      libusb_device_handle* handle = nullptr;
      if (libusb_open(list[i], &handle) == 0) {  // strings need an open handle
        unsigned char text[128];
        auto string = [&](uint8_t index) -> std::string {
          if (index == 0) return {};
          const int len = libusb_get_string_descriptor_ascii(handle, index, text, sizeof text);
          return len > 0 ? std::string(reinterpret_cast<char*>(text), static_cast<size_t>(len))
                         : std::string();
        };
        info.serial = string(desc.iSerialNumber);
        info.manufacturer = string(desc.iManufacturer);
        info.product = string(desc.iProduct);
        libusb_close(handle);
      }
      devices.push_back(std::move(info));
    }
    if (n >= 0) libusb_free_device_list(list, 1);
    return devices;
  }

  std::unique_ptr<DeviceConnection> Open(const DeviceInfo& device, std::string& error) override {
    libusb_device** list = nullptr;
    const ssize_t n = libusb_get_device_list(context_, &list);
    std::unique_ptr<DeviceConnection> connection;
    error = device.path + ": not present any more";
    for (ssize_t i = 0; i < n && connection == nullptr; ++i) {
      Match match{};
      if (!FindInterface(list[i], match)) continue;
      if (DevicePath(list[i], match.interface_number) != device.path) continue;
      libusb_device_handle* handle = nullptr;
      int rc = libusb_open(list[i], &handle);
      if (rc != 0) {
        error = device.path + ": libusb_open: " + libusb_strerror(rc);
        break;
      }
      libusb_set_auto_detach_kernel_driver(handle, 1);
      rc = libusb_claim_interface(handle, match.interface_number);
      if (rc != 0) {
        error = device.path + ": claim interface " + std::to_string(match.interface_number) + ": " +
                libusb_strerror(rc);
        libusb_close(handle);
        break;
      }
      if (match.protocol == DeviceProtocol::kXbox360) {
        // Vendor request some third-party 360 pads need before they report (mainline xpad);
        // a short or failed reply is normal.
        unsigned char reply[20];
        libusb_control_transfer(handle, 0xc1, 0x01, 0x0100, 0x0000, reply, sizeof reply, 100);
      }
      connection = std::make_unique<LibusbConnection>(handle, match);
      error.clear();
    }
    if (n >= 0) libusb_free_device_list(list, 1);
    return connection;
  }

 private:
  libusb_context* context_;
};

}  // namespace

std::unique_ptr<DeviceSource> MakeLibusbSource(std::string& error) {
  libusb_context* context = nullptr;
  const int rc = libusb_init(&context);
  if (rc != 0) {
    error = std::string("libusb_init: ") + libusb_strerror(rc);
    return nullptr;
  }
  return std::make_unique<LibusbSource>(context);
}

}  // namespace posecast::input
