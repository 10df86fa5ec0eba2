// One running graph for one entity. Every buffer is sized in the constructor; Tick/Advance,
// SetParam and Fire never allocate. The whole mutable state is plain data (parameters,
// trigger ages, machine stacks) so it can be snapshotted later. Semantics: anim/README.md.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "anim/blending_job.h"
#include "anim/graph/graph_def.h"
#include "anim/sampling_job.h"
#include "anim/transform.h"

namespace posecast::graph {

// One entry of a machine's active stack: entry 0 is the settled state, entry i > 0 fades in
// over everything below it.
struct ActiveState {
  int16_t state = 0;
  int16_t transition = -1;  // sorted transition index that entered it (-1: entry state)
  double elapsed = 0.0;     // seconds since entered (state_time())
  double phase = 0.0;       // unwrapped normalised time (normalized_time())
  double fade_elapsed = 0.0;
  double fade_duration = 0.0;
  float fade_weight = 1.0f;  // curve(fade_elapsed / fade_duration)
  // Not state (not snapshotted): the phase before this tick's advance, so root motion covers
  // (prev_phase, phase]; set by every advance and on entering.
  double prev_phase = 0.0;
};

struct MachineState {
  ActiveState stack[kMaxActiveStates];
  int count = 0;
  int64_t last_tick = 0;  // tick at which it was last stepped or (re)entered
};

// Inertialization state of one machine slot that has inertializing transitions. The slot's last
// two outputs give the output velocity when a transition fires; the offset from that output to
// the new state then decays as a quintic (anim/README.md, "Inertialization"). Buffers are sized
// in the constructor (one entry per skeleton slot; offsets hold rotation, translation pairs).
struct InertialState {
  enum Phase : uint8_t { kIdle, kExtrapolating, kDecaying };
  uint8_t phase = kIdle;
  int16_t transition = -1;         // sorted index of the inertializing transition that is running
  int64_t fire_tick = -1;          // tick it fired
  int64_t out_tick[2] = {-1, -1};  // ticks of out[0] (last output) and out[1] (the one before)
  int64_t target_tick = -1;        // tick of `target` (kExtrapolating)
  double duration = 0.0;           // transition duration, from the fire tick
  double elapsed = 0.0;            // seconds since the fire tick
  double length = 0.0;             // quintic length (kDecaying)
  double tau = 0.0;                // seconds into the quintic
  std::vector<anim::Transform> out[2];
  std::vector<anim::Transform> target;  // the new state's pose on the fire tick
  std::vector<glm::vec3> x0, v0;        // offset and its velocity at tau 0, per slot (r, t)
  // Root motion through the transition: the slot's last output root velocity (per second) and,
  // from the fire tick, the old minus the new velocity, which decays like a pose offset.
  anim::RootDelta root_velocity;
  anim::RootDelta root_offset;
  // Not state (not snapshotted): the request made by this tick's transition, the tick last
  // evaluated (a slot evaluated twice in one tick gives the same output).
  int64_t request_tick = -1;
  int16_t request_transition = -1;
  int64_t eval_tick = -1;
  int64_t root_eval_tick = -1;
  anim::RootDelta root_out;  // root motion output on root_eval_tick
};

struct GraphEvent {
  const std::string* name = nullptr;  // owned by the GraphDef
  int64_t tick = 0;
  float sub_tick = 0.0f;  // [0, 1)
  uint32_t source = 0;    // layer * 2^20 + event declaration index
};

struct ReportedState {
  const std::string* name = nullptr;
  float weight = 0.0f;
};

struct LayerReport {
  float weight = 0.0f;
  std::span<const ReportedState> states;
};

enum class SetStatus : uint8_t { kOk, kClamped, kWrongType, kUnknown };

// A direct joint override from outside the graph (control messages, controller bindings).
// Applied after the blend tree and procedural channels, before IK nodes: the joint's local (or
// model-space, converted to local against the current parent) rotation -- and translation when
// has_translation -- is slerped/lerped toward the override by weight * the graph's override mask
// weight for that joint (default: every joint, weight 1). `joint` is a skeleton slot index (the
// index into skeleton.names / parents).
struct JointOverride {
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};  // GLM order w,x,y,z in the constructor
  glm::vec3 translation{0.0f};
  bool has_translation = false;
  bool model_space = false;
  float weight = 1.0f;  // [0,1], clamped (kClamped)
};

class GraphInstance {
 public:
  explicit GraphInstance(std::shared_ptr<const GraphDef> graph);

  const GraphDef& graph() const { return *graph_; }

  // Inputs, applied at the next tick. Values outside a parameter's range are clamped (kClamped).
  // Enum values are indices; bools are 0/1 in Value::i.
  SetStatus SetParam(int param, Value value);
  SetStatus SetFloat(int param, float value);
  // Fires a trigger (re-firing a pending one restarts its age).
  SetStatus Fire(int param);

