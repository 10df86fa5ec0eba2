// Procedural clips of the default character, each driven by one clock in seconds.
//
// Locomotion convention: walk and run carry root motion. Everything below the root is posed in
// place (while a foot is in contact, extras.contacts, it slides backward at exactly the clip's
// extras.speed_mps relative to the root), and the root joint translates forward (+Z) at that
// speed, so in the clip's own space the planted foot stays on its contact point. A graph
// extracts the root's motion ([root_motion] joint = "root") to move the entity instead; a player
// that ignores it sees the character walk one cycle forward and jump back. Legs are solved by
// two-bone IK per key.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>

#include "anim/default_rig/det_math.h"
#include "anim/default_rig/raw_character.h"

namespace posecast::default_rig {
namespace {

using glm::dquat;
using glm::dvec3;

int FindJoint(const RawCharacter& c, const std::string& name) {
  for (size_t j = 0; j < c.joints.size(); ++j) {
    if (c.joints[j].name == name) return static_cast<int>(j);
  }
  return -1;
}

// Builds one pose: world-axis rotation deltas per joint (applied on top of the inherited
// parent frame), a pelvis offset, and world rotations forced by the leg IK.
class Poser {
 public:
  explicit Poser(const RawCharacter& c) : c_(c) {
    const size_t n = c.joints.size();
    delta_.resize(n);
    override_.resize(n);
    has_override_.resize(n);
    world_r_.resize(n);
    world_p_.resize(n);
    local_r_.resize(n);
    local_t_.resize(n);
    pelvis_ = FindJoint(c, "pelvis");
    Reset();
  }

  void Reset() {
    std::fill(delta_.begin(), delta_.end(), dquat(1, 0, 0, 0));
    std::fill(has_override_.begin(), has_override_.end(), false);
    pelvis_offset_ = dvec3(0.0);
  }

  // Rotates joint j (and so its subtree) by `q`, axes in world space, after earlier deltas.
  void Rotate(const std::string& joint, const dquat& q) {
    const size_t j = static_cast<size_t>(FindJoint(c_, joint));
    delta_[j] = q * delta_[j];
  }
  void SetPelvisOffset(const dvec3& offset) { pelvis_offset_ = offset; }
  // Forces joint's world rotation (its subtree follows) on the next Evaluate().
  void SetWorldRotation(const std::string& joint, const dquat& q) {
    const size_t j = static_cast<size_t>(FindJoint(c_, joint));
    override_[j] = q;
    has_override_[j] = true;
  }

  void Evaluate() {
    for (size_t j = 0; j < c_.joints.size(); ++j) {
      const RawJoint& joint = c_.joints[j];
      const dquat parent_r =
          joint.parent < 0 ? dquat(1, 0, 0, 0) : world_r_[static_cast<size_t>(joint.parent)];
      const dvec3 parent_p =
          joint.parent < 0 ? dvec3(0.0) : world_p_[static_cast<size_t>(joint.parent)];
      local_t_[j] = joint.translation;
      if (static_cast<int>(j) == pelvis_) local_t_[j] += glm::conjugate(parent_r) * pelvis_offset_;
      world_p_[j] = parent_p + parent_r * local_t_[j];
      world_r_[j] = has_override_[j] ? override_[j]
                                     : glm::normalize(delta_[j] * parent_r * joint.rotation);
      local_r_[j] = glm::normalize(glm::conjugate(parent_r) * world_r_[j]);
    }
  }

