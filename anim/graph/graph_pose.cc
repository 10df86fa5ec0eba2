// Pose evaluation of a GraphInstance: sample each layer's machine, crossfade stacked states,
// compose layers (override or additive, per-joint mask), FK, palettes, hash, reports. Every job
// result is checked: a job that refuses its input (a weight an expression made NaN, a clip that
// scales the mesh node to zero) is counted in failed_jobs() and its output falls back to the
// rest pose (sampling, blending) or keeps the last palette.
#include <algorithm>
#include <cstring>

#include "anim/blending_job.h"
#include "anim/graph/clip_time.h"
#include "anim/graph/graph_instance.h"
#include "anim/interpolate.h"
#include "anim/local_to_model_job.h"
#include "anim/palette_job.h"
#include "anim/slerp.h"

namespace posecast::graph {
namespace {

// a -> b by u in (0, 1) for one slot: lerp for translation and scale, the exact short-way slerp
// for rotation (slots whose weight differs from their neighbours', so no shared polynomial).
anim::Transform Crossfade(const anim::Transform& a, const anim::Transform& b, float u) {
  anim::Transform r;
  r.translation = a.translation + (b.translation - a.translation) * u;
  r.rotation = anim::SlerpShortWay(a.rotation, b.rotation, u);
  r.scale = a.scale + (b.scale - a.scale) * u;
  return r;
}

// Layer and channel weights come from expressions: clamped to [0, 1], NaN counts as 0.
float UnitWeight(float w) { return w > 0.0f ? std::min(w, 1.0f) : 0.0f; }

// Override composition, acc = crossfade(acc, layer, weight * mask[s]) per slot: 0 keeps acc, 1
// takes the layer's pose exactly, and without a mask the whole pose crossfades by one weight.
void ComposeOverride(std::span<anim::Transform> acc, std::span<const anim::Transform> layer,
                     float weight, std::span<const float> mask) {
  if (mask.empty()) {
    if (weight >= 1.0f) {
      std::copy(layer.begin(), layer.end(), acc.begin());
    } else if (weight > 0.0f) {
      anim::InterpolatePoses(acc, layer, weight, acc);
    }
    return;
  }
  for (size_t s = 0; s < acc.size(); ++s) {
    const float w = weight * mask[s];
    if (w >= 1.0f) {
      acc[s] = layer[s];
    } else if (w > 0.0f) {
      acc[s] = Crossfade(acc[s], layer[s], w);
    }
  }
}

}  // namespace

std::span<anim::Transform> GraphInstance::Buffer(int index) {
  const size_t slots = static_cast<size_t>(skeleton_->num_slots());
  return std::span<anim::Transform>(pose_pool_.data() + index * slots, slots);
}

std::span<const anim::Transform> GraphInstance::local_pose() const {
  return std::span<const anim::Transform>(pose_pool_.data(), skeleton_->num_slots());
}

void GraphInstance::FailedJob(std::span<anim::Transform> out) {
  ++failed_jobs_;
  const std::span<const anim::Transform> rest = skeleton_->rest_pose;
  std::copy(rest.begin(), rest.end(), out.begin());
}

void GraphInstance::SampleClip(int clip, double cycles, std::span<anim::Transform> out) {
  const ClipDef& c = graph_->clips[clip];
  const double normalized = WrapNormalized(c.loop, cycles + c.cycle_offset);
  anim::SamplingJob job;
  job.skeleton = skeleton_;
  job.clip = &graph_->rig->clips[c.rig_clip];
  job.time = static_cast<float>(c.start_time + normalized * c.duration);
  job.context = &sampling_[clip];
  job.output = out;
  if (!job.Run()) {
    FailedJob(out);
  } else if (graph_->root_motion.source == RootMotionDef::Source::kJoint) {
    // Extraction: the character animates in place; the motion goes to the entity (ClipRoot).
    const int slot = graph_->root_motion.slot;
    anim::RemoveHorizontalMotion(skeleton_->rest_pose[slot], out[slot]);
  }
}

// The root motion of clip `clip` over its unwrapped cycles (from, to] (before cycle offset).
anim::RootDelta GraphInstance::ClipRoot(int clip, double from_cycles, double to_cycles) {
  const ClipDef& c = graph_->clips[clip];
  const double from = from_cycles + c.cycle_offset, to = to_cycles + c.cycle_offset;
  if (graph_->root_motion.source == RootMotionDef::Source::kSpeed) {
    const double span = c.loop == LoopMode::kOnce
                            ? std::clamp(to, 0.0, 1.0) - std::clamp(from, 0.0, 1.0)
                            : to - from;
    anim::RootDelta d;
    d.translation.z = static_cast<float>(c.root_speed * c.duration * span);
    return d;
  }
  anim::RootDelta d;
  anim::RootMotionJob job;
  job.clip = &graph_->rig->clips[c.rig_clip];
  job.slot = graph_->root_motion.slot;
  job.translation_track = c.root_translation_track;
  job.rotation_track = c.root_rotation_track;
  job.rest = skeleton_->rest_pose[job.slot];
  job.wrap = c.loop == LoopMode::kOnce     ? anim::WrapMode::kClamp
             : c.loop == LoopMode::kRepeat ? anim::WrapMode::kLoop
                                           : anim::WrapMode::kPingPong;
  job.from_cycles = from;
  job.to_cycles = to;
  job.output = &d;
  if (!job.Run()) {
    ++failed_jobs_;
    return anim::RootDelta{};
  }
  return d;
}

// A clip's or blend space's root motion over this tick's phase step, blended with the weights
// its poses are blended with.
anim::RootDelta GraphInstance::StateRoot(const Motion& motion, const ActiveState& active) {
  if (motion.kind == MotionKind::kClip)
    return ClipRoot(motion.clip, active.prev_phase, active.phase);
  anim::RootDelta sum;
  float total = 0.0f;
  for (size_t i = 0; i < motion.samples.size(); ++i) {
    const float w = blend_weights_[i];
    if (w <= 0.0f) continue;
    const ClipDef& clip = graph_->clips[motion.samples[i].clip];
    const anim::RootDelta d = ClipRoot(
        motion.samples[i].clip, PhaseToClipCycles(clip, motion.marker_sync, active.prev_phase),
        PhaseToClipCycles(clip, motion.marker_sync, active.phase));
    sum = anim::Added(sum, anim::Scaled(d, w));
    total += w;
  }
  return total > 0.0f ? anim::Scaled(sum, 1.0f / total) : sum;
}

void GraphInstance::EvaluateStatePose(int slot, const ActiveState& active,
                                      std::span<const anim::Transform> underlay,
                                      std::span<anim::Transform> out, int scratch,
                                      const anim::RootDelta& underlay_root, anim::RootDelta* root) {
  const GraphDef& g = *graph_;
  const MachineSlotDef& slot_def = g.machine_slots[slot];
  const Motion& motion = g.machines[slot_def.machine].states[active.state].motion;
  switch (motion.kind) {
    case MotionKind::kEmpty:
      std::copy(underlay.begin(), underlay.end(), out.begin());
      if (root != nullptr) *root = underlay_root;
      return;
    case MotionKind::kClip:
      SampleClip(motion.clip, active.phase, out);
      if (root != nullptr) *root = StateRoot(motion, active);
      return;
    case MotionKind::kMachine:
      EvaluateMachinePose(slot_def.child_slot[active.state], underlay, out, scratch, underlay_root,
                          root);
      return;
    case MotionKind::kBlend1D:
    case MotionKind::kBlend2D: {
      BlendWeights(motion);
      // The first sample is taken straight into `out`, which the blend may overwrite in place.
      int used = 0;
      for (size_t i = 0; i < motion.samples.size(); ++i) {
        if (blend_weights_[i] <= 0.0f) continue;
        const ClipDef& clip = g.clips[motion.samples[i].clip];
        std::span<anim::Transform> pose = used == 0 ? out : Buffer(scratch + used - 1);
        SampleClip(motion.samples[i].clip,
                   PhaseToClipCycles(clip, motion.marker_sync, active.phase), pose);
        blend_layers_[used].pose = pose;
        blend_layers_[used].weight = blend_weights_[i];
        ++used;
      }
      anim::BlendingJob job;
      job.layers = std::span<const anim::BlendLayer>(blend_layers_.data(), used);
      job.rest_pose = skeleton_->rest_pose;
      job.output = out;
      if (!job.Run()) FailedJob(out);
      if (root != nullptr) *root = StateRoot(motion, active);
      return;
    }
  }
}

// Entry 0 of the stack, then each later entry crossfaded over the result by its fade weight: an
// interrupted fade keeps playing underneath, so interrupting blends from the live output.
void GraphInstance::EvaluateMachinePose(int slot, std::span<const anim::Transform> underlay,
                                        std::span<anim::Transform> out, int scratch,
                                        const anim::RootDelta& underlay_root,
                                        anim::RootDelta* root) {
  const MachineState& m = machines_[slot];
  if (m.count == 0) {
    std::copy(underlay.begin(), underlay.end(), out.begin());
    if (root != nullptr) *root = underlay_root;
    return;
  }
  EvaluateStatePose(slot, m.stack[0], underlay, out, scratch, underlay_root, root);
  for (int i = 1; i < m.count; ++i) {
    std::span<anim::Transform> incoming = Buffer(scratch);
    anim::RootDelta incoming_root;
    EvaluateStatePose(slot, m.stack[i], underlay, incoming, scratch + 1, underlay_root,
                      root != nullptr ? &incoming_root : nullptr);
    anim::InterpolatePoses(out, incoming, m.stack[i].fade_weight, out);
    if (root != nullptr) *root = anim::Lerp(*root, incoming_root, m.stack[i].fade_weight);
  }
  if (inertial_index_[slot] >= 0) {
    Inertialize(slot, out);
    if (root != nullptr) InertializeRoot(slot, *root);
  }
}

// True when the machine in `slot` outputs its underlay unchanged this tick: one empty state
// and no inertialization running or starting (Inertialize then only records the output).
bool GraphInstance::PassesThrough(int slot) const {
  const MachineState& m = machines_[slot];
  if (m.count != 1) return false;
  const MachineSlotDef& slot_def = graph_->machine_slots[slot];
  if (graph_->machines[slot_def.machine].states[m.stack[0].state].motion.kind !=
      MotionKind::kEmpty) {
    return false;
  }
  const int index = inertial_index_[slot];
  if (index < 0) return true;
  const InertialState& st = inertial_[index];
  const int64_t tick = next_tick_ - 1;
  return st.phase == InertialState::kIdle && st.request_tick != tick && st.eval_tick != tick;
}

void GraphInstance::EvaluatePose() {
  const GraphDef& g = *graph_;
  failed_jobs_ = 0;
  std::span<anim::Transform> accumulated = Buffer(0);
  std::span<anim::Transform> layer_pose = Buffer(1);
  const std::span<const anim::Transform> rest = skeleton_->rest_pose;
  const EvalContext ctx = Context(nullptr, nullptr);
  const bool has_root = g.root_motion.source != RootMotionDef::Source::kNone;
  const anim::RootDelta no_root;
  anim::RootDelta acc_root, layer_root;  // accumulated's and layer_pose's root motion
  anim::RootDelta* const root_out = has_root ? &layer_root : nullptr;
  const int root_slot = g.root_motion.slot;
  bool started = false;  // accumulated holds the rest pose or more
  for (size_t l = 0; l < g.layers.size(); ++l) {
    const LayerDef& layer = g.layers[l];
    const float weight = UnitWeight(layer.weight.EvaluateNumber(ctx));
    layer_weights_[l] = weight;
    report_count_[l] = 0;
    ReportMachine(g.layer_slot[l], 1.0f, static_cast<int>(l));
    if (!started && !layer.additive && layer.mask.empty() && weight >= 1.0f) {
      // A full-weight base layer over the rest pose: its machine writes the accumulation itself.
      EvaluateMachinePose(g.layer_slot[l], rest, accumulated, 2, no_root, root_out);
      acc_root = layer_root;
      started = true;
      continue;
    }
    if (!started) std::copy(rest.begin(), rest.end(), accumulated.begin());
    started = true;
    if (!layer.additive && PassesThrough(g.layer_slot[l])) {
      // Its output would be the accumulation itself (crossfading a pose with itself leaves it):
      // only the inertializer records it, as this layer's last output.
      if (inertial_index_[g.layer_slot[l]] >= 0) {
        Inertialize(g.layer_slot[l], accumulated);
        if (has_root) {
          layer_root = acc_root;
          InertializeRoot(g.layer_slot[l], layer_root);
        }
      }
      continue;
    }
    const std::span<const anim::Transform> underlay =
        layer.additive ? rest : std::span<const anim::Transform>(accumulated);
    EvaluateMachinePose(g.layer_slot[l], underlay, layer_pose, 2,
                        layer.additive ? no_root : acc_root, root_out);
    if (!layer.additive) {
      ComposeOverride(accumulated, layer_pose, weight, layer.mask);
      // Root motion composes like the root joint's pose (additive layers add none).
      if (has_root) {
        const float w =
            layer.mask.empty() || root_slot < 0 ? weight : weight * layer.mask[root_slot];
        acc_root = anim::Lerp(acc_root, layer_root, std::min(w, 1.0f));
      }
      continue;
    }
    // Additive: the layer's difference from the rest pose, applied at weight * mask[s] by the
    // BlendingJob's additive rule (blending_job.h).
    anim::ComputeAdditiveDelta(layer_pose, rest, layer_pose);
    const anim::BlendLayer base[1] = {{accumulated, 1.0f, {}, {}}};
    const anim::BlendLayer delta[1] = {{layer_pose, weight, layer.mask, {}}};
    anim::BlendingJob job;
    job.layers = base;
    job.additive_layers = delta;
    job.rest_pose = rest;
    job.output = accumulated;
    if (!job.Run()) FailedJob(accumulated);
  }
  if (!started) std::copy(rest.begin(), rest.end(), accumulated.begin());
  root_motion_ = acc_root;
  if (has_root) placement_ = anim::Apply(placement_, root_motion_);
  ApplyChannels(accumulated);
  ApplyJointOverrides(accumulated);
  anim::LocalToModelJob fk;
  fk.skeleton = skeleton_;
  fk.input = accumulated;
  fk.output = models_;
  if (!fk.Run()) ++failed_jobs_;
  ApplyIk(accumulated);  // IK nodes, after overrides; keeps models_ up to date
  anim::PaletteJob palette;
  palette.skeleton = skeleton_;
  palette.models = models_;
  palette.palette = palette_;
  if (!palette.Run()) ++failed_jobs_;
}

// Direct joint overrides, parents first. A model-space override is converted to local against
// the parent's model transform as it is now (after the parent's own override), so the joint's
// model rotation (and position) lands where asked at full weight. models_ is used as scratch
// for the parents' model matrices and rewritten by FK afterwards.
void GraphInstance::ApplyJointOverrides(std::span<anim::Transform> pose) {
  const int slots = skeleton_->num_slots();
  int last = -1;
  bool model_space = false;
  for (int s = 0; s < slots; ++s) {
    if (override_set_[s] == 0) continue;
    last = s;
    model_space = model_space || overrides_[s].model_space;
  }
  if (last < 0) return;
  const std::vector<float>& mask = graph_->override_mask;
  for (int s = 0; s <= last; ++s) {
    const int parent = skeleton_->parents[s];
    if (override_set_[s] != 0) {
      const JointOverride& o = overrides_[s];
      const float w = mask.empty() ? o.weight : o.weight * mask[s];
      if (w > 0.0f) {
        anim::Transform& local = pose[s];
        glm::quat rotation = o.rotation;
        glm::vec3 translation = o.translation;
        if (o.model_space && parent >= 0) {
          const glm::mat4& pm = models_[parent];
          // The parent's model rotation with its scale divided out (columns normalised).
          const glm::mat3 basis(glm::normalize(glm::vec3(pm[0])), glm::normalize(glm::vec3(pm[1])),
                                glm::normalize(glm::vec3(pm[2])));
          rotation = glm::normalize(glm::conjugate(glm::quat_cast(basis)) * o.rotation);
          translation = glm::vec3(glm::inverse(pm) * glm::vec4(o.translation, 1.0f));
        }
        local.rotation = w >= 1.0f ? rotation : anim::SlerpShortWay(local.rotation, rotation, w);
        if (o.has_translation) {
          local.translation =
              w >= 1.0f ? translation : local.translation + (translation - local.translation) * w;
        }
      }
    }
    if (model_space) {
      const glm::mat4 m = anim::ToMatrix(pose[s]);
      models_[s] = parent >= 0 ? models_[parent] * m : m;
    }
  }
}

// Effective weight of each leaf state: entry i of a stack keeps u_i * prod_{j>i} (1 - u_j) of
// its machine's weight (u_0 = 1); nested machines split their state's share the same way.
void GraphInstance::ReportMachine(int slot, float weight, int layer) {
  const MachineSlotDef& slot_def = graph_->machine_slots[slot];
  const MachineState& m = machines_[slot];
  float shares[kMaxActiveStates];
  float above = 1.0f;
  for (int i = m.count - 1; i >= 0; --i) {
    const float u = i == 0 ? 1.0f : m.stack[i].fade_weight;
    shares[i] = weight * above * u;
    above *= 1.0f - u;
  }
  for (int i = 0; i < m.count; ++i) {  // reported oldest first
    const float share = shares[i];
    const int child = slot_def.child_slot[m.stack[i].state];
    if (child >= 0) {
      ReportMachine(child, share, layer);
      continue;
    }
    const std::string* name = &slot_def.state_labels[m.stack[i].state];
    ReportedState* begin = reported_.data() + report_begin_[layer];
    size_t& count = report_count_[layer];
    bool merged = false;
    for (size_t k = 0; k < count && !merged; ++k) {
      if (begin[k].name == name) {
        begin[k].weight += share;
        merged = true;
      }
    }
    const size_t capacity = graph_->machine_slots[graph_->layer_slot[layer]].report_capacity;
    if (!merged && count < capacity) begin[count++] = ReportedState{name, share};
  }
}

LayerReport GraphInstance::layer_report(int layer) const {
  LayerReport report;
  report.weight = layer_weights_[layer];
  report.states =
      std::span<const ReportedState>(reported_.data() + report_begin_[layer], report_count_[layer]);
  return report;
}

uint64_t GraphInstance::PoseHash() const {
  uint64_t hash = 0xcbf29ce484222325ULL;
  for (const glm::mat4& m : palette_) {
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 3; ++r) {
        uint32_t bits;
        const float f = m[c][r];
        std::memcpy(&bits, &f, sizeof bits);
        for (int b = 0; b < 4; ++b) {  // little-endian byte order, whatever the host
          hash ^= (bits >> (8 * b)) & 0xFFu;
          hash *= 0x100000001b3ULL;
        }
      }
    }
  }
  return hash;
}

}  // namespace posecast::graph
