#include "server/daemon/outbox.h"

#include <algorithm>

namespace posecast::daemon {

void SlotBuffer::Grow(size_t bytes, size_t keep) {
  if (bytes <= size_) return;
  // new[] of a trivial type without () leaves the bytes as the allocator gave them: untouched.
  std::unique_ptr<uint8_t[]> grown(new uint8_t[bytes]);
  if (keep > 0) std::copy(bytes_.get(), bytes_.get() + std::min(keep, size_), grown.get());
  bytes_ = std::move(grown);
  size_ = bytes;
}

Outbox::Outbox(int frame_slots, int ack_capacity)
    : slots_(static_cast<size_t>(frame_slots < 2 ? 2 : frame_slots)),
      acks_(static_cast<size_t>(ack_capacity < 1 ? 1 : ack_capacity)) {}

Outbox::Slot* Outbox::Acquire(size_t bytes) {
  Slot* chosen = nullptr;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (Slot& s : slots_) {
      if (s.state == Slot::State::kFree) {
        chosen = &s;
        break;
      }
    }
    if (chosen == nullptr) {
      for (Slot& s : slots_) {
        if (s.state == Slot::State::kQueued && (chosen == nullptr || s.seq < chosen->seq)) {
          chosen = &s;
        }
      }
      if (chosen == nullptr) return nullptr;
      dropped_.fetch_add(1, std::memory_order_relaxed);
    }
    chosen->state = Slot::State::kFilling;
  }
  // Only the tick thread touches a kFilling slot's buffer.
  chosen->data.Grow(bytes, 0);  // its old frame (if any) was dropped
  return chosen;
}

void Outbox::Reserve(size_t bytes) {
  std::lock_guard<std::mutex> lock(mutex_);
  reserve_ = std::max(reserve_, bytes);
  for (Slot& s : slots_) {
    if (s.state == Slot::State::kFree) s.data.Grow(reserve_, 0);
    if (s.state == Slot::State::kQueued) s.data.Grow(reserve_, s.size);
  }
}

void Outbox::Publish(Slot* slot, size_t size) {
  std::lock_guard<std::mutex> lock(mutex_);
  slot->size = size;
  slot->seq = next_seq_++;
  slot->state = Slot::State::kQueued;
  published_.fetch_add(1, std::memory_order_relaxed);
}

void Outbox::Abandon(Slot* slot) {
  std::lock_guard<std::mutex> lock(mutex_);
  slot->state = Slot::State::kFree;
}

Outbox::Slot* Outbox::TakeOldest() {
  std::lock_guard<std::mutex> lock(mutex_);
  Slot* chosen = nullptr;
  for (Slot& s : slots_) {
    if (s.state == Slot::State::kQueued && (chosen == nullptr || s.seq < chosen->seq)) chosen = &s;
  }
  if (chosen != nullptr) chosen->state = Slot::State::kWriting;
  return chosen;
}

void Outbox::Release(Slot* slot) {
  std::lock_guard<std::mutex> lock(mutex_);
  slot->state = Slot::State::kFree;
  slot->data.Grow(reserve_, 0);  // I/O thread: may allocate
}

bool Outbox::HasQueued() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const Slot& s : slots_) {
    if (s.state == Slot::State::kQueued) return true;
  }
  return false;
}

void Outbox::PushAcks(std::span<const protocol::FrameAckEntry> acks) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const protocol::FrameAckEntry& a : acks) {
    if (ack_count_ == acks_.size()) {  // drop the oldest
      ack_head_ = (ack_head_ + 1) % acks_.size();
      --ack_count_;
    }
    acks_[(ack_head_ + ack_count_) % acks_.size()] = a;
    ++ack_count_;
  }
}

size_t Outbox::DrainAcks(std::span<protocol::FrameAckEntry> out) {
  std::lock_guard<std::mutex> lock(mutex_);
  size_t n = 0;
  while (n < out.size() && ack_count_ > 0) {
    out[n++] = acks_[ack_head_];
    ack_head_ = (ack_head_ + 1) % acks_.size();
    --ack_count_;
  }
  return n;
}

}  // namespace posecast::daemon
