#include "server/daemon/tick_scheduler.h"

#include <algorithm>

namespace posecast::daemon {

int64_t TickScheduler::Finish(int64_t now_ns) {
  const int64_t next = tick_ + 1;
  if (now_ns <= Deadline(next)) {
    tick_ = next;
    return 1;
  }
  // Late past the next deadline: run the tick whose slot we are in, skipping the rest.
  ++overruns_;
  const int64_t current = (now_ns - start_ns_) / period_ns_;
  const int64_t target = std::max(next, current);
  skipped_ += static_cast<uint64_t>(target - next);
  const int64_t advanced = target - tick_;
  tick_ = target;
  return advanced;
}

SampleWindow::SampleWindow(int capacity) : samples_(static_cast<size_t>(std::max(1, capacity))) {}

void SampleWindow::Add(int64_t value_ns) {
  const int64_t n = count_.load(std::memory_order_relaxed);
  samples_[static_cast<size_t>(n % static_cast<int64_t>(samples_.size()))].store(
      value_ns, std::memory_order_relaxed);
  count_.store(n + 1, std::memory_order_release);
}

SampleWindow::Summary SampleWindow::Summarize() const {
  Summary s;
  s.count = count_.load(std::memory_order_acquire);
  const size_t n = static_cast<size_t>(std::min<int64_t>(s.count, static_cast<int64_t>(samples_.size())));
  if (n == 0) return s;
  std::vector<int64_t> v(n);
  double sum = 0;
  for (size_t i = 0; i < n; ++i) {
    v[i] = samples_[i].load(std::memory_order_relaxed);
    sum += static_cast<double>(v[i]);
  }
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    const size_t i = std::min(n - 1, static_cast<size_t>(q * static_cast<double>(n - 1) + 0.5));
    return static_cast<double>(v[i]) / 1000.0;
  };
  s.p50_us = at(0.50);
  s.p90_us = at(0.90);
  s.p99_us = at(0.99);
  s.max_us = static_cast<double>(v.back()) / 1000.0;
  s.mean_us = sum / static_cast<double>(n) / 1000.0;
  return s;
}

}  // namespace posecast::daemon