  // Two-bone IK: puts the ankle of `side` ("_l"/"_r") on `ankle`, the knee bending towards
  // `pole`, and gives the foot the world rotation `foot_rotation`. Needs Evaluate() first (it
  // reads the hip); call Evaluate() again afterwards. Returns |hip-ankle| / (thigh + calf)
  // before clamping, so callers can keep the leg from locking straight.
  double SolveLeg(const std::string& side, const dvec3& ankle, const dvec3& pole,
                  const dquat& foot_rotation) {
    const size_t thigh = static_cast<size_t>(FindJoint(c_, "thigh" + side));
    const size_t calf = static_cast<size_t>(FindJoint(c_, "calf" + side));
    const size_t foot = static_cast<size_t>(FindJoint(c_, "foot" + side));
    const double a = glm::length(c_.joints[calf].translation);
    const double b = glm::length(c_.joints[foot].translation);
    const dvec3 hip = world_p_[thigh];
    const dvec3 to_ankle = ankle - hip;
    const double reach = glm::length(to_ankle);
    const double ratio = reach / (a + b);
    const double d = std::clamp(reach, std::abs(a - b) + 1e-6, (a + b) * (1.0 - 1e-9));
    const dvec3 u = to_ankle / reach;
    const dvec3 p = glm::normalize(pole - glm::dot(pole, u) * u);
    const double cos_hip = (a * a + d * d - b * b) / (2.0 * a * d);
    const double sin_hip = std::sqrt(std::max(0.0, 1.0 - cos_hip * cos_hip));
    const dvec3 knee = hip + a * (cos_hip * u + sin_hip * p);
    const dvec3 reached = hip + d * u;
    override_[thigh] = dmath::BoneFrame(knee - hip, pole);
    override_[calf] = dmath::BoneFrame(reached - knee, pole);
    override_[foot] = foot_rotation;
    has_override_[thigh] = has_override_[calf] = has_override_[foot] = true;
    return ratio;
  }

  const dvec3& WorldPosition(const std::string& joint) const {
    return world_p_[static_cast<size_t>(FindJoint(c_, joint))];
  }
  double LegLength(const std::string& side) const {
    return glm::length(c_.joints[static_cast<size_t>(FindJoint(c_, "calf" + side))].translation) +
           glm::length(c_.joints[static_cast<size_t>(FindJoint(c_, "foot" + side))].translation);
  }
  const dquat& WorldRotation(const std::string& joint) const {
    return world_r_[static_cast<size_t>(FindJoint(c_, joint))];
  }
  const std::vector<dquat>& local_rotations() const { return local_r_; }
  const std::vector<dvec3>& local_translations() const { return local_t_; }

 private:
  const RawCharacter& c_;
  int pelvis_ = 1;
  std::vector<dquat> delta_;
  std::vector<dquat> override_;
  std::vector<bool> has_override_;
  dvec3 pelvis_offset_{0.0};
  std::vector<dquat> world_r_;
  std::vector<dvec3> world_p_;
  std::vector<dquat> local_r_;
  std::vector<dvec3> local_t_;
};

// Accumulates keys for a clip: which joints get rotation/translation channels, plus an
// optional morph weight channel on the mesh node.
class ClipRecorder {
 public:
  ClipRecorder(const RawCharacter& c, RawClip& clip, const std::vector<std::string>& rotated,
               const std::vector<std::string>& translated, bool morph)
      : clip_(clip) {
    for (const std::string& name : rotated) {
      rotated_.push_back(FindJoint(c, name));
      clip.channels.push_back({rotated_.back(), RawPath::kRotation, {}});
    }
    for (const std::string& name : translated) {
      translated_.push_back(FindJoint(c, name));
      clip.channels.push_back({translated_.back(), RawPath::kTranslation, {}});
    }
    if (morph) clip.channels.push_back({c.mesh_node, RawPath::kWeights, {}});
    previous_.resize(c.joints.size(), dquat(1, 0, 0, 0));
  }

  void Record(double time, const Poser& poser, double morph_weight) {
    clip_.times.push_back(static_cast<float>(time));
    size_t ch = 0;
    for (int j : rotated_) {
      const size_t js = static_cast<size_t>(j);
      const dquat q = dmath::SameHemisphere(poser.local_rotations()[js], previous_[js]);
      previous_[js] = q;
      std::vector<float>& v = clip_.channels[ch++].values;
      v.insert(v.end(), {static_cast<float>(q.x), static_cast<float>(q.y),
                         static_cast<float>(q.z), static_cast<float>(q.w)});
    }
    for (int j : translated_) {
      const dvec3& t = poser.local_translations()[static_cast<size_t>(j)];
      std::vector<float>& v = clip_.channels[ch++].values;
      v.insert(v.end(), {static_cast<float>(t.x), static_cast<float>(t.y),
                         static_cast<float>(t.z)});
    }
    if (ch < clip_.channels.size()) {
      clip_.channels[ch].values.push_back(static_cast<float>(morph_weight));
    }
  }

