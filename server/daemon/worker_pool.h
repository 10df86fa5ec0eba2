// A small fixed pool that evaluates per-entity work in parallel each tick. Run() hands out
// indices through an atomic counter; the calling thread works too. No allocation per Run.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

namespace posecast::daemon {

class WorkerPool {
 public:
  using Fn = void (*)(void* context, int index);
  explicit WorkerPool(int workers);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Calls fn(context, i) once for every i in [0, count); returns when all calls returned.
  void Run(int count, Fn fn, void* context);
  int workers() const { return static_cast<int>(threads_.size()); }

 private:
  void Work();
  void Drain();

  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable start_, done_;
  uint64_t generation_ = 0;
  int busy_ = 0;
  bool stop_ = false;
  Fn fn_ = nullptr;
  void* context_ = nullptr;
  int count_ = 0;
  std::atomic<int> next_{0};
};

}  // namespace posecast::daemon
