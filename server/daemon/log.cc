#include "server/daemon/log.h"

#include <algorithm>

namespace posecast::daemon {

LogRing::LogRing(std::FILE* out) : out_(out) { thread_ = std::thread([this] { Drain(); }); }

LogRing::~LogRing() {
  Flush();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

namespace {
thread_local bool no_wait_thread = false;
}  // namespace

void LogRing::SetThisThreadNoWait(bool no_wait) { no_wait_thread = no_wait; }

bool LogRing::Printf(const char* format, ...) {
  va_list args;
  va_start(args, format);
  const bool queued = VPrintf(format, args);
  va_end(args);
  return queued;
}

bool LogRing::VPrintf(const char* format, va_list args) {
  char line[kLineBytes];
  int n = std::vsnprintf(line, sizeof(line), format, args);
  if (n < 0) return false;
  n = std::min(n, kLineBytes - 1);
  // try_lock on the tick: it never waits on the drain thread or another producer (which may be
  // preempted inside its short critical section); a few attempts cover the usual case.
  std::unique_lock<std::mutex> lock(mutex_, std::defer_lock);
  bool locked = false;
  if (no_wait_thread) {
    for (int attempt = 0; attempt < 64 && !locked; ++attempt) locked = lock.try_lock();
  } else {
    lock.lock();
    locked = true;
  }
  if (!locked || head_ - tail_ >= kLines) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  const size_t slot = static_cast<size_t>(head_ % kLines);
  std::copy(line, line + n, lines_[slot].data());
  lengths_[slot] = static_cast<uint16_t>(n);
  ++head_;
  lock.unlock();
  wake_.notify_one();
  return true;
}

void LogRing::Flush() {
  std::unique_lock<std::mutex> lock(mutex_);
  const uint64_t target = head_;
  flushed_.wait(lock, [&] { return written_ >= target || stop_; });
}

void LogRing::Drain() {
  std::array<char, kLineBytes + 1> line{};
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    wake_.wait(lock, [&] { return stop_ || tail_ != head_; });
    if (tail_ == head_ && stop_) return;
    while (tail_ != head_) {
      const size_t slot = static_cast<size_t>(tail_ % kLines);
      const size_t n = lengths_[slot];
      std::copy(lines_[slot].data(), lines_[slot].data() + n, line.data());
      line[n] = '\n';
      ++tail_;
      lock.unlock();
      std::fwrite(line.data(), 1, n + 1, out_);
      std::fflush(out_);
      lock.lock();
      ++written_;
    }
    flushed_.notify_all();
  }
}

}  // namespace posecast::daemon