  // Seamless loop: the key at t = duration repeats the first key exactly.
  void CloseLoop(double duration) {
    clip_.times.push_back(static_cast<float>(duration));
    for (RawChannel& ch : clip_.channels) {
      const size_t width = ch.values.size() / (clip_.times.size() - 1);
      for (size_t i = 0; i < width; ++i) ch.values.push_back(ch.values[i]);
    }
    clip_.duration = duration;
  }

 private:
  RawClip& clip_;
  std::vector<int> rotated_;
  std::vector<int> translated_;
  std::vector<dquat> previous_;
};

std::vector<std::string> AllJointsBut(const RawCharacter& c, const std::string& skip) {
  std::vector<std::string> names;
  for (const RawJoint& j : c.joints) {
    if (j.name != skip) names.push_back(j.name);
  }
  return names;
}

// Legs never stretch beyond this fraction of thigh + calf (a locked knee makes IK singular).
constexpr double kMaxExtension = 0.99;

// Arms hanging closer to the body than the A-pose (world-axis rotation about Z).
constexpr double kArmsDown = 0.47;

// ---- idle: breathing (spine, chest, clavicles, morph) and a slow weight shift. ----
RawClip Idle(const RawCharacter& c) {
  constexpr double kPeriod = 4.0;
  constexpr int kKeys = 120;  // 30 Hz
  RawClip clip;
  clip.name = "idle";
  ClipRecorder rec(c, clip, AllJointsBut(c, "root"), {"pelvis"}, true);
  Poser poser(c);
  for (int k = 0; k < kKeys; ++k) {
    const double t = kPeriod * k / kKeys;
    const double phase = dmath::kTwoPi * t / kPeriod;
    const double breath = 0.5 * (1.0 - dmath::Cos(phase));  // 0 exhaled .. 1 inhaled
    poser.Reset();
    poser.SetPelvisOffset(dvec3(0.008 * dmath::Sin(phase), -0.02 - 0.003 * breath, 0.0));
    poser.Rotate("spine_01", dmath::RotX(-0.01 * breath));
    poser.Rotate("spine_02", dmath::RotX(-0.02 * breath));
    poser.Rotate("spine_03", dmath::RotX(-0.025 * breath));
    poser.Rotate("neck", dmath::RotX(0.03 * breath));
    poser.Rotate("head", dmath::RotX(0.025 * breath));
    poser.Rotate("clavicle_l", dmath::RotZ(0.04 * breath));
    poser.Rotate("clavicle_r", dmath::RotZ(-0.04 * breath));
    poser.Rotate("upperarm_l", dmath::RotZ(-kArmsDown + 0.02 * breath));
    poser.Rotate("upperarm_r", dmath::RotZ(kArmsDown - 0.02 * breath));
    poser.Rotate("lowerarm_l", dmath::RotX(-0.15));
    poser.Rotate("lowerarm_r", dmath::RotX(-0.15));
    poser.Evaluate();
    // Feet stay on their bind-pose spots.
    for (const std::string side : {"_l", "_r"}) {
      const RawJoint& foot = c.joints[static_cast<size_t>(FindJoint(c, "foot" + side))];
      poser.SolveLeg(side, foot.world_position, dvec3(0, 0, 1), foot.world_rotation);
    }
    poser.Evaluate();
    rec.Record(t, poser, breath);
  }
  rec.CloseLoop(kPeriod);
  return clip;
}

// ---- walk and run: a gait from a few parameters. ----
// Each foot's cycle: contact (the ball of the foot, joint toe_*, stays on one ground point; the
// whole foot is flat for the first flat_keys, then the heel rises about the ball until
// toe-off), then swing (the ball follows a cubic Hermite path back to the next touch-down while
// the foot levels out). The toes stay level throughout, bending at the ball.
struct Gait {
  const char* name;
  double speed;          // m/s
  double period;         // seconds per cycle (two steps)
  int keys;              // keys per cycle; even
  int stance_keys;       // keys of each foot's contact (stance fraction = stance_keys / keys)
  int flat_keys;         // keys of the contact with the heel down
  double toe_off_pitch;  // heel rise at toe-off, rad
  double lift;           // swing foot clearance, m
  double bob;            // pelvis vertical oscillation (twice per cycle), m
  double bob_low_phase;  // cycle phase of the lowest pelvis
  double sway;           // pelvis sideways oscillation, m
  double yaw;            // pelvis twist amplitude, rad
  double lean;           // forward lean, rad
  double arm_swing;      // rad
  double elbow;          // base elbow flexion, rad
  double elbow_swing;    // extra flexion when the arm is forward, rad
  double stance_center;  // ball of the foot ahead of the hip at mid-contact, m
};

struct FootState {
  dvec3 ankle;
  dquat foot_rotation;  // world
  bool contact = false;
};

// Foot of a leg whose cycle is shifted by `offset_keys`; `foot` and `toe` are its joints.
FootState FootAt(const Gait& g, int key, int offset_keys, const RawJoint& foot,
                 const RawJoint& toe) {
  const int q_keys = ((key - offset_keys) % g.keys + g.keys) % g.keys;
  const double q = static_cast<double>(q_keys) / g.keys;
  const double beta = static_cast<double>(g.stance_keys) / g.keys;
  const double stride = g.speed * beta * g.period;  // distance covered while in contact
  dvec3 ball = toe.world_position;
  double pitch = 0.0;
  FootState s;
  if (q_keys <= g.stance_keys) {
    s.contact = true;
    ball.z = g.stance_center + 0.5 * stride - g.speed * q * g.period;
    if (q_keys > g.flat_keys) {
      pitch = g.toe_off_pitch * dmath::SmoothStep(static_cast<double>(q_keys - g.flat_keys) /
                                                  (g.stance_keys - g.flat_keys));
    }
  } else {
    // Cubic Hermite from lift-off back to touch-down ahead, leaving and arriving at the
    // contact velocity so the path has no kink.
    const double u = (q - beta) / (1.0 - beta);
    const double z0 = g.stance_center - 0.5 * stride;
    const double z1 = g.stance_center + 0.5 * stride;
    const double m = -g.speed * (1.0 - beta) * g.period;
    const double u2 = u * u, u3 = u2 * u;
    ball.z = (2 * u3 - 3 * u2 + 1) * z0 + (u3 - 2 * u2 + u) * m + (-2 * u3 + 3 * u2) * z1 +
             (u3 - u2) * m;
    const double arch = 4.0 * u * (1.0 - u);
    ball.y += g.lift * arch * arch;
    pitch = g.toe_off_pitch * (1.0 - dmath::SmoothStep(u / 0.5));
  }
  // Heel up is a rotation about the ball's lateral (X) axis.
  const dquat heel_rise = dmath::RotX(pitch);
  s.ankle = ball + heel_rise * (foot.world_position - toe.world_position);
  s.foot_rotation = heel_rise * foot.world_rotation;
  return s;
}

// Poses the whole body for one key at pelvis height offset `drop`; returns the largest leg
// extension ratio of a foot in contact (see Poser::SolveLeg).
double PoseGait(const RawCharacter& c, const Gait& g, int key, double drop, Poser& poser) {
  const double p = static_cast<double>(key) / g.keys;
  const double cycle = dmath::kTwoPi * p;
  const double c1 = dmath::Cos(cycle);
  const double yaw = -g.yaw * c1;  // left hip forward when the left foot lands (p = 0)
  const double beta = static_cast<double>(g.stance_keys) / g.keys;
  poser.Reset();
  const double bob = 0.5 * g.bob * (1.0 - dmath::Cos(2.0 * dmath::kTwoPi * (p - g.bob_low_phase)));
  const double sway = g.sway * dmath::Cos(dmath::kTwoPi * (p - 0.5 * beta));
  poser.SetPelvisOffset(dvec3(sway, -drop + bob, 0.0));
  poser.Rotate("pelvis", dmath::RotX(g.lean));
  poser.Rotate("pelvis", dmath::RotY(yaw));
  poser.Rotate("spine_01", dmath::RotY(-0.5 * yaw));
  poser.Rotate("spine_02", dmath::RotY(-0.6 * yaw));
  poser.Rotate("spine_03", dmath::RotY(-0.7 * yaw));
  poser.Rotate("neck", dmath::RotY(0.4 * yaw));
  poser.Rotate("head", dmath::RotY(0.4 * yaw));
  poser.Rotate("neck", dmath::RotX(-0.5 * g.lean));
  poser.Rotate("head", dmath::RotX(-0.4 * g.lean));
  // Arms swing against the legs: the left arm is back when the left foot lands.
  const double swing = g.arm_swing * c1;
  poser.Rotate("upperarm_l", dmath::RotZ(-kArmsDown));
  poser.Rotate("upperarm_r", dmath::RotZ(kArmsDown));
  poser.Rotate("upperarm_l", dmath::RotX(swing));
  poser.Rotate("upperarm_r", dmath::RotX(-swing));
  poser.Rotate("lowerarm_l", dmath::RotX(-(g.elbow + g.elbow_swing * 0.5 * (1.0 - c1))));
  poser.Rotate("lowerarm_r", dmath::RotX(-(g.elbow + g.elbow_swing * 0.5 * (1.0 + c1))));
  poser.Evaluate();
  double worst = 0.0;
  const dvec3 pole = poser.WorldRotation("pelvis") * dvec3(0, 0, 1);
  for (int side = 0; side < 2; ++side) {
    const std::string sfx = side == 0 ? "_l" : "_r";
    const RawJoint& foot = c.joints[static_cast<size_t>(FindJoint(c, "foot" + sfx))];
    const RawJoint& toe = c.joints[static_cast<size_t>(FindJoint(c, "toe" + sfx))];
    FootState s = FootAt(g, key, side == 0 ? 0 : g.keys / 2, foot, toe);
    if (!s.contact) {
      // A foot in the air may fall short of its path: pull it in rather than lowering the
      // whole body (only contacts must be reached exactly).
      const dvec3 hip = poser.WorldPosition("thigh" + sfx);
      const double reach = kMaxExtension * poser.LegLength(sfx);
      const dvec3 to_ankle = s.ankle - hip;
      if (glm::length(to_ankle) > reach) s.ankle = hip + glm::normalize(to_ankle) * reach;
    }
    const double ratio = poser.SolveLeg(sfx, s.ankle, pole, s.foot_rotation);
    if (s.contact) worst = std::max(worst, ratio);
    poser.SetWorldRotation("toe" + sfx, toe.world_rotation);  // toes stay level
  }
  poser.Evaluate();
  return worst;
}

// Adds a contact window [start, end] of a cycle of length `period`, split in two when it runs
// past the loop end.
void AddContact(RawClip& clip, const std::string& joint, double start, double end,
                double period) {
  if (end <= period) {
    clip.contacts.push_back({joint, start, end});
  } else {
    clip.contacts.push_back({joint, 0.0, end - period});
    clip.contacts.push_back({joint, start, period});
  }
}

RawClip Locomotion(const RawCharacter& c, const Gait& g) {
  // Lower the pelvis until no leg in contact has to stretch beyond kMaxExtension of its length
  // (a locked knee is where IK stops reaching and feet would slide).
  Poser poser(c);
  double drop = 0.0;
  for (;;) {
    double worst = 0.0;
    for (int k = 0; k < g.keys; ++k) worst = std::max(worst, PoseGait(c, g, k, drop, poser));
    if (worst <= kMaxExtension) break;
    drop += 0.0025;
  }
  RawClip clip;
  clip.name = g.name;
  clip.speed_mps = g.speed;
  ClipRecorder rec(c, clip, AllJointsBut(c, "root"), {"pelvis"}, false);
  for (int k = 0; k < g.keys; ++k) {
    PoseGait(c, g, k, drop, poser);
    rec.Record(g.period * k / g.keys, poser, 0.0);
  }
  rec.CloseLoop(g.period);
  // The root's forward translation, linear in time (constant speed): the cycle's end is one
  // period's distance ahead of its start, which a repeating clip's root motion adds per loop.
  const int root = FindJoint(c, "root");
  RawChannel forward{root, RawPath::kTranslation, {}};
  const dvec3 rest = c.joints[static_cast<size_t>(root)].translation;
  for (int k = 0; k <= g.keys; ++k) {
    const double t = g.period * k / g.keys;
    forward.values.insert(forward.values.end(),
                          {static_cast<float>(rest.x), static_cast<float>(rest.y),
                           static_cast<float>(rest.z + g.speed * t)});
  }
  clip.channels.push_back(std::move(forward));
  // The left foot lands at t = 0, the right one half a cycle later.
  const double stance = g.period * g.stance_keys / g.keys;
  const double flat = g.period * g.flat_keys / g.keys;
  for (int side = 0; side < 2; ++side) {
    const std::string sfx = side == 0 ? "_l" : "_r";
    const double land = side == 0 ? 0.0 : 0.5 * g.period;
    AddContact(clip, "foot" + sfx, land, land + flat, g.period);
    AddContact(clip, "toe" + sfx, land, land + stance, g.period);
  }
  return clip;
}

// ---- wave: right arm only: raise, wave the forearm, lower. ----
RawClip Wave(const RawCharacter& c) {
  constexpr double kDuration = 3.0;
  constexpr int kKeys = 90;  // 30 Hz
  constexpr double kWaveHz = 2.0;
  RawClip clip;
  clip.name = "wave";
  ClipRecorder rec(c, clip, {"clavicle_r", "upperarm_r", "lowerarm_r", "hand_r"}, {}, false);
  Poser poser(c);
  for (int k = 0; k < kKeys; ++k) {
    const double t = kDuration * k / kKeys;
    const double raise = dmath::SmoothStep(t / 0.5) * (1.0 - dmath::SmoothStep((t - 2.5) / 0.5));
    const double wave = dmath::Sin(dmath::kTwoPi * kWaveHz * (t - 0.5));
    poser.Reset();
    poser.Rotate("clavicle_r", dmath::RotZ(-0.15 * raise));
    poser.Rotate("upperarm_r", dmath::RotZ(-1.15 * raise));
    poser.Rotate("upperarm_r", dmath::RotY(0.35 * raise));
    poser.Rotate("lowerarm_r", dmath::RotZ(raise * (-1.25 + 0.4 * wave)));
    poser.Rotate("hand_r", dmath::RotZ(raise * 0.15 * wave));
    poser.Evaluate();
    rec.Record(t, poser, 0.0);
  }
  rec.CloseLoop(kDuration);
  return clip;
}

}  // namespace

void BuildClips(RawCharacter& c) {
  c.clips.push_back(Idle(c));
  // 1.4 m/s at two steps per second: an ordinary walking pace with double support.
  const Gait walk{.name = "walk", .speed = 1.4, .period = 1.0, .keys = 100, .stance_keys = 52,
                  .flat_keys = 30, .toe_off_pitch = 0.55, .lift = 0.09, .bob = 0.025,
                  .bob_low_phase = 0.01, .sway = 0.015, .yaw = 0.09, .lean = 0.04,
                  .arm_swing = 0.35, .elbow = 0.25, .elbow_swing = 0.25, .stance_center = 0.03};
  // 4 m/s at ~171 steps per minute, short contacts and a flight phase.
  const Gait run{.name = "run", .speed = 4.0, .period = 0.7, .keys = 200, .stance_keys = 52,
                 .flat_keys = 24, .toe_off_pitch = 0.7, .lift = 0.16, .bob = 0.03,
                 .bob_low_phase = 0.13, .sway = 0.02, .yaw = 0.14, .lean = 0.15,
                 .arm_swing = 0.7, .elbow = 1.2, .elbow_swing = 0.3, .stance_center = 0.03};
  c.clips.push_back(Locomotion(c, walk));
  c.clips.push_back(Locomotion(c, run));
  c.clips.push_back(Wave(c));
}

}  // namespace posecast::default_rig
