// One entity's compact blocks of the current tick, keyed by the baselines they were coded
// against. Subscribers that acknowledged the same ticks need byte-identical blocks, so the bit
// coder (the daemon's hottest code with many viewers) runs once per distinct baseline pair
// instead of once per subscriber. Sized once at entity creation; Write never allocates.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "protocol/palette_codec.h"

namespace posecast::daemon {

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

  // The whole-entity compact block (PROTOCOL.md §7) for `key`: copied from the cache when an
  // earlier subscriber needed it this tick, else encoded into `out` and kept. Same results as
  // protocol::WriteCompactBlock with JointRange{} (kBufferFull when `out` is too small).
  protocol::WireError Write(const protocol::RigCodec& rig, uint32_t entity_id,
                            const protocol::QuantizedPose& current, protocol::Baselines baselines,
                            const BlockKey& key, std::span<uint8_t> out, size_t& written);

  uint64_t hits() const { return hits_; }
  uint64_t misses() const { return misses_; }

 private:
  struct Entry {
    BlockKey key;
    uint32_t size = 0;
    bool valid = false;
  };
  std::vector<Entry> entries_;
  std::vector<uint8_t> bytes_;  // entries_.size() * max_block_bytes_
  size_t max_block_bytes_ = 0;
  size_t next_ = 0;  // round-robin victim
  uint64_t hits_ = 0, misses_ = 0;
};

}  // namespace posecast::daemon
