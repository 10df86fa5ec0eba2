// The sending half of the pose stream (PROTOCOL.md §6–§8): bytes and state, no sockets, clocks
// or threads.
//   StreamSource  one entity: the compact poses receivers may acknowledge (the baselines), this
//                 tick's pose (quantised, and exact for raw blocks), and this tick's compact
//                 blocks keyed by baselines (BlockCache, shared by every receiver).
//   StreamSender  one (receiver, entity): which blocks it sent were acknowledged, the baseline
//                 choice, compact or raw fallback, written through a FrameSink (which splits a
//                 block into pieces where the transport needs it).
// A daemon keeps one source per streamed entity and one sender per subscription; a relay fills
// sources from quantised poses it receives (Store) and runs the same senders.
#pragma once

#include <cstdint>
#include <glm/glm.hpp>
#include <span>
#include <vector>

#include "protocol/block_cache.h"
#include "protocol/frame_sink.h"
#include "protocol/palette_codec.h"
#include "protocol/rig_codec.h"

namespace posecast::protocol {

class StreamSource {
 public:
  // Compact poses kept as baselines: receivers acknowledge within a few ticks, and a sender
  // codes only against acknowledged ticks it still finds here (a keyframe otherwise).
  static constexpr int kDefaultHistory = 64;
  static constexpr size_t kDefaultCacheEntries = 8;

  StreamSource() = default;
  // `rig` must outlive the source. Allocates everything the source will ever use.
  StreamSource(const RigCodec& rig, uint32_t entity_id, int history = kDefaultHistory,
               size_t cache_entries = kDefaultCacheEntries);

  // Starts a tick with its exact pose (raw blocks, and the fallback of compact ones). The spans
  // in `raw` must stay valid until every sender ran for this tick. No compact pose yet.
  void Begin(const PoseInput& raw);
  // Starts a tick known only by its compact pose (a relay): no raw pose; raw receivers get the
  // pose rebuilt from it (within the compact bound).
  void BeginCompact(uint32_t tick);
  // Quantises this tick's exact pose (at most once per tick, before any sender runs). False when
  // a joint would exceed the error bound: receivers get the exact pose raw instead.
  bool Quantize(std::span<glm::mat4> scratch);
  // Quantize in two halves, so that a caller can quantise several sources of one rig in one
  // QuantizePoses call (several times cheaper per joint): PrepareQuantize fills `job` (false when
  // there is nothing to do: no exact pose, or this tick's compact pose exists already), then
  // FinishQuantize takes the job's result (Quantize's answer).
  bool PrepareQuantize(std::span<glm::mat4> scratch, PoseJob& job);
  bool FinishQuantize(const PoseJob& job);
  // Takes this tick's quantised pose from elsewhere (BeginCompact first). False if it is not the
  // current tick's or does not fit the rig.
  bool Store(const QuantizedPose& pose);

  uint32_t tick() const { return tick_; }
  uint32_t entity_id() const { return entity_id_; }
  const RigCodec& rig() const { return *rig_; }
  bool valid() const { return rig_ != nullptr; }
  const QuantizedPose* compact() const { return compact_; }
  const QuantizedPose* Find(uint32_t tick) const { return history_.Find(tick); }
  // The pose a raw block carries this tick: the exact one, or rebuilt from the compact pose.
  // False when neither exists.
  bool RawPose(PoseInput& out);
  BlockCache& cache() { return cache_; }

 private:
  const RigCodec* rig_ = nullptr;
  uint32_t entity_id_ = 0;
  PoseHistory history_;
  BlockCache cache_;
  uint32_t tick_ = 0;
  PoseInput raw_;
  bool has_raw_ = false;
  const QuantizedPose* compact_ = nullptr;  // this tick's, inside history_
  bool have_previous_ = false;
  uint32_t previous_tick_ = 0;
  // Raw pose rebuilt from the compact one (relay sources).
  std::vector<glm::mat4> rebuilt_palette_, rebuilt_scratch_;
  bool rebuilt_ = false;
};

enum class SentAs : uint8_t {
  kNothing,      // not written (the sink is full, or no pose exists)
  kCompact,      // delta against acknowledged baselines
  kKeyframe,     // compact without a baseline
  kRaw,          // the receiver asked for raw
  kRawFallback,  // compact asked, but this tick's pose is not representable
};

class StreamSender {
 public:
  // An acknowledgement from the receiver (FrameAck or a frame_ack datagram). Ticks not among
  // the last BaselineTracker::kWindow blocks sent are ignored.
  void OnAck(uint32_t tick) { tracker_.OnAck(tick); }
  // The receiver changed (another stream): it holds none of our baselines.
  void Reset() { tracker_.Reset(); }
  // Writes `source`'s pose of its current tick into `sink`: compact against the newest two
  // acknowledged ticks the source still holds (or baselines at most kShareAge older that another
  // receiver's block of this tick uses already; a keyframe when none), raw when `encoding` asks
  // for it or the compact pose does not exist.
  SentAs Send(StreamSource& source, Encoding encoding, FrameSink& sink);

  // How much older than the newest acknowledged tick a baseline may be when another receiver's
  // block of this tick already uses it.
  static constexpr uint32_t kShareAge = 2;

 private:
  BaselineTracker tracker_;
};

}  // namespace posecast::protocol
