#include "protocol/stream_receiver.h"

#include <algorithm>

namespace posecast::protocol {

EntityReceiver::EntityReceiver(const RigCodec& rig, uint32_t entity_id, int baselines)
    : rig_(&rig),
      entity_id_(entity_id),
      baselines_(rig, std::max(baselines, BaselineTracker::kWindow)),
      palette_(static_cast<size_t>(rig.num_joints())),
      joint_scratch_(static_cast<size_t>(rig.num_joints())),
      morphs_(static_cast<size_t>(rig.num_morph_weights)),
      assemblies_(kAssemblies) {
  staging_.Resize(rig);
  for (Assembly& a : assemblies_) {
    a.pose.Resize(rig);
    a.palette.resize(static_cast<size_t>(rig.num_joints()));
    a.morphs.resize(static_cast<size_t>(rig.num_morph_weights));
    a.covered.resize(static_cast<size_t>(rig.num_joints()));
  }
  pose_.entity_id = entity_id;
}

bool EntityReceiver::Newest(uint32_t* tick) const {
  if (any_completed_) *tick = newest_;
  return any_completed_;
}

bool EntityReceiver::IsCompleted(uint32_t tick) const {
  if (!any_completed_) return false;
  const int32_t behind = static_cast<int32_t>(newest_ - tick);
  if (behind < 0 || behind > 64) return false;
  return behind == 0 || ((completed_mask_ >> (behind - 1)) & 1u) != 0;
}

void EntityReceiver::MarkCompleted(uint32_t tick) {
  if (!any_completed_) {
    any_completed_ = true;
    newest_ = tick;
    completed_mask_ = 0;
    return;
  }
  const int32_t ahead = static_cast<int32_t>(tick - newest_);
  if (ahead > 0) {
    completed_mask_ = ahead >= 64 ? 0 : completed_mask_ << ahead;
    if (ahead <= 64) completed_mask_ |= uint64_t{1} << (ahead - 1);
    newest_ = tick;
  } else if (ahead < 0 && ahead >= -64) {
    completed_mask_ |= uint64_t{1} << (-ahead - 1);
  }
}

EntityReceiver::Outcome EntityReceiver::CompleteCompact(uint32_t tick, bool keyframe, size_t bytes,
                                                        const QuantizedPose& pose) {
  QuantizedPose* stored = baselines_.Insert(tick);
  if (stored == nullptr) return Outcome::kStale;  // older than every baseline held
  *stored = pose;
  if (!ReconstructPalette(*rig_, *stored, palette_, joint_scratch_)) {
    // Integers in range that multiply out to a non-finite pose (only from a hostile sender):
    // dropped, and marked so that it never serves as a baseline.
    stored->tick = tick - 0x80000000u;
    return Outcome::kRejected;
  }
  const float* m = stored->model;
  const glm::mat4 model(glm::vec4(m[0], m[1], m[2], 0), glm::vec4(m[3], m[4], m[5], 0),
                        glm::vec4(m[6], m[7], m[8], 0), glm::vec4(m[9], m[10], m[11], 1));
  std::copy(stored->morph_weights.begin(), stored->morph_weights.end(), morphs_.begin());
  return Completed(tick, Encoding::kCompact, keyframe, bytes, model, stored);
}

EntityReceiver::Outcome EntityReceiver::Completed(uint32_t tick, Encoding encoding, bool keyframe,
                                                  size_t bytes, const glm::mat4& model,
                                                  const QuantizedPose* compact) {
  MarkCompleted(tick);
  pose_ =
      ReceivedPose{entity_id_, tick, encoding, keyframe, bytes, palette_, model, morphs_, compact};
  return Outcome::kComplete;
}

EntityReceiver::Outcome EntityReceiver::Accept(const BlockHeader& header, uint32_t frame_tick,
                                               size_t bytes, WireError* error) {
  const bool compact = header.encoding == Encoding::kCompact;
  auto reject = [&](WireError e) {
    if (error != nullptr) *error = e;
    return Outcome::kRejected;
  };
  if (IsCompleted(frame_tick)) return Outcome::kDuplicate;
  if (any_completed_ && static_cast<int32_t>(newest_ - frame_tick) > BaselineTracker::kWindow) {
    return Outcome::kStale;  // its baselines may be evicted already
  }
  Baselines base;
  if (compact) {
    if (header.baseline_count >= 1) base.a = baselines_.Find(frame_tick - header.age_a);
    if (header.baseline_count >= 2)
      base.b = baselines_.Find(frame_tick - header.age_a - header.gap_b);
  }
  if (!header.piece) {
    if (compact) {
      const WireError e = DecodeCompactBlock(*rig_, header, frame_tick, base, staging_);
      if (e != WireError::kNone) return reject(e);
      return CompleteCompact(frame_tick, header.baseline_count == 0, bytes, staging_);
    }
    glm::mat4 model(1.0f);
    const WireError e = DecodeRawBlock(*rig_, header, palette_, model, morphs_);  // all or nothing
    if (e != WireError::kNone) return reject(e);
    return Completed(frame_tick, Encoding::kRaw, false, bytes, model, nullptr);
  }
  // A piece: find (or start) the assembly of this tick; every piece must agree on encoding and
  // baselines.
  const int joints = rig_->num_joints();
  if (header.range.count == 0 || header.range.first + header.range.count > joints) {
    return reject(WireError::kRigMismatch);
  }
  Assembly* as = nullptr;
  for (Assembly& a : assemblies_) {
    if (a.active && a.tick == frame_tick) as = &a;
  }
  if (as == nullptr) {
    for (Assembly& a : assemblies_) {
      if (!a.active) {
        as = &a;
        break;
      }
      if (as == nullptr || static_cast<int32_t>(a.tick - as->tick) < 0) as = &a;  // the oldest
    }
    as->active = true;
    as->tick = frame_tick;
    as->encoding = header.encoding;
    as->baseline_count = header.baseline_count;
    as->age_a = header.age_a;
    as->gap_b = header.gap_b;
    std::fill(as->covered.begin(), as->covered.end(), 0);
    as->covered_count = 0;
    as->has_first = false;
    as->bytes = 0;
  }
  if (as->encoding != header.encoding || as->baseline_count != header.baseline_count ||
      as->age_a != header.age_a || as->gap_b != header.gap_b) {
    return reject(WireError::kRigMismatch);  // pieces of one tick disagree
  }
  const int first = header.range.first, end = header.range.first + header.range.count;
  for (int j = first; j < end; ++j) {
    if (as->covered[static_cast<size_t>(j)] != 0) return Outcome::kDuplicate;
  }
  const WireError e = compact ? DecodeCompactBlock(*rig_, header, frame_tick, base, as->pose)
                              : DecodeRawBlock(*rig_, header, as->palette, as->model, as->morphs);
  if (e != WireError::kNone) return reject(e);
  std::fill(as->covered.begin() + first, as->covered.begin() + end, uint8_t{1});
  as->covered_count += header.range.count;
  as->has_first = as->has_first || first == 0;
  as->bytes += bytes;
  if (as->covered_count < joints || !as->has_first) return Outcome::kPending;
  as->active = false;
  if (compact) {
    return CompleteCompact(frame_tick, header.baseline_count == 0, as->bytes, as->pose);
  }
  std::copy(as->palette.begin(), as->palette.end(), palette_.begin());
  std::copy(as->morphs.begin(), as->morphs.end(), morphs_.begin());
  return Completed(frame_tick, Encoding::kRaw, false, as->bytes, as->model, nullptr);
}

EntityReceiver& StreamReceiver::Add(uint32_t entity_id, const RigCodec& rig) {
  auto& slot = entities_[entity_id];
  slot = std::make_unique<EntityReceiver>(rig, entity_id);
  return *slot;
}

void StreamReceiver::Remove(uint32_t entity_id) { entities_.erase(entity_id); }

EntityReceiver* StreamReceiver::Find(uint32_t entity_id) {
  const auto it = entities_.find(entity_id);
  return it == entities_.end() ? nullptr : it->second.get();
}

bool StreamReceiver::Begin(std::span<const uint8_t> body, size_t arrived_bytes, FrameView& frame,
                           size_t& header_share) {
  acks_.clear();
  if (ReadFrame(body, frame) != WireError::kNone) return false;
  frame_tick_ = frame.tick;
  const size_t overhead =
      arrived_bytes > frame.blocks.size() ? arrived_bytes - frame.blocks.size() : 0;
  header_share = overhead / static_cast<size_t>(std::max(1, frame.block_count));
  return true;
}

}  // namespace posecast::protocol
