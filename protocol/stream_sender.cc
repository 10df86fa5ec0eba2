#include "protocol/stream_sender.h"

#include <algorithm>

namespace posecast::protocol {

StreamSource::StreamSource(const RigCodec& rig, uint32_t entity_id, int history,
                           size_t cache_entries)
    : rig_(&rig),
      entity_id_(entity_id),
      history_(rig, history),
      // Compact blocks run ~2-10 bytes per joint; a larger one is simply encoded each time.
      cache_(cache_entries, 64 + 16 * static_cast<size_t>(rig.num_joints() + 1) +
                                4 * static_cast<size_t>(rig.num_morph_weights)),
      rebuilt_palette_(static_cast<size_t>(rig.num_joints())),
      rebuilt_scratch_(static_cast<size_t>(rig.num_joints())) {}

void StreamSource::Begin(const PoseInput& raw) {
  tick_ = raw.tick;
  raw_ = raw;
  has_raw_ = true;
  compact_ = nullptr;
  rebuilt_ = false;
}

void StreamSource::BeginCompact(uint32_t tick) {
  tick_ = tick;
  raw_ = PoseInput{};
  raw_.tick = tick;
  has_raw_ = false;
  compact_ = nullptr;
  rebuilt_ = false;
}

bool StreamSource::Quantize(std::span<glm::mat4> scratch) {
  if (compact_ != nullptr) return true;
  PoseJob job;
  if (!PrepareQuantize(scratch, job)) return false;
  job.result = QuantizePose(*rig_, job.in, job.previous, job.joint_mesh, *job.out);
  return FinishQuantize(job);
}

bool StreamSource::PrepareQuantize(std::span<glm::mat4> scratch, PoseJob& job) {
  if (!has_raw_ || compact_ != nullptr) return false;
  const QuantizedPose* previous = have_previous_ ? history_.Find(previous_tick_) : nullptr;
  QuantizedPose* slot = history_.Insert(tick_);
  if (slot == nullptr) return false;
  job.in = raw_;
  job.previous = previous;
  job.joint_mesh = scratch;
  job.out = slot;
  job.result = WireError::kNone;
  return true;
}

bool StreamSource::FinishQuantize(const PoseJob& job) {
  // On failure the slot stays marked as holding this tick, with a value no sender uses as a
  // baseline (senders only use acknowledged compact ticks, and this one is sent raw).
  if (job.result != WireError::kNone || job.out == nullptr) return false;
  compact_ = job.out;
  previous_tick_ = tick_;
  have_previous_ = true;
  return true;
}

bool StreamSource::Store(const QuantizedPose& pose) {
  if (pose.tick != tick_ || pose.joints.size() != static_cast<size_t>(rig_->num_joints()) ||
      pose.morph_weights.size() != static_cast<size_t>(rig_->num_morph_weights)) {
    return false;
  }
  QuantizedPose* slot = history_.Insert(tick_);
  if (slot == nullptr) return false;
  *slot = pose;  // same sizes: copies, no allocation
  compact_ = slot;
  previous_tick_ = tick_;
  have_previous_ = true;
  return true;
}

bool StreamSource::RawPose(PoseInput& out) {
  if (has_raw_) {
    out = raw_;
    return true;
  }
  if (compact_ == nullptr) return false;
  if (!rebuilt_) {
    if (!ReconstructPalette(*rig_, *compact_, rebuilt_palette_, rebuilt_scratch_)) return false;
    const float* m = compact_->model;
    raw_.model = glm::mat4(glm::vec4(m[0], m[1], m[2], 0), glm::vec4(m[3], m[4], m[5], 0),
                           glm::vec4(m[6], m[7], m[8], 0), glm::vec4(m[9], m[10], m[11], 1));
    raw_.palette = rebuilt_palette_;
    raw_.morph_weights = compact_->morph_weights;
    rebuilt_ = true;
  }
  out = raw_;
  return true;
}

namespace {

struct CompactWrite {
  StreamSource* source;
  const QuantizedPose* current;
  Baselines baselines;
  BlockKey key;
  static WireError Write(void* context, JointRange range, std::span<uint8_t> out, size_t& written) {
    auto& self = *static_cast<CompactWrite*>(context);
    if (range.first == 0 && range.count == 0) {
      return self.source->cache().Write(self.source->rig(), self.source->entity_id(), *self.current,
                                        self.baselines, self.key, out, written);
    }
    return WriteCompactBlock(self.source->rig(), self.source->entity_id(), *self.current,
                             self.baselines, range, out, written);
  }
};

struct RawWrite {
  const StreamSource* source;
  PoseInput pose;
  static WireError Write(void* context, JointRange range, std::span<uint8_t> out, size_t& written) {
    auto& self = *static_cast<RawWrite*>(context);
    return WriteRawBlock(self.source->rig(), self.source->entity_id(), self.pose, range, out,
                         written);
  }
};

}  // namespace

SentAs StreamSender::Send(StreamSource& source, Encoding encoding, FrameSink& sink) {
  const uint32_t tick = source.tick();
  const int joints = source.rig().num_joints();
  if (encoding == Encoding::kCompact && source.compact() != nullptr) {
    CompactWrite w{&source, source.compact(), {}, {}};
    uint32_t a = 0, b = 0;
    bool has_b = false;
    if (tracker_.Newest(a, has_b, b)) {
      // Another receiver's block of this tick, against baselines this one acknowledged too and
      // not much older than its newest, is coded already: take it (receivers whose acks arrive
      // a tick apart would otherwise each cost a coding).
      BlockKey shared;
      if (source.cache().SharedKey(tick, tracker_, a - kShareAge, shared)) {
        const QuantizedPose* sa = source.Find(shared.a);
        const QuantizedPose* sb = shared.has_b ? source.Find(shared.b) : nullptr;
        if (sa != nullptr && (sb != nullptr) == shared.has_b) {
          a = shared.a;
          has_b = shared.has_b;
          b = shared.b;
        }
      }
      w.baselines.a = source.Find(a);
      w.baselines.b = has_b && w.baselines.a != nullptr ? source.Find(b) : nullptr;
    }
    w.key.tick = tick;
    w.key.has_a = w.baselines.a != nullptr;
    w.key.has_b = w.baselines.b != nullptr;
    w.key.a = w.key.has_a ? a : 0;
    w.key.b = w.key.has_b ? b : 0;
    if (sink.Add(joints, BlockWriter{&w, &CompactWrite::Write})) {
      tracker_.OnSent(tick, true);
      return w.key.has_a ? SentAs::kCompact : SentAs::kKeyframe;
    }
    // Not written (a full sink, or the coder refused the pose): the raw block below is the
    // fallback; in a full sink it fails too.
  }
  RawWrite w{&source, {}};
  if (!source.RawPose(w.pose)) return SentAs::kNothing;
  if (!sink.Add(joints, BlockWriter{&w, &RawWrite::Write})) return SentAs::kNothing;
  // Acknowledged like any block, never a baseline.
  tracker_.OnSent(tick, false);
  return encoding == Encoding::kRaw ? SentAs::kRaw : SentAs::kRawFallback;
}

}  // namespace posecast::protocol
