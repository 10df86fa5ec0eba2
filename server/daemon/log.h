// Structured log lines that never block the tick: producers format into a bounded ring of
// fixed-size lines (no allocation), a separate thread drains it to stderr. On the tick thread
// (SetThisThreadNoWait) a contended or full ring drops the line and counts it; every other
// thread waits for the short critical section, so startup lines such as the controller token
// are never lost on a loaded machine. Line shape:
//   posecastd: <level> <event> key=value ...      (events)
//   posecastd: <free text>                        (startup lines such as "listening on H:P")
#pragma once

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <thread>

namespace posecast::daemon {

class LogRing {
 public:
  static constexpr int kLines = 1024;
  static constexpr int kLineBytes = 400;

  explicit LogRing(std::FILE* out = stderr);
  ~LogRing();
  LogRing(const LogRing&) = delete;
  LogRing& operator=(const LogRing&) = delete;

  // printf-style; the text is truncated to kLineBytes. Safe from any thread; never waits on a
  // thread marked no-wait. False when the line was dropped (ring full, or contended on a
  // no-wait thread): a line that matters can be tried again later.
  bool Printf(const char* format, ...) __attribute__((format(printf, 2, 3)));
  // While set, the calling thread (the tick) only try-locks the ring: it drops a line rather
  // than wait.
  static void SetThisThreadNoWait(bool no_wait);
  bool VPrintf(const char* format, va_list args);
  // Blocks until every line accepted so far is written (startup, shutdown and tests only).
  void Flush();
  uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }

 private:
  void Drain();

  std::FILE* out_;
  std::mutex mutex_;
  std::condition_variable wake_, flushed_;
  std::array<std::array<char, kLineBytes>, kLines> lines_{};
  std::array<uint16_t, kLines> lengths_{};
  uint64_t head_ = 0, tail_ = 0;  // head_: next to write; tail_: next to drain
  uint64_t written_ = 0;
  bool stop_ = false;
  std::atomic<uint64_t> dropped_{0};
  std::thread thread_;
};

}  // namespace posecast::daemon
