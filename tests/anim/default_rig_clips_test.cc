// The default character's clips, evaluated through the importer and the runtime jobs.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>

#include "default_rig_test_util.h"

namespace posecast::testing {
namespace {

using Json = nlohmann::json;

const Json& Animations() {
  static const Json animations = GlbJson(default_rig::DefaultCharacterGlb())["animations"];
  return animations;
}

const Json& Extras(const std::string& clip) {
  for (const Json& a : Animations()) {
    if (a.value("name", "") == clip) return a["extras"];
  }
  static const Json empty = Json::object();
  ADD_FAILURE() << "no animation " << clip;
  return empty;
}

double RestSize() {
  RigEvaluator eval(DefaultRig(), DefaultPrimitive());
  eval.EvaluateRest();
  return RigSize(eval.Skin());
}

TEST(DefaultRigClips, NamedIdleWalkRunWave) {
  const anim::import::Rig& rig = DefaultRig();
  ASSERT_EQ(rig.clips.size(), 4u);
  EXPECT_EQ(rig.clips[0].name, "idle");
  EXPECT_EQ(rig.clips[1].name, "walk");
  EXPECT_EQ(rig.clips[2].name, "run");
  EXPECT_EQ(rig.clips[3].name, "wave");
  for (const anim::Clip& clip : rig.clips) {
    EXPECT_EQ(clip.start_time, 0.0f) << clip.name;
    EXPECT_GT(clip.duration(), 0.5f) << clip.name;
    EXPECT_TRUE(clip.Validate(rig.skeleton).empty()) << clip.name;
  }
}

// Skinning the rest pose reproduces the bind mesh (the inverse binds match the rest pose).
TEST(DefaultRigClips, RestPoseSkinsToTheBindMesh) {
  RigEvaluator eval(DefaultRig(), DefaultPrimitive());
  eval.EvaluateRest();
  const std::vector<glm::dvec3> skinned = eval.Skin();
  const double h = RigSize(skinned);
  EXPECT_GT(h, 1.7);
  EXPECT_LT(h, 2.6);
  double worst = 0.0;
  for (size_t v = 0; v < skinned.size(); ++v) {
    worst = std::max(worst, glm::length(skinned[v] - glm::dvec3(DefaultPrimitive().positions[v])));
  }
  EXPECT_LE(worst, 1e-6 * h) << "H = " << h;
  std::printf("H = %.6f m, rest-pose skinning error %.3g m\n", h, worst);
}

// Walk and run's root joint moves +Z at speed_mps (root motion): a cycle ends one period's
// distance ahead. 0 for idle and wave.
// Only the root's subtree travels (the mesh node does not).
glm::vec3 CycleAdvance(const anim::Clip& clip, double seconds, int slot) {
  const anim::Skeleton& s = DefaultRig().skeleton;
  int root = -1;
  for (int i = 0; i < s.num_slots(); ++i) {
    if (s.names[static_cast<size_t>(i)] == "root") root = i;
  }
  int a = slot;
  while (a >= 0 && a != root) a = s.parents[static_cast<size_t>(a)];
  if (a < 0 || (clip.name != "walk" && clip.name != "run")) return glm::vec3(0.0f);
  const double speed = Extras(clip.name).value("speed_mps", 0.0);
  return glm::vec3(0.0f, 0.0f, static_cast<float>(speed * seconds));
}

// First and last keys give the same pose (joint positions relative to the root's forward
// motion, and morph weights).
TEST(DefaultRigClips, LoopWithoutAJump) {
  const double h = RestSize();
  for (const anim::Clip& clip : DefaultRig().clips) {
    RigEvaluator start(DefaultRig(), DefaultPrimitive()), end(DefaultRig(), DefaultPrimitive());
    start.Evaluate(clip, clip.start_time);
    end.Evaluate(clip, clip.end_time);
    double worst = 0.0;
    for (int slot = 0; slot < DefaultRig().skeleton.num_slots(); ++slot) {
      worst = std::max(worst, static_cast<double>(glm::length(
                                  start.Position(slot) + CycleAdvance(clip, clip.duration(), slot) -
                                  end.Position(slot))));
    }
    EXPECT_LE(worst, 1e-5 * h) << clip.name;
    for (size_t k = 0; k < start.morph_weights().size(); ++k) {
      EXPECT_NEAR(start.morph_weights()[k], end.morph_weights()[k], 1e-6f) << clip.name;
    }
    // Across the seam (wrapping) joints move no more than between two ordinary samples.
    RigEvaluator before(DefaultRig(), DefaultPrimitive()), after(DefaultRig(), DefaultPrimitive());
    const float dt = 0.002f;
    before.Evaluate(clip, clip.end_time - dt);
    after.Evaluate(clip, clip.start_time + dt);
    double seam = 0.0;
    for (int slot = 0; slot < DefaultRig().skeleton.num_slots(); ++slot) {
      seam = std::max(
          seam, static_cast<double>(glm::length(before.Position(slot) -
                                                CycleAdvance(clip, clip.duration() - 2 * dt, slot) -
                                                after.Position(slot))));
    }
    EXPECT_LE(seam, 0.01 * h) << clip.name;
  }
}

// Walk and run carry root motion: while a joint is in contact (extras.contacts: the ball of the
// foot, toe_*, for the whole contact, the ankle, foot_*, while the heel is down) it moves
// backward at speed_mps relative to the root, which moves forward (+Z) at that speed, so it
// stays on its contact point in the clip's own space. Checked every millisecond, between keys.
void ExpectFeetStayPlanted(const std::string& name) {
  const anim::import::Rig& rig = DefaultRig();
  const anim::Clip& clip = rig.clips[static_cast<size_t>(ClipIndex(rig, name))];
  const Json& extras = Extras(name);
  ASSERT_TRUE(extras.contains("speed_mps")) << name;
  ASSERT_EQ(extras.value("locomotion", ""), "root_motion");
  const double speed = extras["speed_mps"].get<double>();
  ASSERT_GT(speed, 0.5);
  ASSERT_TRUE(extras["contacts"].is_array());
  std::map<std::string, double> contact_time;
  RigEvaluator eval(rig, DefaultPrimitive());
  for (const Json& contact : extras["contacts"]) {
    const std::string joint = contact["joint"].get<std::string>();
    const double start = contact["start"].get<double>(), end = contact["end"].get<double>();
    ASSERT_LE(0.0, start);
    ASSERT_LT(start, end);
    ASSERT_LE(end, static_cast<double>(clip.end_time) + 1e-6);
    contact_time[joint] += end - start;
    const int slot = SlotOf(rig.skeleton, joint);
    auto world = [&](double t) {
      eval.Evaluate(clip, static_cast<float>(t));
      return glm::dvec3(eval.Position(slot));
    };
    const glm::dvec3 anchor = world(start);
    EXPECT_LT(anchor.y, 0.1) << name << " " << joint << ": a contact is on the ground";
    double worst = 0.0;
    const int steps = static_cast<int>(std::ceil((end - start) / 0.001));
    for (int i = 0; i <= steps; ++i) {
      const double t = std::min(end, start + 0.001 * i);
      worst = std::max(worst, glm::length(world(t) - anchor));
    }
    EXPECT_LE(worst, 0.001) << name << " " << joint << " [" << start << ", " << end << "]";
    std::printf("%s %s contact [%.3f, %.3f] s: max drift %.3g m\n", name.c_str(), joint.c_str(),
                start, end, worst);
  }
  // Each foot is on the ground for a real part of the cycle, heel down for part of it.
  for (const char* toe : {"toe_l", "toe_r"}) {
    EXPECT_GE(contact_time[toe], 0.2 * clip.duration()) << name << " " << toe;
  }
  for (const char* foot : {"foot_l", "foot_r"}) {
    EXPECT_GE(contact_time[foot], 0.1 * clip.duration()) << name << " " << foot;
  }
}

TEST(DefaultRigClips, WalkFeetDoNotSlideAtTheStatedSpeed) { ExpectFeetStayPlanted("walk"); }
TEST(DefaultRigClips, RunFeetDoNotSlideAtTheStatedSpeed) { ExpectFeetStayPlanted("run"); }

TEST(DefaultRigClips, RunIsFasterThanWalkAndBothMoveTheWholeBody) {
  EXPECT_GT(Extras("run")["speed_mps"].get<double>(), Extras("walk")["speed_mps"].get<double>());
  const anim::import::Rig& rig = DefaultRig();
  for (const char* name : {"walk", "run"}) {
    const anim::Clip& clip = rig.clips[static_cast<size_t>(ClipIndex(rig, name))];
    RigEvaluator a(rig, DefaultPrimitive()), b(rig, DefaultPrimitive());
    a.Evaluate(clip, 0.0f);
    b.Evaluate(clip, 0.5f * clip.duration());
    const int root = SlotOf(rig.skeleton, "root");
    for (const char* joint : {"foot_l", "hand_l", "hand_r"}) {
      const int slot = SlotOf(rig.skeleton, joint);  // relative to the root (it travels)
      EXPECT_GT(glm::length((a.Position(slot) - a.Position(root)) -
                            (b.Position(slot) - b.Position(root))),
                0.1f)
          << name << " " << joint;
    }
  }
}

// idle breathes: spine and chest bones rotate, and the morph weight runs from 0 to 1.
TEST(DefaultRigClips, IdleBreathesWithBonesAndMorph) {
  const anim::import::Rig& rig = DefaultRig();
  const anim::Clip& clip = rig.clips[static_cast<size_t>(ClipIndex(rig, "idle"))];
  RigEvaluator eval(rig, DefaultPrimitive());
  float lowest = 1.0f, highest = 0.0f;
  std::vector<glm::quat> first;
  double spine_motion = 0.0;
  for (int i = 0; i <= 40; ++i) {
    eval.Evaluate(clip, clip.duration() * static_cast<float>(i) / 40.0f);
    ASSERT_EQ(eval.morph_weights().size(), 1u);
    lowest = std::min(lowest, eval.morph_weights()[0]);
    highest = std::max(highest, eval.morph_weights()[0]);
    const glm::quat spine = eval.locals()[static_cast<size_t>(SlotOf(rig.skeleton, "spine_03"))]
                                .rotation;
    if (i == 0) first.push_back(spine);
    spine_motion = std::max(spine_motion,
                            2.0 * std::acos(std::min(1.0f, std::abs(glm::dot(spine, first[0])))));
  }
  EXPECT_LE(lowest, 0.01f);
  EXPECT_GE(highest, 0.99f);
  EXPECT_GT(spine_motion, 0.01) << "breathing moves the spine, not only the morph";
  // Feet stay where they are while idling.
  for (const char* foot : {"foot_l", "foot_r"}) {
    const int slot = SlotOf(rig.skeleton, foot);
    RigEvaluator rest(rig, DefaultPrimitive());
    rest.EvaluateRest();
    for (int i = 0; i <= 40; ++i) {
      eval.Evaluate(clip, clip.duration() * static_cast<float>(i) / 40.0f);
      EXPECT_LE(glm::length(eval.Position(slot) - rest.Position(slot)), 0.001f) << foot;
    }
  }
}

// wave animates the right arm only, and it moves the hand well above the shoulder.
TEST(DefaultRigClips, WaveMovesOneArmOnly) {
  const anim::import::Rig& rig = DefaultRig();
  const anim::Clip& clip = rig.clips[static_cast<size_t>(ClipIndex(rig, "wave"))];
  ASSERT_GT(clip.num_tracks(), 0);
  for (const anim::Track& track : clip.tracks) {
    const std::string& joint = rig.skeleton.names[static_cast<size_t>(track.slot)];
    EXPECT_TRUE(joint == "clavicle_r" || joint == "upperarm_r" || joint == "lowerarm_r" ||
                joint == "hand_r")
        << joint;
  }
  RigEvaluator eval(rig, DefaultPrimitive());
  eval.Evaluate(clip, 0.5f * clip.duration());
  const int hand = SlotOf(rig.skeleton, "hand_r"), head = SlotOf(rig.skeleton, "head");
  EXPECT_GT(eval.Position(hand).y, eval.Position(head).y - 0.1f);
}

}  // namespace
}  // namespace posecast::testing
