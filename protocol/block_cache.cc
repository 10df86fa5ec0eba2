#include "protocol/block_cache.h"

#include <cstring>

namespace posecast::protocol {

BlockCache::BlockCache(size_t entries, size_t max_block_bytes)
    : entries_(entries), bytes_(entries * max_block_bytes), max_block_bytes_(max_block_bytes) {}

BlockCache::BlockCache(BlockCache&& other) noexcept
    : entries_(std::move(other.entries_)),
      bytes_(std::move(other.bytes_)),
      max_block_bytes_(other.max_block_bytes_),
      next_(other.next_),
      hits_(other.hits()),
      misses_(other.misses()) {}

BlockCache& BlockCache::operator=(BlockCache&& other) noexcept {
  entries_ = std::move(other.entries_);
  bytes_ = std::move(other.bytes_);
  max_block_bytes_ = other.max_block_bytes_;
  next_ = other.next_;
  hits_.store(other.hits(), std::memory_order_relaxed);
  misses_.store(other.misses(), std::memory_order_relaxed);
  return *this;
}

void BlockCache::Lock() {
  // Test and test-and-set: the critical sections are a table scan and one block copy.
  while (lock_.exchange(true, std::memory_order_acquire)) {
    while (lock_.load(std::memory_order_relaxed)) {
    }
  }
}

WireError BlockCache::Write(const RigCodec& rig, uint32_t entity_id, const QuantizedPose& current,
                            Baselines baselines, const BlockKey& key, std::span<uint8_t> out,
                            size_t& written) {
  Lock();
  for (size_t i = 0; i < entries_.size(); ++i) {
    const Entry& entry = entries_[i];
    if (!entry.valid || !(entry.key == key)) continue;
    if (entry.size > out.size()) {
      Unlock();
      return WireError::kBufferFull;
    }
    std::memcpy(out.data(), bytes_.data() + i * max_block_bytes_, entry.size);
    written = entry.size;
    Unlock();
    hits_.fetch_add(1, std::memory_order_relaxed);
    return WireError::kNone;
  }
  Unlock();
  misses_.fetch_add(1, std::memory_order_relaxed);
  const WireError err = WriteCompactBlock(rig, entity_id, current, baselines, {}, out, written);
  if (err != WireError::kNone || entries_.empty() || written > max_block_bytes_) return err;
  Lock();
  bool held = false;
  for (const Entry& entry : entries_) held = held || (entry.valid && entry.key == key);
  if (!held) {
    // Entries of older ticks are dead: reuse one of those first, else the round-robin victim.
    size_t slot = entries_.size();
    for (size_t i = 0; i < entries_.size() && slot == entries_.size(); ++i) {
      if (!entries_[i].valid || entries_[i].key.tick != key.tick) slot = i;
    }
    if (slot == entries_.size()) {
      slot = next_;
      next_ = (next_ + 1) % entries_.size();
    }
    std::memcpy(bytes_.data() + slot * max_block_bytes_, out.data(), written);
    entries_[slot] = Entry{key, static_cast<uint32_t>(written), true};
  }
  Unlock();
  return WireError::kNone;
}

}  // namespace posecast::protocol
