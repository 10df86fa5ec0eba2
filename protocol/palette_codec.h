// Palette frame encodings (PROTOCOL.md §7): raw (float32 3x4 per joint, exact) and compact
// (quantised parent-relative joint transforms, delta-coded against acknowledged baselines).
//
// Split so a daemon pays per entity what is per entity and per client only what is per client:
//   QuantizePose        once per entity per tick (client independent, verifies the error bound;
//                       QuantizePoses: several entities of a rig at once, several times cheaper
//                       per joint -- protocol/quantize.cc),
//   WriteCompactBlock   once per (client, entity): bit-codes against that client's baselines,
//   WriteRawBlock       raw blocks.
// Nothing here allocates per tick: QuantizedPose, PoseHistory and BaselineTracker are sized once
// from the rig; encoders write into caller-provided buffers.
#pragma once

#include <cstdint>
#include <glm/glm.hpp>
#include <span>
#include <vector>

#include "protocol/rig_codec.h"
#include "protocol/wire.h"

namespace posecast::protocol {

enum class Encoding : uint8_t { kRaw = 0, kCompact = 1 };

// Everything a compact frame carries for one entity at one tick. Joints are in palette order.
struct QuantizedPose {
  uint32_t tick = 0;
  std::vector<QuantizedJoint> joints;
  float model[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};  // 3x4 column-major
  std::vector<float> morph_weights;

  void Resize(const RigCodec& rig);  // the only allocation
};

// Encoder input for one entity at one tick.
struct PoseInput {
  uint32_t tick = 0;
  std::span<const glm::mat4> palette;  // M_j, palette order, num_joints entries
  glm::mat4 model{1.0f};               // placement * world(mesh node)
  std::span<const float> morph_weights;
};

// Quantises `in` into `out` (closed loop: each joint relative to its parent as the decoder will
// reconstruct it) and checks every joint, as the decoder rebuilds it, against the rig's
// tolerance. `previous` (the same entity's previous quantised pose, or null) steers the choice of
// dropped quaternion component (fewer switches) and lets translation and scale keep last tick's
// integers while they meet the bound. Returns kNotRepresentable when some joint would exceed the
// bound (shear, non-finite input, out-of-range translation): send that frame raw instead.
// joint_mesh is caller scratch (num_joints entries) that receives X'_j, the mesh-space joint
// matrices the receiver will rebuild.
WireError QuantizePose(const RigCodec& rig, const PoseInput& in, const QuantizedPose* previous,
                       std::span<glm::mat4> joint_mesh, QuantizedPose& out);

// One entity's share of QuantizePoses: QuantizePose's arguments and its result.
struct PoseJob {
  PoseInput in;
  const QuantizedPose* previous = nullptr;
  std::span<glm::mat4> joint_mesh;  // scratch, num_joints entries
  QuantizedPose* out = nullptr;
  WireError result = WireError::kNone;
};

// QuantizePose for several entities of one rig at once, with the same results, bit for bit, as
// one call each. The kernel computes 4 (SSE2) or 8 (AVX2) (entity, joint) pairs per SIMD step; one
// entity fills them only with siblings of one FK level, so a batch of entities of the same rig
// costs less per joint than one entity at a time. Jobs must not share out or joint_mesh, and no
// job's previous may be another's out. The instruction set is the best the processor has (AVX2,
// else SSE2) unless `isa` names one (kAvx2 without AVX2 runs SSE2); results are bit-identical
// across them (tests/protocol/quantize_test.cc).
enum class QuantizeIsa : uint8_t { kBest, kSse2, kAvx2 };
bool QuantizeIsaSupported(QuantizeIsa isa);
void QuantizePoses(const RigCodec& rig, std::span<PoseJob> jobs,
                   QuantizeIsa isa = QuantizeIsa::kBest);

// Rebuilds what a receiver shows from a quantised pose: palette M'_j = X'_j * inverseBind_j and
// the mesh-space joint matrices X'_j (caller scratch). Both spans hold num_joints entries.
// Returns false when a rebuilt matrix is not finite (possible only for extreme, though in-range,
// integers from a hostile sender): the receiver drops that pose.
bool ReconstructPalette(const RigCodec& rig, const QuantizedPose& pose,
                        std::span<glm::mat4> palette, std::span<glm::mat4> joint_mesh);

// Joint range carried by one block: positions [first, first + count) in the rig's FK order for
// compact, palette indices for raw. count == 0 means "all joints".
struct JointRange {
  uint16_t first = 0;
  uint16_t count = 0;
};

// Baselines a compact block is coded against: none (keyframe), a (newest acknowledged), or a
// and b (b older than a) for linear prediction. Each must be a pose the receiver acknowledged.
struct Baselines {
  const QuantizedPose* a = nullptr;
  const QuantizedPose* b = nullptr;
};

// Parsed block header (PROTOCOL.md §7.1); payload borrows the input bytes.
struct BlockHeader {
  uint32_t entity_id = 0;
  Encoding encoding = Encoding::kRaw;
  bool piece = false;
  JointRange range;
  uint8_t baseline_count = 0;  // compact only: 0, 1 or 2
  uint32_t age_a = 0;          // tick - tick(a)
  uint32_t gap_b = 0;          // tick(a) - tick(b)
  std::span<const uint8_t> payload;
};

// Writes one block. `written` gets the bytes used on success. kBufferFull when `out` is short.
WireError WriteCompactBlock(const RigCodec& rig, uint32_t entity_id, const QuantizedPose& current,
                            Baselines baselines, JointRange range, std::span<uint8_t> out,
                            size_t& written);
WireError WriteRawBlock(const RigCodec& rig, uint32_t entity_id, const PoseInput& in,
                        JointRange range, std::span<uint8_t> out, size_t& written);

// Largest joint count per piece so that a block (header included) fits `max_block_bytes` for
// raw; for compact the caller measures with WriteCompactBlock and splits on kBufferFull.
int RawJointsPerBlock(const RigCodec& rig, size_t max_block_bytes, bool with_model);

// Reads a block header and borrows its payload (structure only: the joint range is checked
// against the rig by the decoders, which answer kRigMismatch). For a block that is not a piece,
// header.range is {0, 0}: all joints.
bool ReadBlockHeader(ByteReader& reader, BlockHeader& header);

// Decodes a compact block into `staging` (only the block's joints, plus model and morph weights
// when range.first == 0). The caller passes the baselines the header names (looked up by tick:
// frame_tick - age_a, and that minus gap_b) or null when it does not hold them, in which case
// the result is kMissingBaseline. On error `staging` is unspecified: decode into scratch and
// commit only on kNone (decode whole or not at all).
WireError DecodeCompactBlock(const RigCodec& rig, const BlockHeader& header, uint32_t frame_tick,
                             Baselines baselines, QuantizedPose& staging);

// Decodes a raw block: palette entries [first, first+count), model and morph weights when
// range.first == 0. Spans sized num_joints / num_morph_weights. Writes nothing on error.
WireError DecodeRawBlock(const RigCodec& rig, const BlockHeader& header,
                         std::span<glm::mat4> palette, glm::mat4& model,
                         std::span<float> morph_weights);

// Quantised poses by tick: the receiver's store of decoded frames (baselines), or a daemon's
// per-entity history. Capacity fixed at construction (one allocation); Find and Insert take
// constant time (a hash index by tick; eviction in age order).
class PoseHistory {
 public:
  PoseHistory() = default;
  PoseHistory(const RigCodec& rig, int capacity);
  // Null when no pose with that tick is held.
  const QuantizedPose* Find(uint32_t tick) const;
  // Slot to overwrite with the pose of `tick`: the same tick's slot, an empty one, or the oldest
  // (ticks compare wrap-safely). Null when full and `tick` is older than everything held (it
  // would be evicted at once), or for a default-constructed history. The slot is marked as
  // holding `tick` at once: call it only with a fully decoded pose ready.
  QuantizedPose* Insert(uint32_t tick);
  int capacity() const { return static_cast<int>(slots_.size()); }

