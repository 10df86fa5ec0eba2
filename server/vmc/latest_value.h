// A latest-value slot between one producer thread and one consumer thread (a triple buffer):
// the producer fills back() and publishes it, the consumer takes the newest published value.
// Neither waits for the other nor allocates (T is copied only by the producer into its own
// slot); a value published while the previous one was not taken replaces it (counted), so the
// queue holds at most one frame and drops old ones, never blocks the publisher.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

namespace posecast::vmc {

template <typename T>
class LatestValue {
 public:
  explicit LatestValue(const T& initial) : slots_{initial, initial, initial} {}
  LatestValue(const LatestValue&) = delete;
  LatestValue& operator=(const LatestValue&) = delete;

  // Producer: the slot to fill; invisible to the consumer until Publish.
  T& back() { return slots_[back_]; }
  void Publish() {
    const uint8_t previous =
        middle_.exchange(static_cast<uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = previous & kIndex;
    published_.fetch_add(1, std::memory_order_relaxed);
    if ((previous & kFresh) != 0) replaced_.fetch_add(1, std::memory_order_relaxed);
  }

  // Consumer: the newest published value if one arrived since the last Take, else null. The
  // pointer stays valid (and unchanged) until the next Take.
  const T* Take() {
    if ((middle_.load(std::memory_order_acquire) & kFresh) == 0) return nullptr;
    const uint8_t previous = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = previous & kIndex;
    return &slots_[front_];
  }
  // Consumer: the value of the last Take (the initial value before any).
  const T& front() const { return slots_[front_]; }

  uint64_t published() const { return published_.load(std::memory_order_relaxed); }
  uint64_t replaced() const { return replaced_.load(std::memory_order_relaxed); }

 private:
  static constexpr uint8_t kIndex = 3, kFresh = 4;
  std::array<T, 3> slots_;
  uint8_t back_ = 0;                // producer's
  uint8_t front_ = 1;               // consumer's
  std::atomic<uint8_t> middle_{2};  // shared, with the fresh bit
  std::atomic<uint64_t> published_{0}, replaced_{0};
};

}  // namespace posecast::vmc
