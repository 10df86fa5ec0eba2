#include "protocol/block_cache.h"

#include <cstring>

namespace posecast::protocol {

BlockCache::BlockCache(size_t entries, size_t max_block_bytes)
    : entries_(entries), bytes_(entries * max_block_bytes), max_block_bytes_(max_block_bytes) {}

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
    ++hits_;
    Unlock();
    return WireError::kNone;
  }
  ++misses_;
  Unlock();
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

bool BlockCache::SharedKey(uint32_t tick, const BaselineTracker& acked, uint32_t oldest_a,
                           BlockKey& key) {
  bool found = false;
  Lock();
  for (const Entry& entry : entries_) {
    const BlockKey& k = entry.key;
    if (!entry.valid || k.tick != tick || !k.has_a) continue;
    if (static_cast<int32_t>(k.a - oldest_a) < 0) continue;
    if (found && static_cast<int32_t>(k.a - key.a) <= 0) continue;
    if (!acked.Acknowledged(k.a) || (k.has_b && !acked.Acknowledged(k.b))) continue;
    key = k;
    found = true;
  }
  Unlock();
  return found;
}

}  // namespace posecast::protocol
