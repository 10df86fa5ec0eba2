// One entity's compact blocks of the current tick, keyed by the baselines they were coded
// against. Receivers that acknowledged the same ticks need byte-identical blocks, so the bit
// coder (the sender's hottest code with many receivers) runs once per distinct baseline pair
// instead of once per receiver. Sized once; Write never allocates.
//
// Senders of different receivers may call Write concurrently (the daemon encodes receivers on
// its worker pool): a short spin lock guards only the entry table and the copies; encoding runs
// outside it, so two threads may both encode a block neither found (same bytes, one is kept).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "protocol/palette_codec.h"

namespace posecast::protocol {

// What a compact block depends on besides the entity's current pose: which baselines (by tick)
// it predicts from. has_a = false is a keyframe.
struct BlockKey {
  uint32_t tick = 0;
  bool has_a = false, has_b = false;
  uint32_t a = 0, b = 0;
  bool operator==(const BlockKey&) const = default;
};

class BlockCache {
 public:
  BlockCache() = default;
  // `entries` distinct blocks per tick, each at most `max_block_bytes` (larger ones are encoded
  // every time, not kept).
  BlockCache(size_t entries, size_t max_block_bytes);
  BlockCache(BlockCache&& other) noexcept;
  BlockCache& operator=(BlockCache&& other) noexcept;

  // The whole-entity compact block (PROTOCOL.md §7) for `key`: copied from the cache when an
  // earlier receiver needed it this tick, else encoded into `out` and kept. Same results as
  // WriteCompactBlock with JointRange{} (kBufferFull when `out` is too small).
  WireError Write(const RigCodec& rig, uint32_t entity_id, const QuantizedPose& current,
                  Baselines baselines, const BlockKey& key, std::span<uint8_t> out,
                  size_t& written);

  uint64_t hits() const { return hits_.load(std::memory_order_relaxed); }
  uint64_t misses() const { return misses_.load(std::memory_order_relaxed); }

 private:
  struct Entry {
    BlockKey key;
    uint32_t size = 0;
    bool valid = false;
  };
  void Lock();
  void Unlock() { lock_.store(false, std::memory_order_release); }

  std::vector<Entry> entries_;
  std::vector<uint8_t> bytes_;  // entries_.size() * max_block_bytes_
  size_t max_block_bytes_ = 0;
  size_t next_ = 0;  // round-robin victim
  std::atomic<bool> lock_{false};
  std::atomic<uint64_t> hits_{0}, misses_{0};
};

}  // namespace posecast::protocol