  // Joint overrides (see JointOverride); take effect at the next tick and stay until cleared.
  // kUnknown: bad joint index; kClamped: weight outside [0, 1] or not finite (0), or a
  // non-finite/zero rotation (identity) or translation (not applied).
  SetStatus SetJointOverride(int joint, const JointOverride& value);
  void ClearJointOverride(int joint);
  void ClearJointOverrides();
  bool has_joint_override(int joint) const;

  // IK / look-at target input slots, declared by name in the graph ([[ik]] target.slot).
  // Targets are in the entity's model space. While a slot is set, every node naming it aims at
  // that point with its weight multiplied by `weight`; cleared, the node goes back to its
  // declared source (param / joint / point), or is off without one.
  // SetTarget: kUnknown for a bad slot; kWrongType for a non-finite target (ignored); kClamped
  // when the weight was outside [0, 1] (NaN: 0) or a coordinate beyond +-1e5 (clamped).
  int FindTarget(std::string_view name) const;  // -1 if the graph declares no such slot
  SetStatus SetTarget(int slot, const glm::vec3& model_target, float weight = 1.0f);
  void ClearTarget(int slot);
  int num_targets() const { return static_cast<int>(graph_->target_slots.size()); }
  const std::string& target_name(int slot) const { return graph_->target_slots[slot]; }
  bool target_set(int slot) const { return target_slots_[slot].set != 0; }

  // Evaluates the next tick. Advance(n) evaluates the tick n ticks later, as if the n - 1 ticks
  // in between were skipped: time moves by n ticks in one step, events keep their exact ticks.
  void Tick() { Advance(1); }
  void Advance(int ticks);

  // Index of the tick last evaluated (-1 before the first).
  int64_t tick() const { return next_tick_ - 1; }
  std::span<const glm::mat4> palette() const { return palette_; }
  std::span<const anim::Transform> local_pose() const;
  std::span<const GraphEvent> events() const { return {events_.data(), num_events_}; }
  int dropped_events() const { return dropped_events_; }
  std::span<const std::string* const> started() const { return {started_.data(), num_started_}; }
  std::span<const std::string* const> finished() const { return {finished_.data(), num_finished_}; }
  LayerReport layer_report(int layer) const;
  const Value& param_value(int param) const { return values_[param]; }
  // The value last set, which smoothing moves param_value towards (what a state file keeps).
  const Value& param_target(int param) const { return targets_[param]; }
  bool trigger_pending(int param) const;
  // Null for machine slots without inertializing transitions.
  const InertialState* inertial_state(int slot) const {
    return inertial_index_[slot] < 0 ? nullptr : &inertial_[inertial_index_[slot]];
  }
  const MachineState& machine_state(int slot) const { return machines_[slot]; }
  // What IK node `node` ([[ik]] declaration order) did on the last tick.
  struct IkReport {
    bool active = false;  // had a target and a weight > 0
    float weight = 0.0f;  // effective weight (node weight x slot weight)
    glm::vec3 target{0.0f};
    bool reached = false;  // two_bone / chain: the end within tolerance; aim: aligned
    int iterations = 0;    // chain
  };
  const IkReport& ik_report(int node) const { return ik_reports_[node]; }

  // Root motion of the last tick (anim/README.md, "Root motion"): the blended delta in the
  // entity's frame at the start of the tick, and the placement it has accumulated (world
  // frame: starts at the origin facing +Z; SetPlacement moves or turns it, e.g. a demo wander
  // or a teleport). Zero / unchanged when the graph declares no [root_motion].
  const anim::RootDelta& root_motion() const { return root_motion_; }
  const anim::RootPlacement& placement() const { return placement_; }
  // kClamped (and ignored) for a non-finite placement.
  SetStatus SetPlacement(const anim::RootPlacement& placement);

  // Jobs of the last tick that refused their input (0 normally): a sampling or blending job
  // whose weight or time an expression made NaN (its pose falls back to the rest pose), a
  // palette whose mesh node a clip scaled to zero (the last palette stays).
  int failed_jobs() const { return failed_jobs_; }

  // FNV-1a 64 over the palette: per joint in skin order, its 3x4 (top three rows of each column,
  // column by column) as float32 little-endian bytes.
  uint64_t PoseHash() const;

  // The whole runtime state (tick, parameters with smoothing state, trigger ages, machine
  // stacks) as a versioned byte string; format and guarantees in anim/graph/snapshot.h.
  // Allocates: call between ticks, not inside them.
  std::string Snapshot() const;
  // Replaces the runtime state with a Snapshot() of an instance of the same graph and rig.
  // The bytes are untrusted: on any problem returns false with *error set and leaves this
  // instance unchanged. The next Tick() continues exactly as the snapshotted instance would.
  bool Restore(std::string_view bytes, std::string* error);

