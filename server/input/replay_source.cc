#include "server/input/replay_source.h"

#include <algorithm>
#include <chrono>
#include <thread>

namespace posecast::input {
namespace {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

struct Shared {
  ReplayTrack track;
  ReplaySourceOptions options;
  std::vector<int64_t> offsets_ns;  // per message, from time_0
};

class ReplayConnection final : public DeviceConnection {
 public:
  explicit ReplayConnection(std::shared_ptr<const Shared> shared) : shared_(std::move(shared)) {
    Restart(NowNs() + int64_t{shared_->options.lead_in_ms} * 1'000'000);
  }

  int Read(std::span<uint8_t> buffer, int timeout_ms) override {
    const auto& messages = shared_->track.messages;
    const int64_t now = NowNs();
    const int64_t limit = now + int64_t{std::max(timeout_ms, 0)} * 1'000'000;
    if (next_ >= messages.size()) {
      if (shared_->options.loop && !messages.empty()) {
        Restart(now + int64_t{shared_->options.untimed_interval_ms} * 1'000'000);
      } else {
        std::this_thread::sleep_until(Point(limit));
        return 0;
      }
    }
    const int64_t due = t0_ + shared_->offsets_ns[next_];
    if (due > limit) {
      std::this_thread::sleep_until(Point(limit));
      return 0;
    }
    if (due > now) std::this_thread::sleep_until(Point(due));
    const std::vector<uint8_t>& bytes = messages[next_++].bytes;
    const size_t n = std::min(bytes.size(), buffer.size());
    std::copy_n(bytes.begin(), n, buffer.begin());
    return static_cast<int>(n);
  }

  bool Write(std::span<const uint8_t>) override { return true; }  // handshakes go nowhere
  const std::vector<uint8_t>& descriptor() const override { return shared_->track.descriptor; }

 private:
  static std::chrono::steady_clock::time_point Point(int64_t ns) {
    return std::chrono::steady_clock::time_point(std::chrono::nanoseconds(ns));
  }
  void Restart(int64_t t0) {
    t0_ = t0;
    next_ = 0;
    if (shared_->options.on_start) shared_->options.on_start(t0_, shared_->track.messages.size());
  }

  std::shared_ptr<const Shared> shared_;
  int64_t t0_ = 0;
  size_t next_ = 0;
};

class ReplaySource final : public DeviceSource {
 public:
  ReplaySource(std::shared_ptr<const Shared> shared, std::string name)
      : shared_(std::move(shared)) {
    info_ = shared_->track.device;
    info_.path = "replay:" + name;
    info_.backend = "replay";
    if (info_.product.empty()) info_.product = "replay of " + name;
  }
  std::string_view name() const override { return "replay"; }
  std::vector<DeviceInfo> Enumerate() override { return {info_}; }
  std::unique_ptr<DeviceConnection> Open(const DeviceInfo& device, std::string& error) override {
    if (device.path != info_.path) {
      error = device.path + ": not this replay";
      return nullptr;
    }
    return std::make_unique<ReplayConnection>(shared_);
  }

 private:
  std::shared_ptr<const Shared> shared_;
  DeviceInfo info_;
};

}  // namespace

std::unique_ptr<DeviceSource> MakeReplaySource(ReplayTrack track, std::string name,
                                               ReplaySourceOptions options) {
  auto shared = std::make_shared<Shared>();
  shared->options = std::move(options);
  const auto& messages = track.messages;
  std::optional<double> first;
  for (const ReplayMessage& m : messages) {
    if (m.time) {
      first = *m.time;
      break;
    }
  }
  int64_t last = 0;
  for (size_t i = 0; i < messages.size(); ++i) {
    int64_t at = 0;
    if (messages[i].time && first) {
      at = static_cast<int64_t>((*messages[i].time - *first) * 1e9);
    } else {
      at = static_cast<int64_t>(i) * int64_t{shared->options.untimed_interval_ms} * 1'000'000;
    }
    last = std::max(last, at);  // recordings are in file order; never go back in time
    shared->offsets_ns.push_back(last);
  }
  shared->track = std::move(track);
  return std::make_unique<ReplaySource>(std::move(shared), std::move(name));
}

}  // namespace posecast::input
