// PoseHistory (quantised poses by tick, O(1) lookup) and BaselineTracker (which sent ticks were
// acknowledged): the stores both ends of a compact stream keep (PROTOCOL.md §7.5).
#include <algorithm>

#include "protocol/palette_codec.h"

namespace posecast::protocol {

namespace {

// Wrap-safe "a is older than b": the tick distance as a signed 32-bit difference.
bool Older(uint32_t a, uint32_t b) { return static_cast<int32_t>(a - b) < 0; }

}  // namespace

PoseHistory::PoseHistory(const RigCodec& rig, int capacity)
    : slots_(static_cast<size_t>(std::max(capacity, 1))),
      ticks_(slots_.size(), 0),
      by_age_(slots_.size(), 0) {
  for (QuantizedPose& p : slots_) p.Resize(rig);
  size_t table = 2;
  while (table < 2 * slots_.size()) table *= 2;  // load factor <= 1/2
  index_.assign(table, kEmpty);
  while ((size_t{1} << shift_bits_) < table) ++shift_bits_;
}

size_t PoseHistory::Home(uint32_t tick) const {
  // Fibonacci hashing: consecutive (and strided) ticks spread over the table.
  return shift_bits_ == 0 ? 0 : (tick * 0x9E3779B1u) >> (32 - shift_bits_);
}

int PoseHistory::Lookup(uint32_t tick) const {
  if (index_.empty()) return -1;
  const size_t mask = index_.size() - 1;
  for (size_t i = Home(tick);; i = (i + 1) & mask) {
    const int32_t slot = index_[i];
    if (slot == kEmpty) return -1;
    if (ticks_[static_cast<size_t>(slot)] == tick) return slot;
  }
}

void PoseHistory::Unindex(uint32_t tick) {
  const size_t mask = index_.size() - 1;
  size_t hole = Home(tick);
  while (ticks_[static_cast<size_t>(index_[hole])] != tick) hole = (hole + 1) & mask;
  // Backward-shift deletion: move later entries of the probe run into the hole when their home
  // is not between the hole and them.
  for (size_t i = (hole + 1) & mask; index_[i] != kEmpty; i = (i + 1) & mask) {
    const size_t home = Home(ticks_[static_cast<size_t>(index_[i])]);
    const bool stays = hole <= i ? (hole < home && home <= i) : (hole < home || home <= i);
    if (stays) continue;
    index_[hole] = index_[i];
    hole = i;
  }
  index_[hole] = kEmpty;
}

const QuantizedPose* PoseHistory::Find(uint32_t tick) const {
  const int slot = Lookup(tick);
  return slot < 0 ? nullptr : &slots_[static_cast<size_t>(slot)];
}

QuantizedPose* PoseHistory::Insert(uint32_t tick) {
  if (index_.empty()) return nullptr;
  const int held = Lookup(tick);
  if (held >= 0) return &slots_[static_cast<size_t>(held)];
  const size_t capacity = slots_.size();
  int32_t slot;
  if (count_ < capacity) {
    slot = static_cast<int32_t>(count_);  // never used yet
  } else {
    const int32_t oldest = by_age_[oldest_];
    if (Older(tick, ticks_[static_cast<size_t>(oldest)])) return nullptr;  // evicted at once
    Unindex(ticks_[static_cast<size_t>(oldest)]);
    slot = oldest;
    oldest_ = (oldest_ + 1) % capacity;
    --count_;
  }
  ticks_[static_cast<size_t>(slot)] = tick;
  // by_age_ lists held slots oldest first from oldest_; a late tick moves newer ones along (as
  // many as arrived after it: few).
  size_t pos = count_;
  while (pos > 0) {
    const size_t before = (oldest_ + pos - 1) % capacity;
    if (!Older(tick, ticks_[static_cast<size_t>(by_age_[before])])) break;
    by_age_[(oldest_ + pos) % capacity] = by_age_[before];
    --pos;
  }
  by_age_[(oldest_ + pos) % capacity] = slot;
  ++count_;
  const size_t mask = index_.size() - 1;
  size_t i = Home(tick);
  while (index_[i] != kEmpty) i = (i + 1) & mask;
  index_[i] = slot;
  return &slots_[static_cast<size_t>(slot)];
}

void BaselineTracker::OnSent(uint32_t tick, bool usable) {
  ticks_[head_] = tick;
  acked_[head_] = false;
  usable_[head_] = usable;
  head_ = (head_ + 1) % kWindow;
  count_ = std::min(count_ + 1, kWindow);
}

bool BaselineTracker::OnAck(uint32_t tick) {
  for (int i = 0; i < count_; ++i) {
    const int slot = (head_ - 1 - i + kWindow) % kWindow;
    if (ticks_[slot] == tick) {
      acked_[slot] = true;
      return true;
    }
  }
  return false;
}

bool BaselineTracker::Newest(uint32_t& a, bool& has_b, uint32_t& b) const {
  bool has_a = false;
  has_b = false;
  for (int i = 0; i < count_; ++i) {
    const int slot = (head_ - 1 - i + kWindow) % kWindow;
    if (!acked_[slot] || !usable_[slot]) continue;
    if (!has_a) {
      a = ticks_[slot];
      has_a = true;
    } else {
      b = ticks_[slot];
      has_b = true;
      break;
    }
  }
  return has_a;
}

bool BaselineTracker::Acknowledged(uint32_t tick) const {
  for (int i = 0; i < count_; ++i) {
    const int slot = (head_ - 1 - i + kWindow) % kWindow;
    if (ticks_[slot] == tick) return acked_[slot] && usable_[slot];
  }
  return false;
}

void BaselineTracker::Reset() {
  count_ = 0;
  head_ = 0;
}

}  // namespace posecast::protocol