 private:
  void SmoothParams();
  void Inertialize(int slot, std::span<anim::Transform> pose);
  void InertializeRoot(int slot, anim::RootDelta& root);  // after Inertialize, same tick
  anim::RootDelta ClipRoot(int clip, double from_cycles, double to_cycles);
  anim::RootDelta StateRoot(const Motion& motion, const ActiveState& active);
  double MatchSpeedRate(const StateDef& state);
  void ApplyChannels(std::span<anim::Transform> pose);
  bool InertialRunning(int slot, int64_t tick, const TransitionDef** running) const;
  void EvaluatePose();
  bool PassesThrough(int slot) const;
  void ApplyJointOverrides(std::span<anim::Transform> pose);
  void InitIk();                                  // graph_ik.cc: sizes the IK buffers (constructor)
  void ApplyIk(std::span<anim::Transform> pose);  // graph_ik.cc; models_ must be FK of pose
  bool ResolvePoint(const IkPointSource& source, glm::vec3* out) const;
  void StepMachine(int slot, int64_t tick, int ticks);
  void AdvanceActive(int slot, ActiveState& active, int64_t tick, int ticks);
  double PhaseRate(const StateDef& state);
  void EnterState(int slot, int state, int transition, int64_t tick);
  void ResetMachine(int slot, int64_t tick);
  bool EvaluateTransitions(int slot, int64_t tick);
  void EmitEvents(int slot, const ActiveState& active, double from_phase, double to_phase,
                  bool include_from, int64_t tick, int ticks);
  // `root` (null: the graph has no root motion) receives the output's root motion; an empty
  // state passes `underlay_root` on as it passes the underlay.
  void EvaluateMachinePose(int slot, std::span<const anim::Transform> underlay,
                           std::span<anim::Transform> out, int scratch,
                           const anim::RootDelta& underlay_root, anim::RootDelta* root);
  void EvaluateStatePose(int slot, const ActiveState& active,
                         std::span<const anim::Transform> underlay, std::span<anim::Transform> out,
                         int scratch, const anim::RootDelta& underlay_root, anim::RootDelta* root);
  void SampleClip(int clip, double cycles, std::span<anim::Transform> out);
  void FailedJob(std::span<anim::Transform> out);  // counts it; out = the rest pose
  int BlendWeights(const Motion& motion);
  void ReportMachine(int slot, float weight, int layer);
  void SortEvents();
  std::span<anim::Transform> Buffer(int index);
  EvalContext Context(const ActiveState* active, uint64_t* consumed) const;

  std::shared_ptr<const GraphDef> graph_;
  const anim::Skeleton* skeleton_;
  int64_t next_tick_ = 0;

  std::vector<Value> values_;   // smoothed values read by expressions
  std::vector<Value> targets_;  // last values set
  uint64_t pending_triggers_ = 0;
  std::vector<int32_t> trigger_age_;  // per trigger bit
  std::vector<int> trigger_ttl_;      // per trigger bit
  std::vector<MachineState> machines_;
  std::vector<int> transitions_this_tick_;  // per machine slot
  std::vector<int> inertial_index_;         // per machine slot: index into inertial_, or -1
  std::vector<InertialState> inertial_;
  int advance_ticks_ = 1;                 // ticks covered by the Advance being evaluated
  std::vector<JointOverride> overrides_;  // per skeleton slot
  std::vector<uint8_t> override_set_;     // per skeleton slot: 1 when overrides_[s] applies
  struct TargetSlot {
    glm::vec3 target{0.0f};
    float weight = 0.0f;
    uint8_t set = 0;
  };
  std::vector<TargetSlot> target_slots_;   // per GraphDef::target_slots
  std::vector<glm::quat> ik_warm_;         // chain nodes' last full-weight solutions
  std::vector<IkReport> ik_reports_;       // per IK node
  std::vector<glm::mat4> ik_joints_;       // scratch: one chain's model matrices
  std::vector<glm::quat> ik_corrections_;  // scratch: one chain's corrections

  std::vector<anim::Transform> pose_pool_;       // graph.pose_buffers poses
  std::vector<anim::SamplingContext> sampling_;  // per ClipDef
  std::vector<float> blend_weights_;
  std::vector<anim::BlendLayer> blend_layers_;  // blend-space inputs
  std::vector<glm::mat4> models_;
  std::vector<glm::mat4> palette_;
  int failed_jobs_ = 0;
  anim::RootDelta root_motion_;
  anim::RootPlacement placement_;

  std::vector<GraphEvent> events_;
  size_t num_events_ = 0;
  int dropped_events_ = 0;
  std::vector<const std::string*> started_, finished_;
  size_t num_started_ = 0, num_finished_ = 0;
  std::vector<float> layer_weights_;
  std::vector<ReportedState> reported_;  // all layers, fixed ranges
  std::vector<size_t> report_begin_, report_count_;
};

}  // namespace posecast::graph
