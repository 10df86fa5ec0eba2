// Per-tick machine logic of a GraphInstance: inputs, smoothing, transitions, triggers, events.
// Pose evaluation is in graph_pose.cc. The order of work is written down in anim/README.md.
#include "anim/graph/graph_instance.h"

#include <algorithm>
#include <cmath>

#include "anim/graph/blend_space.h"
#include "anim/graph/clip_time.h"

namespace posecast::graph {

GraphInstance::GraphInstance(std::shared_ptr<const GraphDef> graph)
    : graph_(std::move(graph)), skeleton_(&graph_->rig->skeleton) {
  const GraphDef& g = *graph_;
  for (const ParamDef& p : g.params) {
    values_.push_back(p.default_value);
  }
  targets_ = values_;
  trigger_age_.assign(kMaxTriggers, 0);
  trigger_ttl_.assign(kMaxTriggers, 1);
  for (const ParamDef& p : g.params) {
    if (p.signature.type == ValueType::kTrigger)
      trigger_ttl_[p.signature.trigger_bit] = p.ttl_ticks;
  }
  machines_.resize(g.machine_slots.size());
  transitions_this_tick_.assign(g.machine_slots.size(), 0);
  const int slots = skeleton_->num_slots();
  pose_pool_.resize(static_cast<size_t>(g.pose_buffers) * slots);
  for (const ClipDef& clip : g.clips) {
    anim::SamplingContext context;
    context.Resize(g.rig->clips[clip.rig_clip].num_tracks());
    sampling_.push_back(std::move(context));
  }
  size_t most_samples = 1;
  for (const MachineDef& m : g.machines) {
    for (const StateDef& s : m.states)
      most_samples = std::max(most_samples, s.motion.samples.size());
  }
  blend_weights_.assign(most_samples, 0.0f);
  blend_layers_.resize(most_samples);
  models_.resize(slots);
  overrides_.resize(slots);
  override_set_.assign(slots, 0);
  inertial_index_.assign(g.machine_slots.size(), -1);
  for (size_t slot = 0; slot < g.machine_slots.size(); ++slot) {
    const MachineDef& machine = g.machines[g.machine_slots[slot].machine];
    const bool inertializes =
        std::any_of(machine.transitions.begin(), machine.transitions.end(),
                    [](const TransitionDef& t) { return t.mode == TransitionMode::kInertialize; });
    if (!inertializes) continue;
    inertial_index_[slot] = static_cast<int>(inertial_.size());
    InertialState& state = inertial_.emplace_back();
    state.out[0].resize(slots);
    state.out[1].resize(slots);
    state.target.resize(slots);
    state.x0.resize(2 * static_cast<size_t>(slots));
    state.v0.resize(2 * static_cast<size_t>(slots));
  }
  palette_.resize(skeleton_->num_joints());
  InitIk();
  events_.resize(kMaxEventsPerTick);
  const size_t transitions_cap =
      g.machine_slots.size() * static_cast<size_t>(kMaxActiveStates + g.max_transitions_per_tick);
  started_.resize(transitions_cap);
  finished_.resize(transitions_cap);
  layer_weights_.assign(g.layers.size(), 0.0f);
  size_t total = 0;
  for (size_t l = 0; l < g.layers.size(); ++l) {
    report_begin_.push_back(total);
    report_count_.push_back(0);
    total += g.machine_slots[g.layer_slot[l]].report_capacity;
  }
  reported_.resize(total);
  // Root machines enter their entry state on the first evaluated tick (see StepMachine).
  for (size_t slot = 0; slot < g.machine_slots.size(); ++slot) {
    if (g.machine_slots[slot].parent_slot < 0) {
      MachineState& m = machines_[slot];
      m.count = 1;
      m.stack[0] = ActiveState{};
      m.stack[0].state = static_cast<int16_t>(g.machines[g.machine_slots[slot].machine].entry);
      m.last_tick = -1;  // marks "entered, entry events not yet emitted"
    }
  }
}

SetStatus GraphInstance::SetParam(int param, Value value) {
  if (param < 0 || param >= static_cast<int>(graph_->params.size())) return SetStatus::kUnknown;
  const ParamDef& p = graph_->params[param];
  SetStatus status = SetStatus::kOk;
  auto clamp = [&](float v) {
    if (!std::isfinite(v)) {
      status = SetStatus::kClamped;
      return p.default_value.x;
    }
    if (p.has_range && (v < p.min || v > p.max)) {
      status = SetStatus::kClamped;
      return std::clamp(v, p.min, p.max);
    }
    return v;
  };
  Value& target = targets_[param];
  switch (p.signature.type) {
    case ValueType::kFloat:
      target.x = clamp(value.x);
      break;
    case ValueType::kVec2:
      target.x = clamp(value.x);
      target.y = clamp(value.y);
      break;
    case ValueType::kVec3:
      target.x = clamp(value.x);
      target.y = clamp(value.y);
      target.z = clamp(value.z);
      break;
    case ValueType::kInt:
      if (p.has_range && (value.i < p.min || value.i > p.max)) {
        status = SetStatus::kClamped;
        value.i = static_cast<int32_t>(std::clamp(static_cast<float>(value.i), p.min, p.max));
      }
      target.i = value.i;
      break;
    case ValueType::kBool:
      target.i = value.i != 0 ? 1 : 0;
      break;
    case ValueType::kEnum: {
      const int n = static_cast<int>(p.signature.enum_values.size());
      if (value.i < 0 || value.i >= n) {
        status = SetStatus::kClamped;
        value.i = std::clamp(value.i, 0, n - 1);
      }
      target.i = value.i;
      break;
    }
    case ValueType::kTrigger:
      return SetStatus::kWrongType;
  }
  return status;
}

SetStatus GraphInstance::SetFloat(int param, float value) {
  if (param < 0 || param >= static_cast<int>(graph_->params.size())) return SetStatus::kUnknown;
  if (graph_->params[param].signature.type != ValueType::kFloat) return SetStatus::kWrongType;
  Value v;
  v.x = value;
  return SetParam(param, v);
}

SetStatus GraphInstance::Fire(int param) {
  if (param < 0 || param >= static_cast<int>(graph_->params.size())) return SetStatus::kUnknown;
  const ParamSignature& sig = graph_->params[param].signature;
  if (sig.type != ValueType::kTrigger) return SetStatus::kWrongType;
  pending_triggers_ |= uint64_t{1} << sig.trigger_bit;
  trigger_age_[sig.trigger_bit] = 0;
  return SetStatus::kOk;
}

SetStatus GraphInstance::SetJointOverride(int joint, const JointOverride& value) {
  if (joint < 0 || joint >= skeleton_->num_slots()) return SetStatus::kUnknown;
  SetStatus status = SetStatus::kOk;
  JointOverride v = value;
  if (!std::isfinite(v.weight)) {
    v.weight = 0.0f;
    status = SetStatus::kClamped;
  } else if (v.weight < 0.0f || v.weight > 1.0f) {
    v.weight = std::clamp(v.weight, 0.0f, 1.0f);
    status = SetStatus::kClamped;
  }
  const float len2 = glm::dot(v.rotation, v.rotation);
  if (!std::isfinite(len2) || len2 < 1e-12f) {
    v.rotation = glm::quat(1.0f, 0.0f, 0.0f, 0.0f);
    status = SetStatus::kClamped;
  } else {
    v.rotation = glm::normalize(v.rotation);
  }
  if (v.has_translation && !(std::isfinite(v.translation.x) && std::isfinite(v.translation.y) &&
                             std::isfinite(v.translation.z))) {
    v.has_translation = false;
    v.translation = glm::vec3(0.0f);
    status = SetStatus::kClamped;
  }
  overrides_[joint] = v;
  override_set_[joint] = 1;
  return status;
}

void GraphInstance::ClearJointOverride(int joint) {
  if (joint < 0 || joint >= skeleton_->num_slots()) return;
  overrides_[joint] = JointOverride{};
  override_set_[joint] = 0;
}

void GraphInstance::ClearJointOverrides() {
  std::fill(overrides_.begin(), overrides_.end(), JointOverride{});
  std::fill(override_set_.begin(), override_set_.end(), uint8_t{0});
}

bool GraphInstance::has_joint_override(int joint) const {
  return joint >= 0 && joint < skeleton_->num_slots() && override_set_[joint] != 0;
}

bool GraphInstance::trigger_pending(int param) const {
  const ParamSignature& sig = graph_->params[param].signature;
  return sig.type == ValueType::kTrigger && (pending_triggers_ >> sig.trigger_bit & 1) != 0;
}

// Exponential approach with the half-life fixed at load: v += (target - v) * alpha.
void GraphInstance::SmoothParams() {
  for (size_t i = 0; i < values_.size(); ++i) {
    const ParamDef& p = graph_->params[i];
    Value& v = values_[i];
    const Value& t = targets_[i];
    if (p.smooth_alpha < 1.0f) {
      v.x = v.x + (t.x - v.x) * p.smooth_alpha;
      v.y = v.y + (t.y - v.y) * p.smooth_alpha;
      v.z = v.z + (t.z - v.z) * p.smooth_alpha;
    } else {
      v = t;
    }
  }
}

EvalContext GraphInstance::Context(const ActiveState* active, uint64_t* consumed) const {
  EvalContext ctx;
  ctx.params = values_;
  ctx.pending_triggers = pending_triggers_;
  ctx.consumed = consumed;
  if (active != nullptr) {
    ctx.state_time = active->elapsed;
    ctx.normalized_time = active->phase;
  }
  return ctx;
}

void GraphInstance::Advance(int ticks) {
  const GraphDef& g = *graph_;
  // A tick reads and writes this object and some twenty small per-instance arrays, one after
  // the other. With thousands of instances they are out of cache, and each would be a cache
  // miss waiting on the one before; asking for all of them first lets the misses overlap. The
  // arrays reached through another one (inertial histories, key cursors) come last.
  for (size_t line = 0; line < sizeof(*this); line += 64) {
    __builtin_prefetch(reinterpret_cast<const char*>(this) + line, 1);
  }
  const auto fetch = [](const auto& v, size_t lines = 1) {
    const char* p = reinterpret_cast<const char*>(v.data());
    const char* end = p + std::min(lines * 64, v.size() * sizeof(v[0]));
    for (; p < end; p += 64) __builtin_prefetch(p, 1);
  };
  fetch(values_);
  fetch(targets_);
  fetch(machines_, 8);
  fetch(transitions_this_tick_);
  fetch(inertial_index_);
  fetch(inertial_, 8);
  fetch(sampling_);
  fetch(blend_weights_);
  fetch(blend_layers_);
  const size_t pose_lines = (static_cast<size_t>(skeleton_->num_slots()) * 40 + 63) / 64;
  fetch(pose_pool_, pose_lines);  // the accumulated pose
  fetch(models_, 64);
  fetch(palette_, 64);
  fetch(override_set_);
  fetch(target_slots_);
  fetch(ik_reports_);
  fetch(layer_weights_);
  fetch(report_count_);
  fetch(reported_);
  for (const InertialState& st : inertial_) fetch(st.out[1], pose_lines);  // rewritten this tick
  for (const anim::SamplingContext& context : sampling_) fetch(context.cursors);
  ticks = std::max(ticks, 1);
  const int64_t tick = next_tick_ + ticks - 1;
  next_tick_ = tick + 1;
  advance_ticks_ = ticks;
  num_events_ = 0;
  dropped_events_ = 0;
  num_started_ = 0;
  num_finished_ = 0;
  SmoothParams();
  std::fill(transitions_this_tick_.begin(), transitions_this_tick_.end(), 0);
  for (size_t l = 0; l < g.layers.size(); ++l) StepMachine(g.layer_slot[l], tick, ticks);
  // Triggers nobody consumed this tick age; they expire after ttl_ticks evaluated ticks.
  for (int bit = 0; bit < kMaxTriggers; ++bit) {
    const uint64_t mask = uint64_t{1} << bit;
    if ((pending_triggers_ & mask) == 0) continue;
    trigger_age_[bit] += ticks;
    if (trigger_age_[bit] >= trigger_ttl_[bit]) pending_triggers_ &= ~mask;
  }
  EvaluatePose();
  SortEvents();
}

double GraphInstance::PhaseRate(const StateDef& state) {
  const Motion& motion = state.motion;
  const auto& clips = graph_->clips;
  if (!state.match_speed.empty()) {
    const double rate = MatchSpeedRate(state);
    if (rate >= 0.0) return rate;
  }
  switch (motion.kind) {
    case MotionKind::kClip: {
      const ClipDef& c = clips[motion.clip];
      return c.speed * static_cast<double>(state.speed) / c.duration;
    }
    case MotionKind::kBlend1D:
    case MotionKind::kBlend2D: {
      BlendWeights(motion);
      // Weighted cycle rate: the blended clips share one phase, so together they take the
      // weight-averaged cycle time (the standard sync-group rule).
      double rate = 0.0;
      for (size_t i = 0; i < motion.samples.size(); ++i) {
        const ClipDef& c = clips[motion.samples[i].clip];
        rate += blend_weights_[i] * (c.speed / c.duration);
      }
      return rate * state.speed;
    }
    default:
      return 0.0;
  }
}

// match_speed: one phase cycle moves the state's root by its (blended) cycle displacement D, so
// the phase rate target / D moves it at the target speed. -1 when that is undefined (a target
// not finite or negative, no displacement): the state then plays at its own rate.
double GraphInstance::MatchSpeedRate(const StateDef& state) {
  const Motion& motion = state.motion;
  const float target = state.match_speed.EvaluateNumber(Context(nullptr, nullptr));
  if (!std::isfinite(target) || target < 0.0f) return -1.0;
  glm::vec3 cycle(0.0f);
  if (motion.kind == MotionKind::kClip) {
    cycle = graph_->clips[motion.clip].root_cycle.translation;
  } else {
    BlendWeights(motion);
    for (size_t i = 0; i < motion.samples.size(); ++i) {
      cycle += blend_weights_[i] * graph_->clips[motion.samples[i].clip].root_cycle.translation;
    }
  }
  const double distance = glm::length(cycle);
  if (!(distance > 1e-6)) return -1.0;
  return target / distance;
}

SetStatus GraphInstance::SetPlacement(const anim::RootPlacement& p) {
  if (!std::isfinite(p.position.x) || !std::isfinite(p.position.y) ||
      !std::isfinite(p.position.z) || !std::isfinite(p.yaw)) {
    return SetStatus::kClamped;
  }
  placement_ = p;
  return SetStatus::kOk;
}

// Writes the blend weights of `motion` (at the current parameters) into blend_weights_ and
// returns the leader: the sample with the largest weight, lowest index on ties.
int GraphInstance::BlendWeights(const Motion& motion) {
  const size_t n = motion.samples.size();
  std::span<float> w(blend_weights_.data(), n);
  const EvalContext ctx = Context(nullptr, nullptr);
  if (motion.kind == MotionKind::kBlend1D) {
    float positions[64];
    const size_t count = std::min<size_t>(n, 64);
    for (size_t i = 0; i < count; ++i) positions[i] = motion.samples[i].at[0];
    Blend1DWeights(std::span<const float>(positions, count), motion.axis.EvaluateNumber(ctx), w);
  } else {
    Point2 points[64];
    const size_t count = std::min<size_t>(n, 64);
    for (size_t i = 0; i < count; ++i)
      points[i] = {motion.samples[i].at[0], motion.samples[i].at[1]};
    const Value v = motion.axis.Evaluate(ctx);
    Blend2DWeights(std::span<const Point2>(points, count), motion.triangles, {v.x, v.y}, w);
  }
  int leader = 0;
  for (size_t i = 1; i < n; ++i) {
    if (w[i] > w[leader]) leader = static_cast<int>(i);
  }
  return leader;
}

void GraphInstance::ResetMachine(int slot, int64_t tick) {
  const GraphDef& g = *graph_;
  MachineState& m = machines_[slot];
  m.count = 0;
  EnterState(slot, g.machines[g.machine_slots[slot].machine].entry, -1, tick);
}

// Pushes `state` on the machine's stack (fading in over the transition's duration) and emits
// events that sit exactly at its start.
void GraphInstance::EnterState(int slot, int state, int transition, int64_t tick) {
  const GraphDef& g = *graph_;
  const MachineSlotDef& slot_def = g.machine_slots[slot];
  const MachineDef& machine = g.machines[slot_def.machine];
  MachineState& m = machines_[slot];
  ActiveState active;
  active.state = static_cast<int16_t>(state);
  active.transition = static_cast<int16_t>(transition);
  if (transition >= 0) {
    const TransitionDef& tr = machine.transitions[transition];
    // An inertializing transition settles the stack at once, like a cut; its offset decays in
    // Inertialize() on this machine's output.
    const bool fades = tr.mode == TransitionMode::kCrossfade && tr.duration > 0.0;
    active.fade_duration = fades ? tr.duration : 0.0;
    active.fade_weight = fades ? 0.0f : 1.0f;
    if (tr.mode == TransitionMode::kInertialize && tr.duration > 0.0 &&
        inertial_index_[slot] >= 0) {
      InertialState& inertial = inertial_[inertial_index_[slot]];
      inertial.request_tick = tick;
      inertial.request_transition = static_cast<int16_t>(transition);
    }
  }
  if (m.count == 0 || active.fade_weight >= 1.0f) {
    m.count = 0;
  }
  m.stack[m.count++] = active;
  m.last_tick = tick;
  if (transition >= 0 && active.fade_weight >= 1.0f && num_finished_ < finished_.size()) {
    finished_[num_finished_++] = &slot_def.transition_labels[transition];
  }
  EmitEvents(slot, m.stack[m.count - 1], 0.0, 0.0, true, tick, 1);
  const int child = slot_def.child_slot[state];
  if (child >= 0) ResetMachine(child, tick);
}

void GraphInstance::StepMachine(int slot, int64_t tick, int ticks) {
  const GraphDef& g = *graph_;
  const MachineSlotDef& slot_def = g.machine_slots[slot];
  MachineState& m = machines_[slot];
  if (m.last_tick == -1) {  // a root machine's first tick: entered now, nothing to advance
    m.last_tick = tick;
    EmitEvents(slot, m.stack[0], 0.0, 0.0, true, tick, 1);
    const int child = slot_def.child_slot[m.stack[0].state];
    if (child >= 0) ResetMachine(child, tick);
  } else if (m.last_tick < tick) {
    const int elapsed_ticks = static_cast<int>(std::min<int64_t>(tick - m.last_tick, 1 << 30));
    for (int i = 0; i < m.count; ++i) AdvanceActive(slot, m.stack[i], tick, elapsed_ticks);
    m.last_tick = tick;
    // The newest completed fade settles the machine: everything below it is gone.
    for (int i = m.count - 1; i >= 1; --i) {
      if (m.stack[i].fade_weight < 1.0f) continue;
      if (num_finished_ < finished_.size()) {
        finished_[num_finished_++] = &slot_def.transition_labels[m.stack[i].transition];
      }
      for (int j = i; j < m.count; ++j) m.stack[j - i] = m.stack[j];
      m.count -= i;
      break;
    }
  }
  while (transitions_this_tick_[slot] < g.max_transitions_per_tick &&
         EvaluateTransitions(slot, tick)) {
    ++transitions_this_tick_[slot];
  }
  // Nested machines below every active state (a state entered this tick was reset already).
  for (int i = 0; i < m.count; ++i) {
    const int child = slot_def.child_slot[m.stack[i].state];
    if (child >= 0) StepMachine(child, tick, ticks);
  }
}

void GraphInstance::AdvanceActive(int slot, ActiveState& active, int64_t tick, int ticks) {
  const GraphDef& g = *graph_;
  const MachineDef& machine = g.machines[g.machine_slots[slot].machine];
  const double seconds = g.dt * ticks;
  const double from = active.phase;
  active.prev_phase = from;
  active.elapsed += seconds;
  active.phase += PhaseRate(machine.states[active.state]) * seconds;
  if (active.fade_duration > 0.0 && active.fade_weight < 1.0f) {
    active.fade_elapsed += seconds;
    const double u = std::min(1.0, active.fade_elapsed / active.fade_duration);
    const TransitionDef& tr = machine.transitions[active.transition];
    double w = u;
    switch (tr.curve) {
      case Curve::kLinear:
        w = u;
        break;
      case Curve::kSmoothStep:
        w = u * u * (3.0 - 2.0 * u);
        break;
      case Curve::kEaseIn:
        w = u * u;
        break;
      case Curve::kEaseOut:
        w = 1.0 - (1.0 - u) * (1.0 - u);
        break;
    }
    active.fade_weight = u >= 1.0 ? 1.0f : static_cast<float>(w);
  }
  EmitEvents(slot, active, from, active.phase, false, tick, ticks);
}

// Takes the first transition (priority, then declaration order) out of the top state whose
// exit time has passed and whose condition holds, if the running fade allows interruption.
bool GraphInstance::EvaluateTransitions(int slot, int64_t tick) {
  const GraphDef& g = *graph_;
  const MachineDef& machine = g.machines[g.machine_slots[slot].machine];
  MachineState& m = machines_[slot];
  const ActiveState& top = m.stack[m.count - 1];
  const TransitionDef* running =
      m.count > 1 && top.transition >= 0 ? &machine.transitions[top.transition] : nullptr;
  if (running == nullptr) InertialRunning(slot, tick, &running);
  if (running != nullptr && running->interrupt == Interrupt::kNone) return false;
  for (size_t t = 0; t < machine.transitions.size(); ++t) {
    const TransitionDef& tr = machine.transitions[t];
    if (!tr.from[top.state]) continue;
    if (tr.to == top.state && !tr.from_explicit_self) continue;
    if (running != nullptr && running->interrupt == Interrupt::kHigherPriority &&
        tr.priority <= running->priority) {
      continue;
    }
    // Times accumulate tick by tick in doubles; an exit time reached up to that rounding counts.
    constexpr double kTimeTolerance = 1e-9;
    if (tr.exit_normalized >= 0.0 && top.phase + kTimeTolerance < tr.exit_normalized) continue;
    if (tr.exit_seconds >= 0.0 && top.elapsed + kTimeTolerance < tr.exit_seconds) continue;
    uint64_t consumed = 0;
    if (!tr.when.empty() && !tr.when.EvaluateBool(Context(&top, &consumed))) continue;
    // Stack full: a crossfade waits (a cut or an inertializing transition settles the stack).
    if (m.count == kMaxActiveStates && tr.duration > 0.0 && tr.mode == TransitionMode::kCrossfade) {
      return false;
    }
    pending_triggers_ &= ~consumed;
    if (num_started_ < started_.size()) {
      started_[num_started_++] = &g.machine_slots[slot].transition_labels[t];
    }
    EnterState(slot, tr.to, static_cast<int>(t), tick);
    return true;
  }
  return false;
}

// Events of the clip that leads the state (a clip state's clip, a blend space's heaviest
// sample), for every crossing while its phase moved over (from, to] during `ticks` ticks ending
// at `tick`. A crossing at fraction f of the step happened at tick - ticks + f * ticks.
void GraphInstance::EmitEvents(int slot, const ActiveState& active, double from_phase,
                               double to_phase, bool include_from, int64_t tick, int ticks) {
  const GraphDef& g = *graph_;
  const StateDef& state = g.machines[g.machine_slots[slot].machine].states[active.state];
  const Motion& motion = state.motion;
  int clip_index = -1;
  bool marker_sync = false;
  if (motion.kind == MotionKind::kClip) {
    clip_index = motion.clip;
  } else if (motion.kind == MotionKind::kBlend1D || motion.kind == MotionKind::kBlend2D) {
    clip_index = motion.samples[BlendWeights(motion)].clip;
    marker_sync = motion.marker_sync;
  }
  if (clip_index < 0) return;
  const ClipDef& clip = g.clips[clip_index];
  if (clip.events.empty()) return;
  if (include_from) {
    from_phase = active.phase;
    to_phase = active.phase;
  }
  const double from = PhaseToClipCycles(clip, marker_sync, from_phase) + clip.cycle_offset;
  const double to = PhaseToClipCycles(clip, marker_sync, to_phase) + clip.cycle_offset;
  const double span = to_phase - from_phase;
  const uint32_t layer = static_cast<uint32_t>(g.machine_slots[slot].layer);
  for (const EventDef& event : clip.events) {
    const int room = static_cast<int>(events_.size() - num_events_);
    dropped_events_ +=
        ForEachCrossing(clip.loop, event.at, from, to, include_from, room, [&](double cycles) {
          double f = 1.0;
          if (span > 0.0) {
            const double p = ClipCyclesToPhase(clip, marker_sync, cycles - clip.cycle_offset);
            f = std::clamp((p - from_phase) / span, 0.0, 1.0);
          }
          if (include_from) f = 0.0;
          double at = static_cast<double>(tick - ticks) + f * ticks + (include_from ? ticks : 0);
          // Crossings that land on a tick boundary up to accumulated rounding belong to that tick.
          if (std::fabs(at - std::round(at)) < 1e-9) at = std::round(at);
          GraphEvent& e = events_[num_events_++];
          e.name = &event.name;
          e.tick = static_cast<int64_t>(std::floor(at));
          e.sub_tick = static_cast<float>(at - std::floor(at));
          if (e.sub_tick >= 1.0f) {  // float rounding of a fraction just below 1
            e.sub_tick = 0.0f;
            ++e.tick;
          }
          e.source = layer << 20 | static_cast<uint32_t>(event.source & 0xFFFFF);
        });
  }
}

void GraphInstance::SortEvents() {
  // Insertion sort: stable, allocation-free, and event counts per tick are small.
  for (size_t i = 1; i < num_events_; ++i) {
    const GraphEvent e = events_[i];
    size_t j = i;
    auto before = [](const GraphEvent& a, const GraphEvent& b) {
      if (a.tick != b.tick) return a.tick < b.tick;
      if (a.sub_tick != b.sub_tick) return a.sub_tick < b.sub_tick;
      return a.source < b.source;
    };
    while (j > 0 && before(e, events_[j - 1])) {
      events_[j] = events_[j - 1];
      --j;
    }
    events_[j] = e;
  }
}

}  // namespace posecast::graph
