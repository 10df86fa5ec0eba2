// A device source without hardware, for tests (and for feeding recordings through the live
// path): devices are plugged, unplugged and re-plugged at will, reports are queued by the
// test, and whatever the host writes is kept for inspection. Thread-safe.
#pragma once

#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>

#include "server/input/device_source.h"

namespace posecast::input {

class FakeDeviceSource final : public DeviceSource {
 public:
  std::string_view name() const override { return "fake"; }
  std::vector<DeviceInfo> Enumerate() override;
  std::unique_ptr<DeviceConnection> Open(const DeviceInfo& device, std::string& error) override;

  // Plugs a device (replacing one with the same path). `descriptor` may be empty for non-HID.
  void Plug(DeviceInfo info, std::vector<uint8_t> descriptor);
  // Unplugs: an open connection's next Read returns -1, as a vanished hidraw node does.
  void Unplug(const std::string& path);
  // Queues one report for the device's open connection (dropped when it is not open).
  bool Send(const std::string& path, std::vector<uint8_t> report);
  // Makes the open connection's next Read fail (a device dying mid-read) without unplugging.
  void FailNextRead(const std::string& path);
  bool IsOpen(const std::string& path) const;
  int OpenCount(const std::string& path) const;
  std::vector<Packet> Written(const std::string& path) const;

 private:
  struct Device;
  class Connection;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Device>> devices_;
  std::map<std::string, int> open_counts_;
};

}  // namespace posecast::input
