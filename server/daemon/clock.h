// Time is an argument: the daemon reads its clock once per tick and passes `now` down. Tests
// inject a ManualClock so timing behaviour is asserted in ticks on simulated time.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <thread>

namespace posecast::daemon {

class Clock {
 public:
  virtual ~Clock() = default;
  // Monotonic nanoseconds (arbitrary epoch).
  virtual int64_t NowNs() = 0;
  // Blocks until NowNs() >= deadline_ns (returns at once when already past).
  virtual void SleepUntilNs(int64_t deadline_ns) = 0;
};

class SteadyClock final : public Clock {
 public:
  int64_t NowNs() override {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  void SleepUntilNs(int64_t deadline_ns) override {
    std::this_thread::sleep_until(std::chrono::steady_clock::time_point(
        std::chrono::nanoseconds(deadline_ns)));
  }
};

// Simulated time: sleeping jumps to the deadline; Advance models work that takes time.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(int64_t start_ns = 0) : now_ns_(start_ns) {}
  int64_t NowNs() override { return now_ns_; }
  void SleepUntilNs(int64_t deadline_ns) override {
    if (deadline_ns > now_ns_) now_ns_ = deadline_ns;
  }
  void Advance(int64_t ns) { now_ns_ += ns; }

 private:
  int64_t now_ns_;
};

}  // namespace posecast::daemon
