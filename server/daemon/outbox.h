// The per-session bounded frame queue between the tick thread (producer) and the session's
// writer on the I/O thread (consumer). A fixed number of frame slots; when all are taken the
// oldest queued frame is overwritten (a slow client loses old frames, never the daemon's time).
// The mutex guards only slot states and indices, never I/O, so a slow peer cannot hold it.
// Acknowledgements flow the other way through a fixed ring.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <vector>

#include "protocol/messages.h"

namespace posecast::daemon {

// A slot's bytes, allocated uninitialised: a slot is sized for the largest frame its session
// could need (every block at its bound, PROTOCOL.md §7.4, with room for entities to come), about
// seven times what a compact frame takes, so a zero-filled buffer made all of that resident in
// every slot of every session (hundreds of MB in the soak). Left untouched, the pages of a fresh
// mapping (posecastd has the allocator map every buffer this large: allocator.h) cost memory only
// once a frame writes them, and go back to the system when the session ends.
class SlotBuffer {
 public:
  uint8_t* data() { return bytes_.get(); }
  const uint8_t* data() const { return bytes_.get(); }
  size_t size() const { return size_; }
  uint8_t* begin() { return data(); }
  uint8_t* end() { return data() + size_; }
  const uint8_t* begin() const { return data(); }
  const uint8_t* end() const { return data() + size_; }
  uint8_t& operator[](size_t i) { return bytes_[i]; }
  const uint8_t& operator[](size_t i) const { return bytes_[i]; }
  // At least `bytes` from now on, keeping the first `keep` (a queued frame); never shrinks.
  void Grow(size_t bytes, size_t keep);

 private:
  std::unique_ptr<uint8_t[]> bytes_;
  size_t size_ = 0;
};

class Outbox {
 public:
  struct Slot {
    SlotBuffer data;  // only grows (when the entity set grows)
    size_t size = 0;
    uint64_t seq = 0;
    int64_t tick_start_ns = 0;  // when the tick that filled it began (tick-start-to-wire)
    enum class State : uint8_t { kFree, kFilling, kQueued, kWriting } state = State::kFree;
  };

  Outbox(int frame_slots, int ack_capacity);

  // Tick thread: a slot to fill with at least `bytes` of capacity (allocates only when growing).
  // Overwrites the oldest queued frame when none is free (counted in dropped()). Null only when
  // every slot is being filled or written.
  Slot* Acquire(size_t bytes);
  // Control thread, before the entity set grows: slots not being filled or written grow to
  // `bytes` now, the others when the writer releases them, so the tick's Acquire does not
  // have to.
  void Reserve(size_t bytes);
  void Publish(Slot* slot, size_t size);
  void Abandon(Slot* slot);

  // I/O thread: the oldest queued frame (now kWriting), or null.
  Slot* TakeOldest();
  void Release(Slot* slot);
  bool HasQueued();

  // I/O thread pushes acknowledgements; the oldest are dropped when the ring is full.
  void PushAcks(std::span<const protocol::FrameAckEntry> acks);
  // Tick thread takes up to out.size() acknowledgements; returns how many.
  size_t DrainAcks(std::span<protocol::FrameAckEntry> out);

  uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  uint64_t published() const { return published_.load(std::memory_order_relaxed); }

 private:
  std::mutex mutex_;
  std::vector<Slot> slots_;
  uint64_t next_seq_ = 1;
  size_t reserve_ = 0;
  std::vector<protocol::FrameAckEntry> acks_;
  size_t ack_head_ = 0, ack_count_ = 0;
  std::atomic<uint64_t> dropped_{0};
  std::atomic<uint64_t> published_{0};
};

}  // namespace posecast::daemon
