#include "server/input/fake_source.h"

#include <algorithm>
#include <chrono>

namespace posecast::input {

struct FakeDeviceSource::Device {
  DeviceInfo info;
  std::vector<uint8_t> descriptor;
  std::mutex mutex;
  std::condition_variable wake;
  std::deque<std::vector<uint8_t>> queue;
  std::vector<Packet> written;
  bool plugged = true;
  bool open = false;
  bool fail_next = false;
};

class FakeDeviceSource::Connection final : public DeviceConnection {
 public:
  explicit Connection(std::shared_ptr<Device> device) : device_(std::move(device)) {}
  ~Connection() override {
    std::lock_guard lock(device_->mutex);
    device_->open = false;
  }

  int Read(std::span<uint8_t> buffer, int timeout_ms) override {
    std::unique_lock lock(device_->mutex);
    device_->wake.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] {
      return !device_->plugged || device_->fail_next || !device_->queue.empty();
    });
    if (!device_->plugged || device_->fail_next) {
      device_->fail_next = false;
      return -1;
    }
    if (device_->queue.empty()) return 0;
    const std::vector<uint8_t> report = std::move(device_->queue.front());
    device_->queue.pop_front();
    const size_t n = std::min(report.size(), buffer.size());
    std::copy_n(report.begin(), n, buffer.begin());
    return static_cast<int>(n);
  }

  bool Write(std::span<const uint8_t> packet) override {
    std::lock_guard lock(device_->mutex);
    if (!device_->plugged) return false;
    device_->written.emplace_back(packet.begin(), packet.end());
    return true;
  }

  const std::vector<uint8_t>& descriptor() const override { return device_->descriptor; }

 private:
  std::shared_ptr<Device> device_;
};

std::vector<DeviceInfo> FakeDeviceSource::Enumerate() {
  std::lock_guard lock(mutex_);
  std::vector<DeviceInfo> out;
  for (const auto& [path, device] : devices_) out.push_back(device->info);
  return out;
}

std::unique_ptr<DeviceConnection> FakeDeviceSource::Open(const DeviceInfo& info,
                                                         std::string& error) {
  std::lock_guard lock(mutex_);
  const auto it = devices_.find(info.path);
  if (it == devices_.end()) {
    error = info.path + ": not plugged";
    return nullptr;
  }
  {
    std::lock_guard device_lock(it->second->mutex);
    if (it->second->open) {
      error = info.path + ": already open";
      return nullptr;
    }
    it->second->open = true;
    it->second->queue.clear();
  }
  ++open_counts_[info.path];
  return std::make_unique<Connection>(it->second);
}

void FakeDeviceSource::Plug(DeviceInfo info, std::vector<uint8_t> descriptor) {
  auto device = std::make_shared<Device>();
  info.backend = "fake";
  device->info = std::move(info);
  device->descriptor = std::move(descriptor);
  std::lock_guard lock(mutex_);
  const std::string path = device->info.path;
  if (const auto it = devices_.find(path); it != devices_.end()) {
    std::lock_guard device_lock(it->second->mutex);
    it->second->plugged = false;
    it->second->wake.notify_all();
  }
  devices_[path] = std::move(device);
}

void FakeDeviceSource::Unplug(const std::string& path) {
  std::lock_guard lock(mutex_);
  const auto it = devices_.find(path);
  if (it == devices_.end()) return;
  {
    std::lock_guard device_lock(it->second->mutex);
    it->second->plugged = false;
    it->second->wake.notify_all();
  }
  devices_.erase(it);
}

bool FakeDeviceSource::Send(const std::string& path, std::vector<uint8_t> report) {
  std::lock_guard lock(mutex_);
  const auto it = devices_.find(path);
  if (it == devices_.end()) return false;
  std::lock_guard device_lock(it->second->mutex);
  if (!it->second->open) return false;
  it->second->queue.push_back(std::move(report));
  it->second->wake.notify_all();
  return true;
}

void FakeDeviceSource::FailNextRead(const std::string& path) {
  std::lock_guard lock(mutex_);
  const auto it = devices_.find(path);
  if (it == devices_.end()) return;
  std::lock_guard device_lock(it->second->mutex);
  it->second->fail_next = true;
  it->second->wake.notify_all();
}

bool FakeDeviceSource::IsOpen(const std::string& path) const {
  std::lock_guard lock(mutex_);
  const auto it = devices_.find(path);
  if (it == devices_.end()) return false;
  std::lock_guard device_lock(it->second->mutex);
  return it->second->open;
}

int FakeDeviceSource::OpenCount(const std::string& path) const {
  std::lock_guard lock(mutex_);
  const auto it = open_counts_.find(path);
  return it == open_counts_.end() ? 0 : it->second;
}

std::vector<Packet> FakeDeviceSource::Written(const std::string& path) const {
  std::lock_guard lock(mutex_);
  const auto it = devices_.find(path);
  if (it == devices_.end()) return {};
  std::lock_guard device_lock(it->second->mutex);
  return it->second->written;
}

}  // namespace posecast::input
