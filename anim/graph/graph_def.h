// A loaded, validated, rig-bound animation graph (immutable; shared by every instance).
// Built only by LoadGraph (graph_loader.h); the semantics are written down in anim/README.md.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "anim/clip.h"
#include "anim/graph/expression.h"
#include "anim/root_motion.h"
#include "anim/skeleton.h"

namespace posecast::graph {

inline constexpr int kMaxTriggers = 64;       // triggers are bits of one uint64
inline constexpr int kMaxActiveStates = 4;    // per machine: 1 settled + up to 3 crossfades
inline constexpr int kMaxEventsPerTick = 64;  // further events of one tick are counted, dropped
inline constexpr int kMaxTransitionsPerTickLimit = 8;

// A rig the graph is bound to: one skeleton (one skin) and its clips.
struct Rig {
  anim::Skeleton skeleton;
  std::vector<anim::Clip> clips;
};

struct ParamDef {
  ParamSignature signature;
  Value default_value;
  bool has_range = false;
  float min = 0.0f, max = 0.0f;  // float, int, vec2 and vec3 (per component)
  float smooth_seconds = 0.0f;   // float/vec2/vec3 half-life; 0 = no smoothing
  float smooth_alpha = 1.0f;     // 1 - 2^(-dt / half-life), fixed at load
  int ttl_ticks = 0;             // trigger: ticks an unconsumed trigger stays pending
};

enum class LoopMode : uint8_t { kOnce, kRepeat, kPingPong };

struct EventDef {
  std::string name;
  double at = 0.0;  // normalised clip time [0, 1]
  int source = 0;   // global declaration order of the event (sort key)
};

struct ClipDef {
  std::string name;  // the graph's own id
  int rig_clip = 0;  // index into Rig::clips
  float speed = 1.0f;
  LoopMode loop = LoopMode::kRepeat;
  double cycle_offset = 0.0;         // normalised
  std::vector<double> sync_markers;  // normalised, strictly increasing, in [0, 1)
  std::vector<EventDef> events;
  double duration = 0.0;  // seconds on the file timeline (> 0)
  float start_time = 0.0f;
  // Root motion (GraphDef::root_motion): m/s along +Z at playback speed 1 when synthesised;
  // the root joint's tracks when extracted; either way the motion of one whole cycle.
  float root_speed = 0.0f;
  int root_translation_track = -1, root_rotation_track = -1;
  anim::RootDelta root_cycle;
};

enum class MotionKind : uint8_t { kEmpty, kClip, kBlend1D, kBlend2D, kMachine };

struct BlendSample {
  int clip = 0;
  float at[2] = {0.0f, 0.0f};
};

struct Motion {
  MotionKind kind = MotionKind::kEmpty;
  int clip = -1;                              // kClip
  Expression axis;                            // kBlend1D: float; kBlend2D: vec2
  std::vector<BlendSample> samples;           // kBlend1D: sorted by at[0]
  std::vector<std::array<int, 3>> triangles;  // kBlend2D: Delaunay triangulation of samples
  bool marker_sync = false;                   // every sample's clip has the same number of markers
  int machine = -1;                           // kMachine
  bool loops = true;  // false when every clip is kOnce (normalised time ends)
};

struct StateDef {
  std::string name;
  std::vector<std::string> tags;
  Motion motion;
  float speed = 1.0f;
  // Float expression (m/s) or empty: the playback rate is set so that the state's root motion
  // moves at this speed (anim/README.md, "Root motion").
  Expression match_speed;
};

enum class Curve : uint8_t { kLinear, kSmoothStep, kEaseIn, kEaseOut };
enum class Interrupt : uint8_t { kNone, kAny, kHigherPriority };
// kInertialize: the target enters at full weight and the offset from the previous output decays
// over the duration (anim/README.md, "Inertialization").
enum class TransitionMode : uint8_t { kCrossfade, kInertialize };

struct TransitionDef {
  std::string name;        // "<from>-><to>" unless named
  std::vector<bool> from;  // per state of the machine
  bool from_explicit_self = false;
  int to = 0;
  Expression when;                // empty = true
  double exit_normalized = -1.0;  // < 0: none
  double exit_seconds = -1.0;     // < 0: none
  double duration = 0.0;          // seconds
  Curve curve = Curve::kLinear;
  TransitionMode mode = TransitionMode::kCrossfade;
  Interrupt interrupt = Interrupt::kAny;
  int priority = 0;
  int declaration = 0;
};

struct MachineDef {
  std::string name;
  std::vector<StateDef> states;
  int entry = 0;
  std::vector<TransitionDef> transitions;  // sorted: priority high first, then declaration
};

// A procedural channel ([[channels]] in the file): a joint's local rotation (axis, angle
// expression in radians) and/or translation (three float expressions), evaluated from the
// parameters every tick after the layers and before joint overrides (anim/README.md).
enum class ChannelBase : uint8_t { kRest, kPose, kNone };
struct ChannelDef {
  int slot = 0;  // skeleton slot
  ChannelBase base = ChannelBase::kRest;  // what the rotation / translation is applied to
  bool has_rotation = false;
  glm::vec3 axis{0.0f, 0.0f, 1.0f};  // unit
  Expression angle;                  // float, radians
  bool has_translation = false;
  Expression translation[3];  // float, metres
  Expression weight;          // float, clamped to [0, 1] each tick
};

struct LayerDef {
  std::string name;
  int machine = 0;
  bool additive = false;
  Expression weight;        // float, clamped to [0, 1] each tick
  std::vector<float> mask;  // per skeleton slot; empty = 1 everywhere
};

// Machines are instantiated as a tree: every layer's root machine, and every state whose motion
// is a nested machine, gets its own runtime machine slot, numbered depth-first.
struct MachineSlotDef {
  int machine = 0;
  int parent_slot = -1;
  std::vector<int> child_slot;  // per state: slot of its nested machine, or -1
  int layer = 0;
  // Names used in reports: states "outer/inner" below a layer's root machine, transitions
  // "<layer>:<outer state>/<transition name>" (the prefix only for nested machines).
  std::vector<std::string> state_labels;       // per state
  std::vector<std::string> transition_labels;  // per transition (sorted order)
  int report_capacity = 1;                     // leaf states this slot can report at once
};

// IK post-processing nodes ([[ik]] in the file; anim/README.md, "IK nodes"), run in declaration
// order on the blended pose before FK output.
enum class IkKind : uint8_t { kTwoBone, kAim, kChain };

// Where a node's target (or a two-bone pole) comes from while its input slot is not set.
struct IkPointSource {
  enum class Kind : uint8_t { kNone, kConstant, kParam, kJoint };
  Kind kind = Kind::kNone;
  int param = -1;              // kParam: a vec2 or vec3 parameter
  int axis_u = 0, axis_v = 1;  // vec2: the model axes that take (x, y)
  int joint = -1;              // kJoint: skeleton slot
  // kConstant: the point; kParam: added in model space; kJoint: in the joint's own frame.
  glm::vec3 offset{0.0f};
};

struct IkNodeDef {
  std::string name;
  IkKind kind = IkKind::kAim;
  int slot = -1;  // target input slot (GraphDef::target_slots) or -1
  IkPointSource target;
  IkPointSource pole;  // two_bone; kNone: the mid joint itself (keeps the current bend plane)
  Expression weight;   // float, clamped to [0, 1] each tick
  // two_bone: start, mid, end; aim: the joint; chain: every slot from start down to end.
  std::vector<int16_t> joints;
  glm::vec3 forward{0.0f, 0.0f, 1.0f};  // aim: joint-local axis turned onto the target
  float max_angle = 3.14159265f;        // aim: radians
  float soften = 1.0f;                  // two_bone
  int max_iterations = 24;              // chain
  float tolerance = 1e-4f;              // chain: relative to the chain length
  float damping = 0.05f;                // chain: relative to the chain length
  bool warm_start = true;               // chain
  int warm_offset = 0;  // chain: first of its joints.size() - 1 warm-start quaternions
  std::vector<int16_t> update_slots;  // joints[0] and its subtree, ascending: FK redone after
};

// Where an instance's root motion comes from ([root_motion] in the file).
struct RootMotionDef {
  enum class Source : uint8_t { kNone, kJoint, kSpeed };
  Source source = Source::kNone;
  int slot = -1;  // kJoint: the skeleton slot whose horizontal motion is extracted
};

struct GraphDef {
  std::string source_label;  // file name used in messages
  int tick_hz = 60;
  double dt = 1.0 / 60.0;
  int max_transitions_per_tick = 1;
  std::vector<ParamDef> params;
  std::vector<ClipDef> clips;
  std::vector<MachineDef> machines;
  std::vector<LayerDef> layers;
  std::vector<MachineSlotDef> machine_slots;
  std::vector<int> layer_slot;  // machine slot of each layer's root
  std::vector<ChannelDef> channels;  // in declaration order
  int pose_buffers = 0;         // scratch poses an instance needs (computed at load)
  // Joint overrides (GraphInstance::SetJointOverride): weight per skeleton slot from the mask
  // named by the top-level `override_mask`; empty = every joint may be overridden at weight 1.
  std::vector<float> override_mask;
  std::vector<IkNodeDef> ik;
  std::vector<std::string> target_slots;  // named IK target inputs (GraphInstance::SetTarget)
  int ik_warm_quats = 0;                  // warm-start quaternions of every chain node
  int ik_max_chain = 0;                   // most joints in one chain node (scratch size)
  RootMotionDef root_motion;
  std::shared_ptr<const Rig> rig;

  int FindParam(std::string_view name) const;
};

}  // namespace posecast::graph
