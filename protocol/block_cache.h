// One entity's compact blocks of the current tick, keyed by the baselines they were coded
// against. Receivers that acknowledged the same ticks need byte-identical blocks, so the bit
// coder (the sender's hottest code with many receivers) runs once per distinct baseline pair
// instead of once per receiver. Sized once; Write never allocates.
//
// protocol/ owns no threads, so the cache is single-threaded unless its owner hands it a lock
// (SetLock): the daemon encodes receivers on its worker pool and passes a spin lock. The lock
// guards only the entry table and the copies; encoding runs outside it, so two threads may both
// encode a block neither found (same bytes, one is kept).
#pragma once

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

// What a cache shared between threads locks around its table (BasicLockable).
class CacheLock {
 public:
  virtual ~CacheLock() = default;
  virtual void lock() = 0;
  virtual void unlock() = 0;
};

class BlockCache {
 public:
  BlockCache() = default;
  // `entries` distinct blocks per tick, each at most `max_block_bytes` (larger ones are encoded
  // every time, not kept).
  BlockCache(size_t entries, size_t max_block_bytes);
  // `lock` (not owned; null: single-threaded) must outlive the cache's use.
  void SetLock(CacheLock* lock) { lock_ = lock; }

  // The whole-entity compact block (PROTOCOL.md §7) for `key`: copied from the cache when an
  // earlier receiver needed it this tick, else encoded into `out` and kept. Same results as
  // WriteCompactBlock with JointRange{} (kBufferFull when `out` is too small).
  WireError Write(const RigCodec& rig, uint32_t entity_id, const QuantizedPose& current,
                  Baselines baselines, const BlockKey& key, std::span<uint8_t> out,
                  size_t& written);

  // A key of `tick` the cache holds whose baselines the receiver behind `acked` has
  // acknowledged, a no older than `oldest_a` (the newest such a): coding against it costs this
  // receiver nothing. False when none (keyframe keys never qualify).
  bool SharedKey(uint32_t tick, const BaselineTracker& acked, uint32_t oldest_a, BlockKey& key);

  // Read them only while no thread writes (after the tick's encode pass).
  uint64_t hits() const { return hits_; }
  uint64_t misses() const { return misses_; }

 private:
  struct Entry {
    BlockKey key;
    uint32_t size = 0;
    bool valid = false;
  };
  void Lock() {
    if (lock_ != nullptr) lock_->lock();
  }
  void Unlock() {
    if (lock_ != nullptr) lock_->unlock();
  }

  std::vector<Entry> entries_;
  std::vector<uint8_t> bytes_;  // entries_.size() * max_block_bytes_
  size_t max_block_bytes_ = 0;
  size_t next_ = 0;  // round-robin victim
  CacheLock* lock_ = nullptr;
  uint64_t hits_ = 0, misses_ = 0;  // counted under the lock
};

}  // namespace posecast::protocol
