// Fixed-rate tick schedule on absolute deadlines: tick k starts at start + k * period, so there
// is no drift however long the daemon runs. When a tick's work ends after the next deadline the
// tick is counted as an overrun and the schedule skips to the tick whose slot the clock is in:
// time never runs faster to catch up, the graphs advance by the skipped ticks in one step.
#pragma once

#include <atomic>
#include <cstdint>
#include <vector>

namespace posecast::daemon {

class TickScheduler {
 public:
  TickScheduler(int64_t start_ns, int64_t period_ns) : start_ns_(start_ns), period_ns_(period_ns) {}

  int64_t period_ns() const { return period_ns_; }
  int64_t start_ns() const { return start_ns_; }
  int64_t Deadline(int64_t tick) const { return start_ns_ + tick * period_ns_; }
  // The tick to run now.
  int64_t tick() const { return tick_; }

  // Called when the current tick's work finished at now_ns. Moves to the next tick: tick + 1
  // when its deadline is still ahead (or exactly now), else the tick whose slot now_ns lies in
  // (an overrun). Returns how many ticks the schedule advanced (1 when on time).
  int64_t Finish(int64_t now_ns);

  uint64_t overruns() const { return overruns_; }
  uint64_t skipped_ticks() const { return skipped_; }

 private:
  int64_t start_ns_;
  int64_t period_ns_;
  int64_t tick_ = 0;
  uint64_t overruns_ = 0;
  uint64_t skipped_ = 0;
};

// Fixed ring of recent samples (nanoseconds) written by the tick thread and read (racily but
// without tearing: relaxed atomics) by metrics. Percentiles over the window.
class SampleWindow {
 public:
  explicit SampleWindow(int capacity = 4096);
  void Add(int64_t value_ns);
  struct Summary {
    int64_t count = 0;  // samples ever added
    double p50_us = 0, p90_us = 0, p99_us = 0, max_us = 0, mean_us = 0;
  };
  // Allocates (a copy of the window): call from metrics or reports, never from the tick.
  Summary Summarize() const;

 private:
  std::vector<std::atomic<int64_t>> samples_;
  std::atomic<int64_t> count_{0};
};

}  // namespace posecast::daemon
