// The receiving half of the pose stream (PROTOCOL.md §6, §7.5): bytes and state, no sockets,
// clocks or threads. Frame bodies from TCP PaletteFrame messages or UDP frame datagrams go in;
// completed poses and the acknowledgements to send come out.
//   EntityReceiver  one entity: the compact poses it decoded completely (its baselines), the
//                   pieces of ticks being assembled, which ticks it already completed.
//   StreamReceiver  the entities of one stream by id, and the ack list of the frame just read.
// A tick is complete when its pieces cover every joint exactly once (the piece with first = 0
// carries the model matrix and morph weights); only then is it kept, shown and acknowledged.
#pragma once

#include <cstddef>
#include <cstdint>
#include <glm/glm.hpp>
#include <memory>
#include <span>
#include <unordered_map>
#include <vector>

#include "protocol/frame.h"
#include "protocol/messages.h"
#include "protocol/palette_codec.h"
#include "protocol/rig_codec.h"

namespace posecast::protocol {

// One tick of one entity, decoded completely. The spans point into the receiver and stay valid
// until its next block.
struct ReceivedPose {
  uint32_t entity_id = 0;
  uint32_t tick = 0;
  Encoding encoding = Encoding::kRaw;
  bool keyframe = false;  // compact without a baseline
  size_t bytes = 0;       // its blocks plus their share of the message and frame headers
  std::span<const glm::mat4> palette;  // rebuilt (compact, within the bound) or as sent (raw)
  glm::mat4 model{1.0f};
  std::span<const float> morph_weights;
  const QuantizedPose* compact = nullptr;  // the decoded compact pose (compact only)
};

class EntityReceiver {
 public:
  // Pieces of up to this many ticks are assembled at once (they may interleave when reordered).
  static constexpr int kAssemblies = 4;

  // `rig` must outlive the receiver; baselines >= 32 (PROTOCOL.md §7.5).
  EntityReceiver(const RigCodec& rig, uint32_t entity_id, int baselines = BaselineTracker::kWindow);

  enum class Outcome : uint8_t {
    kComplete,   // pose() holds a newly completed tick
    kPending,    // a piece of a tick still missing others
    kDuplicate,  // that tick (or that piece) was already taken
    kStale,      // older than the baselines kept: dropped
    kRejected,   // malformed, or names a baseline not held (error says which)
  };
  // One block of a frame of `frame_tick`; `bytes` is its share of what arrived.
  Outcome Accept(const BlockHeader& header, uint32_t frame_tick, size_t bytes, WireError* error);
  const ReceivedPose& pose() const { return pose_; }
  const RigCodec& rig() const { return *rig_; }
  uint32_t entity_id() const { return entity_id_; }
  // Newest tick completed, when any.
  bool Newest(uint32_t* tick) const;

 private:
  struct Assembly {
    bool active = false;
    uint32_t tick = 0;
    Encoding encoding = Encoding::kCompact;
    uint8_t baseline_count = 0;
    uint32_t age_a = 0, gap_b = 0;
    QuantizedPose pose;              // compact
    std::vector<glm::mat4> palette;  // raw
    glm::mat4 model{1.0f};
    std::vector<float> morphs;
    std::vector<uint8_t> covered;  // per FK position (compact) / palette index (raw)
    int covered_count = 0;
    bool has_first = false;
    size_t bytes = 0;
  };
  // Keeps a compact pose as a baseline and rebuilds its palette.
  Outcome CompleteCompact(uint32_t tick, bool keyframe, size_t bytes, const QuantizedPose& pose);
  // Publishes palette_ and morphs_ as the pose of `tick`.
  Outcome Completed(uint32_t tick, Encoding encoding, bool keyframe, size_t bytes,
                    const glm::mat4& model, const QuantizedPose* compact);
  bool IsCompleted(uint32_t tick) const;
  void MarkCompleted(uint32_t tick);

  const RigCodec* rig_;
  uint32_t entity_id_;
  PoseHistory baselines_;
  QuantizedPose staging_;
  std::vector<glm::mat4> palette_, joint_scratch_;
  std::vector<float> morphs_;
  std::vector<Assembly> assemblies_;
  // Completed ticks: the newest and a bit per each of the 64 before it.
  bool any_completed_ = false;
  uint32_t newest_ = 0;
  uint64_t completed_mask_ = 0;
  ReceivedPose pose_;
};

class StreamReceiver {
 public:
  // Entities are added once the receiver knows their rig (EntityList + RigInfo); `rig` must
  // outlive them. Replaces an existing receiver of that id.
  EntityReceiver& Add(uint32_t entity_id, const RigCodec& rig);
  void Remove(uint32_t entity_id);
  void Clear() { entities_.clear(); }
  EntityReceiver* Find(uint32_t entity_id);

  struct FrameStats {
    int blocks = 0;
    int completed = 0;
    int unknown_entity = 0;  // skipped by their length: re-read the entity list
    int rejected = 0;
    WireError last_error = WireError::kNone;
  };
  // Reads one frame body (a PaletteFrame payload or a frame datagram's payload) that arrived in
  // `arrived_bytes` bytes (headers included, shared out among its blocks). Calls on_pose for
  // each completed pose, in block order, and lists it in acks() (up to max_acks; the sender
  // acknowledges them: FrameAck over TCP, frame_ack datagrams over UDP). False when the body
  // itself is malformed (nothing applied).
  template <class OnPose>
  bool AcceptFrame(std::span<const uint8_t> body, size_t arrived_bytes, OnPose&& on_pose,
                   FrameStats* stats = nullptr, size_t max_acks = kMaxListIds);
  const std::vector<FrameAckEntry>& acks() const { return acks_; }
  uint32_t frame_tick() const { return frame_tick_; }

 private:
  bool Begin(std::span<const uint8_t> body, size_t arrived_bytes, FrameView& frame,
             size_t& header_share);
  std::unordered_map<uint32_t, std::unique_ptr<EntityReceiver>> entities_;
  std::vector<FrameAckEntry> acks_;
  uint32_t frame_tick_ = 0;
};

template <class OnPose>
bool StreamReceiver::AcceptFrame(std::span<const uint8_t> body, size_t arrived_bytes,
                                 OnPose&& on_pose, FrameStats* stats, size_t max_acks) {
  FrameStats local;
  FrameStats& s = stats != nullptr ? *stats : local;
  s = FrameStats{};
  FrameView frame;
  size_t header_share = 0;
  if (!Begin(body, arrived_bytes, frame, header_share)) {
    s.last_error = WireError::kTruncated;
    return false;
  }
  ByteReader reader(frame.blocks);
  for (int k = 0; k < frame.block_count; ++k) {
    const size_t before = reader.position();
    BlockHeader header;
    if (!ReadBlockHeader(reader, header)) return false;  // ReadFrame checked every header
    ++s.blocks;
    EntityReceiver* e = Find(header.entity_id);
    if (e == nullptr) {
      ++s.unknown_entity;
      continue;
    }
    WireError error = WireError::kNone;
    const auto outcome =
        e->Accept(header, frame.tick, reader.position() - before + header_share, &error);
    if (outcome == EntityReceiver::Outcome::kRejected) {
      ++s.rejected;
      s.last_error = error;
      continue;
    }
    if (outcome != EntityReceiver::Outcome::kComplete) continue;
    ++s.completed;
    if (acks_.size() < max_acks) acks_.push_back({e->entity_id(), frame.tick});
    on_pose(e->pose());
  }
  return true;
}

}  // namespace posecast::protocol