 private:
  static constexpr int32_t kEmpty = -1;
  size_t Home(uint32_t tick) const;
  int Lookup(uint32_t tick) const;
  void Unindex(uint32_t tick);

  std::vector<QuantizedPose> slots_;
  std::vector<uint32_t> ticks_;  // per slot: the tick it holds
  std::vector<int32_t> by_age_;  // ring of held slots, oldest first from oldest_
  std::vector<int32_t> index_;   // open addressing (linear probing) by tick: slot or kEmpty
  size_t oldest_ = 0, count_ = 0;
  int shift_bits_ = 0;
};

// Server side, per (client, entity): which of the last kWindow sent ticks were acknowledged,
// and which baselines the next block may use (PROTOCOL.md §7.5).
class BaselineTracker {
 public:
  static constexpr int kWindow = 32;
  // usable: the block was compact and its quantised pose is kept in the sender's history (raw
  // fallback frames are acknowledged too but cannot serve as compact baselines).
  void OnSent(uint32_t tick, bool usable = true);
  // Acks for ticks not among the last kWindow sent are ignored (returns false).
  bool OnAck(uint32_t tick);
  // Newest acknowledged usable tick (a) and the next older one (b); false when none.
  bool Newest(uint32_t& a, bool& has_b, uint32_t& b) const;
  // True when `tick` is among the last kWindow sent, acknowledged and usable.
  bool Acknowledged(uint32_t tick) const;
  void Reset();

 private:
  uint32_t ticks_[kWindow] = {};
  bool acked_[kWindow] = {};
  bool usable_[kWindow] = {};
  int count_ = 0;
  int head_ = 0;  // next write position
};

}  // namespace posecast::protocol
