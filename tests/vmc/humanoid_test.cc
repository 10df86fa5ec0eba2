// The humanoid side of VMC without sockets: HumanBodyBones names and hierarchy, bone maps, the
// glTF -> Unity conversion, the T-pose and the normalisation / retargeting round trip on the
// default character (A-pose rest) and on rigs that face -Z.
#include "server/vmc/humanoid.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "server/daemon/rig_asset.h"
#include "server/vmc/humanoid_rig.h"
#include "server/vmc/unity_frame.h"
#include "test_support.h"

namespace posecast::vmc {
namespace {

const anim::Skeleton& DefaultSkeleton() {
  static const std::shared_ptr<const daemon::LoadedRig> rig = [] {
    std::string error;
    auto r = daemon::LoadRigAsset("default", "default", &error);
    EXPECT_NE(r, nullptr) << error;
    return r;
  }();
  return rig->rig->skeleton;
}

int Slot(const anim::Skeleton& s, const std::string& name) {
  for (int i = 0; i < s.num_slots(); ++i) {
    if (s.names[static_cast<size_t>(i)] == name) return i;
  }
  return -1;
}

// Model rotations and positions of a local pose.
struct Model {
  std::vector<glm::quat> rotation;
  std::vector<glm::vec3> position;
};
Model Fk(const anim::Skeleton& s, std::span<const anim::Transform> local) {
  Model m;
  std::vector<glm::mat4> mat(local.size());
  m.rotation.resize(local.size());
  m.position.resize(local.size());
  for (size_t i = 0; i < local.size(); ++i) {
    const int p = s.parents[i];
    mat[i] =
        p < 0 ? anim::ToMatrix(local[i]) : mat[static_cast<size_t>(p)] * anim::ToMatrix(local[i]);
    m.rotation[i] =
        p < 0 ? local[i].rotation : m.rotation[static_cast<size_t>(p)] * local[i].rotation;
    m.position[i] = glm::vec3(mat[i][3]);
  }
  return m;
}

// The angle between two rotations (asin of the difference's vector part: exact near zero).
float AngleDeg(const glm::quat& a, const glm::quat& b) {
  const glm::quat d = glm::conjugate(a) * b;
  const float v = std::min(1.0f, glm::length(glm::vec3(d.x, d.y, d.z)));
  return glm::degrees(
      2.0f * (d.w * d.w >= 0.5f ? std::asin(v) : std::acos(std::min(1.0f, std::fabs(d.w)))));
}

glm::vec3 Direction(const Model& m, int from, int to) {
  return glm::normalize(m.position[static_cast<size_t>(to)] -
                        m.position[static_cast<size_t>(from)]);
}

HumanoidRig BuildDefault() {
  HumanoidRig rig;
  std::string error;
  EXPECT_TRUE(
      HumanoidRig::Build(DefaultSkeleton(), DefaultCharacterMap(DefaultSkeleton()), &rig, &error))
      << error;
  return rig;
}

// Applies Retarget's overrides the way the graph does at weight 1 (local ones replace the
// rotation, the model-space top bone is converted against its parent) to a pose.
void ApplyOverrides(const anim::Skeleton& s, const HumanoidRig& rig,
                    std::span<const graph::JointOverride, kHumanBoneCount> o,
                    std::vector<anim::Transform>& local) {
  for (int b = 0; b < kHumanBoneCount; ++b) {
    const int slot = rig.map().slot[static_cast<size_t>(b)];
    if (slot < 0) continue;
    const graph::JointOverride& ov = o[static_cast<size_t>(b)];
    if (!ov.model_space) {
      local[static_cast<size_t>(slot)].rotation = ov.rotation;
      continue;
    }
    const Model m = Fk(s, local);
    const int p = s.parents[static_cast<size_t>(slot)];
    const glm::quat parent = p < 0 ? glm::quat(1, 0, 0, 0) : m.rotation[static_cast<size_t>(p)];
    local[static_cast<size_t>(slot)].rotation =
        glm::normalize(glm::conjugate(parent) * ov.rotation);
    if (ov.has_translation) {
      glm::mat4 pm(1.0f);
      if (p >= 0) {
        std::vector<glm::mat4> mats(local.size());
        for (size_t i = 0; i <= static_cast<size_t>(p); ++i) {
          const int pp = s.parents[i];
          mats[i] = pp < 0 ? anim::ToMatrix(local[i])
                           : mats[static_cast<size_t>(pp)] * anim::ToMatrix(local[i]);
        }
        pm = mats[static_cast<size_t>(p)];
      }
      local[static_cast<size_t>(slot)].translation =
          glm::vec3(glm::inverse(pm) * glm::vec4(ov.translation, 1.0f));
    }
  }
}

TEST(VmcHumanoid, BoneNamesFollowUnitysEnumAndHierarchy) {
  EXPECT_EQ(HumanBoneName(0), "Hips");
  EXPECT_EQ(HumanBoneName(10), "Head");
  EXPECT_EQ(HumanBoneName(24), "LeftThumbProximal");
  EXPECT_EQ(HumanBoneName(54), "UpperChest");
  for (int b = 0; b < kHumanBoneCount; ++b) EXPECT_EQ(FindHumanBone(HumanBoneName(b)), b);
  EXPECT_EQ(FindHumanBone("LastBone"), -1);
  EXPECT_EQ(FindHumanBone("hips"), -1);  // case-sensitive, as Unity's Enum.Parse
  EXPECT_EQ(HumanBoneParent(FindHumanBone("Neck")), FindHumanBone("UpperChest"));
  EXPECT_EQ(HumanBoneParent(FindHumanBone("UpperChest")), FindHumanBone("Chest"));
  EXPECT_EQ(HumanBoneParent(FindHumanBone("RightLittleDistal")),
            FindHumanBone("RightLittleIntermediate"));
  EXPECT_EQ(HumanBoneParent(FindHumanBone("LeftIndexProximal")), FindHumanBone("LeftHand"));
  EXPECT_EQ(HumanBoneParent(0), -1);
  for (int b = 1; b < kHumanBoneCount; ++b) EXPECT_TRUE(IsHumanAncestor(0, b)) << HumanBoneName(b);
}

TEST(VmcHumanoid, DefaultCharacterMapsOutOfTheBox) {
  const anim::Skeleton& s = DefaultSkeleton();
  const BoneMap map = DefaultCharacterMap(s);
  EXPECT_EQ(map.mapped(), 22);  // every joint but the root
  EXPECT_EQ(map.slot[FindHumanBone("Hips")], Slot(s, "pelvis"));
  EXPECT_EQ(map.slot[FindHumanBone("LeftUpperArm")], Slot(s, "upperarm_l"));
  EXPECT_EQ(map.slot[FindHumanBone("RightToes")], Slot(s, "toe_r"));
  BoneMap built;
  std::vector<std::string> problems;
  ASSERT_TRUE(BuildBoneMap(s, {}, &built, &problems));
  EXPECT_EQ(built.slot, map.slot);
}

TEST(VmcHumanoid, BoneTablesAreCheckedEntryByEntry) {
  const anim::Skeleton& s = DefaultSkeleton();
  BoneMap map;
  std::vector<std::string> problems;
  EXPECT_FALSE(BuildBoneMap(s,
                            {{"Hips", "pelvis"},
                             {"Hipz", "pelvis"},
                             {"Spine", "nope"},
                             {"Chest", "pelvis"},
                             {"Neck", "neck"},
                             {"Head", "thigh_l"}},
                            &map, &problems));
  ASSERT_EQ(problems.size(), 4u) << ::testing::PrintToString(problems);
  EXPECT_NE(problems[0].find("bones.Hipz: not a HumanBodyBones name"), std::string::npos);
  EXPECT_NE(problems[1].find("bones.Spine: no joint 'nope'"), std::string::npos);
  EXPECT_NE(problems[2].find("bones.Chest: joint 'pelvis' already plays Hips"), std::string::npos);
  EXPECT_NE(problems[3].find("bones.Head: joint 'thigh_l' is not below Neck's joint 'neck'"),
            std::string::npos);
  problems.clear();
  ASSERT_TRUE(BuildBoneMap(s, {{"Hips", "pelvis"}, {"Head", "head"}}, &map, &problems));
  EXPECT_EQ(map.mapped(), 2);
}

TEST(VmcHumanoid, JointsNamedLikeBonesMapWithoutATable) {
  anim::Skeleton s = DefaultSkeleton();
  const BoneMap defaults = DefaultCharacterMap(s);
  for (int b = 0; b < kHumanBoneCount; ++b) {
    const int slot = defaults.slot[static_cast<size_t>(b)];
    if (slot >= 0)
      s.names[static_cast<size_t>(slot)] = "mixamorig:" + std::string(HumanBoneName(b));
  }
  BoneMap map;
  std::vector<std::string> problems;
  ASSERT_TRUE(BuildBoneMap(s, {}, &map, &problems)) << ::testing::PrintToString(problems);
  EXPECT_EQ(map.slot, defaults.slot);
}

// The conversion as stated in unity_frame.h: a mirror of X, its own inverse, that keeps the
// character's sides and turns.
TEST(VmcUnityFrame, MirrorXKeepsSidesAndTurns) {
  EXPECT_EQ(GltfToUnity(glm::vec3(1, 2, 3)), glm::vec3(-1, 2, 3));
  const glm::quat q = glm::normalize(glm::quat(0.9f, 0.1f, 0.3f, -0.2f));
  const glm::quat u = GltfToUnity(q);
  EXPECT_EQ(u, glm::quat(q.w, q.x, -q.y, -q.z));
  EXPECT_EQ(UnityToGltf(u), q);
  // Rotating then converting equals converting then rotating, for any vector.
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> d(-1.0f, 1.0f);
  for (int i = 0; i < 100; ++i) {
    const glm::quat r = glm::normalize(glm::quat(d(rng), d(rng), d(rng), d(rng)));
    const glm::vec3 v(d(rng), d(rng), d(rng));
    const glm::vec3 a = GltfToUnity(r * v), b = GltfToUnity(r) * GltfToUnity(v);
    EXPECT_NEAR(glm::length(a - b), 0.0f, 1e-5f);
  }
  // The character's left: glTF +X, Unity -X. A turn to its left (forward +Z goes to its left
  // side) stays a turn to its left.
  const glm::quat left_turn = glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 1, 0));
  EXPECT_NEAR(glm::length(left_turn * glm::vec3(0, 0, 1) - glm::vec3(1, 0, 0)), 0.0f, 1e-6f);
  EXPECT_NEAR(glm::length(GltfToUnity(left_turn) * glm::vec3(0, 0, 1) - glm::vec3(-1, 0, 0)), 0.0f,
              1e-6f);
  // A nod forward (about the lateral axis, head towards +Z) stays a nod forward.
  const glm::quat nod = glm::angleAxis(glm::radians(30.0f), glm::vec3(1, 0, 0));
  const glm::vec3 up_g = nod * glm::vec3(0, 1, 0), up_u = GltfToUnity(nod) * glm::vec3(0, 1, 0);
  EXPECT_GT(up_g.z, 0.4f);
  EXPECT_GT(up_u.z, 0.4f);
}

TEST(VmcHumanoidRig, TPoseStraightensArmsAndLegsOfTheAPose) {
  const anim::Skeleton& s = DefaultSkeleton();
  const HumanoidRig rig = BuildDefault();
  EXPECT_EQ(rig.facing(), glm::quat(1, 0, 0, 0));  // the default character faces +Z
  const Model rest = Fk(s, s.rest_pose);
  const Model t = Fk(s, rig.tpose());
  // The rest upper arm hangs 53 degrees below horizontal; in the T-pose it is along +X / -X.
  EXPECT_LT(Direction(rest, Slot(s, "upperarm_l"), Slot(s, "lowerarm_l")).y, -0.7f);
  EXPECT_NEAR(
      glm::length(Direction(t, Slot(s, "upperarm_l"), Slot(s, "lowerarm_l")) - glm::vec3(1, 0, 0)),
      0, 1e-5f);
  EXPECT_NEAR(
      glm::length(Direction(t, Slot(s, "lowerarm_r"), Slot(s, "hand_r")) - glm::vec3(-1, 0, 0)), 0,
      1e-5f);
  EXPECT_NEAR(
      glm::length(Direction(t, Slot(s, "thigh_l"), Slot(s, "calf_l")) - glm::vec3(0, -1, 0)), 0,
      1e-5f);
  EXPECT_NEAR(glm::length(Direction(t, Slot(s, "calf_r"), Slot(s, "foot_r")) - glm::vec3(0, -1, 0)),
              0, 1e-5f);
  // The spine, neck and head keep their rest rotations.
  for (const char* j :
       {"pelvis", "spine_01", "spine_02", "spine_03", "neck", "head", "clavicle_l"}) {
    EXPECT_LT(AngleDeg(rest.rotation[Slot(s, j)], t.rotation[Slot(s, j)]), 1e-3f) << j;
  }
}

TEST(VmcHumanoidRig, NormalisedBonesShowThePoseNotTheRestOffsets) {
  const anim::Skeleton& s = DefaultSkeleton();
  const HumanoidRig rig = BuildDefault();
  HumanoidRig::Scratch scratch;
  scratch.Resize(rig.num_slots());
  NormalizedPose pose;
  // In the T-pose every normalised rotation is the identity.
  rig.Normalize(rig.tpose(), glm::vec3(0), glm::quat(1, 0, 0, 0), scratch, &pose);
  for (int b = 0; b < kHumanBoneCount; ++b) {
    if (!pose.present[static_cast<size_t>(b)]) continue;
    EXPECT_LT(AngleDeg(pose.bones[static_cast<size_t>(b)].rotation, glm::quat(1, 0, 0, 0)), 1e-3f)
        << HumanBoneName(b);
  }
  // At rest (the A-pose) the upper arms are turned down 53 degrees about the forward axis, the
  // rest is (nearly) identity: a receiver shows an A-pose, not the joints' frames.
  rig.Normalize(s.rest_pose, glm::vec3(0), glm::quat(1, 0, 0, 0), scratch, &pose);
  const glm::quat left_arm = pose.bones[FindHumanBone("LeftUpperArm")].rotation;
  EXPECT_NEAR(AngleDeg(left_arm, glm::quat(1, 0, 0, 0)), 53.13f, 0.1f);
  EXPECT_NEAR(glm::length(left_arm * glm::vec3(1, 0, 0) - glm::vec3(0.6f, -0.8f, 0.0f)), 0.0f,
              1e-4f);
  EXPECT_LT(AngleDeg(pose.bones[FindHumanBone("Head")].rotation, glm::quat(1, 0, 0, 0)), 1e-3f);
  EXPECT_LT(AngleDeg(pose.bones[FindHumanBone("Hips")].rotation, glm::quat(1, 0, 0, 0)), 1e-3f);
  // Hips: its model position; the others their offset from the humanoid parent.
  EXPECT_NEAR(pose.bones[FindHumanBone("Hips")].position.y, 0.95f, 1e-5f);
  EXPECT_EQ(pose.present[FindHumanBone("UpperChest")], true);
  EXPECT_EQ(pose.present[FindHumanBone("LeftThumbProximal")], false);
}

// Random poses through Normalize and Retarget come back: rotations exactly (float rounding),
// the Hips position too; a placement becomes the root.
TEST(VmcHumanoidRig, NormaliseThenRetargetReproducesThePose) {
  const anim::Skeleton& s = DefaultSkeleton();
  const HumanoidRig rig = BuildDefault();
  HumanoidRig::Scratch scratch;
  scratch.Resize(rig.num_slots());
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> angle(-0.8f, 0.8f), unit(-1.0f, 1.0f);
  std::array<graph::JointOverride, kHumanBoneCount> overrides;
  std::array<glm::quat, kHumanBoneCount> world;
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<anim::Transform> pose = s.rest_pose;
    for (auto& t : pose) {
      t.rotation = glm::normalize(
          t.rotation *
          glm::angleAxis(angle(rng), glm::normalize(glm::vec3(unit(rng), unit(rng), unit(rng)) +
                                                    glm::vec3(1e-3f))));
    }
    pose[static_cast<size_t>(Slot(s, "pelvis"))].translation +=
        glm::vec3(unit(rng), unit(rng), unit(rng)) * 0.2f;
    NormalizedPose n;
    rig.Normalize(pose, glm::vec3(0), glm::quat(1, 0, 0, 0), scratch, &n);
    rig.Retarget(n, overrides, world);
    std::vector<anim::Transform> back = s.rest_pose;
    back[0] = pose[0];  // the root joint is not a humanoid bone
    ApplyOverrides(s, rig, overrides, back);
    const Model a = Fk(s, pose), b = Fk(s, back);
    for (int bone = 0; bone < kHumanBoneCount; ++bone) {
      const int slot = rig.map().slot[static_cast<size_t>(bone)];
      if (slot < 0) continue;
      EXPECT_LT(
          AngleDeg(a.rotation[static_cast<size_t>(slot)], b.rotation[static_cast<size_t>(slot)]),
          0.01f)
          << HumanBoneName(bone);
      EXPECT_LT(glm::length(a.position[static_cast<size_t>(slot)] -
                            b.position[static_cast<size_t>(slot)]),
                1e-5f)
          << HumanBoneName(bone);
    }
  }
  // A placement is sent as the root and composed back onto the Hips.
  NormalizedPose placed;
  const glm::quat turn = glm::angleAxis(0.5f, glm::vec3(0, 1, 0));
  rig.Normalize(s.rest_pose, glm::vec3(2, 0, 1), turn, scratch, &placed);
  EXPECT_EQ(placed.root.position, glm::vec3(2, 0, 1));
  EXPECT_LT(AngleDeg(placed.root.rotation, turn), 1e-3f);
  rig.Retarget(placed, overrides, world);
  const graph::JointOverride& hips = overrides[FindHumanBone("Hips")];
  EXPECT_TRUE(hips.model_space && hips.has_translation);
  EXPECT_NEAR(glm::length(hips.translation - (turn * glm::vec3(0, 0.95f, 0) + glm::vec3(2, 0, 1))),
              0, 1e-5f);
}

// A T-pose sender (identity everywhere) onto the A-pose rig: the rest-pose correction puts the
// rig in its T-pose, arms horizontal, not its rest offsets composed with identity.
TEST(VmcHumanoidRig, TPoseSenderOnAnAPoseRigGivesItsTPose) {
  const anim::Skeleton& s = DefaultSkeleton();
  const HumanoidRig rig = BuildDefault();
  NormalizedPose identity;
  for (int b = 0; b < kHumanBoneCount; ++b) identity.present[static_cast<size_t>(b)] = b != 0;
  std::array<graph::JointOverride, kHumanBoneCount> overrides;
  std::array<glm::quat, kHumanBoneCount> world;
  rig.Retarget(identity, overrides, world);
  std::vector<anim::Transform> local = s.rest_pose;
  ApplyOverrides(s, rig, overrides, local);
  const Model m = Fk(s, local);
  EXPECT_NEAR(
      glm::length(Direction(m, Slot(s, "upperarm_l"), Slot(s, "lowerarm_l")) - glm::vec3(1, 0, 0)),
      0, 1e-5f);
  EXPECT_NEAR(
      glm::length(Direction(m, Slot(s, "upperarm_r"), Slot(s, "lowerarm_r")) - glm::vec3(-1, 0, 0)),
      0, 1e-5f);
  EXPECT_NEAR(
      glm::length(Direction(m, Slot(s, "thigh_r"), Slot(s, "calf_r")) - glm::vec3(0, -1, 0)), 0,
      1e-5f);
  // Raw local identity rotations instead (no correction) would point the arm along its joint
  // frame's axes: the correction is what makes the difference.
  std::vector<anim::Transform> raw = s.rest_pose;
  raw[static_cast<size_t>(Slot(s, "upperarm_l"))].rotation = glm::quat(1, 0, 0, 0);
  const Model r = Fk(s, raw);
  EXPECT_GT(
      glm::length(Direction(r, Slot(s, "upperarm_l"), Slot(s, "lowerarm_l")) - glm::vec3(1, 0, 0)),
      0.1f);
}

// A rig turned to face -Z: the same pose gives the same normalised bones (the facing comes from
// the rig), so its left arm is still LeftUpperArm raised the same way.
TEST(VmcHumanoidRig, RigsFacingMinusZNormaliseTheSame) {
  anim::Skeleton turned = DefaultSkeleton();
  const glm::quat half = glm::angleAxis(glm::pi<float>(), glm::vec3(0, 1, 0));
  turned.rest_pose[0].rotation = glm::normalize(half * turned.rest_pose[0].rotation);
  HumanoidRig a = BuildDefault(), b;
  std::string error;
  ASSERT_TRUE(HumanoidRig::Build(turned, DefaultCharacterMap(turned), &b, &error)) << error;
  EXPECT_NEAR(AngleDeg(b.facing(), half), 0.0f, 1e-3f);
  HumanoidRig::Scratch sa, sb;
  sa.Resize(a.num_slots());
  sb.Resize(b.num_slots());
  std::vector<anim::Transform> pose_a = DefaultSkeleton().rest_pose, pose_b = turned.rest_pose;
  const int head = Slot(turned, "head");
  const glm::quat tilt = glm::angleAxis(0.4f, glm::normalize(glm::vec3(0.3f, 0.2f, 1.0f)));
  pose_a[static_cast<size_t>(head)].rotation *= tilt;
  pose_b[static_cast<size_t>(head)].rotation *= tilt;
  NormalizedPose na, nb;
  a.Normalize(pose_a, glm::vec3(0), glm::quat(1, 0, 0, 0), sa, &na);
  b.Normalize(pose_b, glm::vec3(0), glm::quat(1, 0, 0, 0), sb, &nb);
  for (int bone = 0; bone < kHumanBoneCount; ++bone) {
    if (!na.present[static_cast<size_t>(bone)]) continue;
    EXPECT_LT(AngleDeg(na.bones[static_cast<size_t>(bone)].rotation,
                       nb.bones[static_cast<size_t>(bone)].rotation),
              0.01f)
        << HumanBoneName(bone);
  }
  EXPECT_LT(glm::length(na.bones[0].position - nb.bones[0].position), 1e-5f);
}

}  // namespace
}  // namespace posecast::vmc

namespace posecast::vmc {
namespace {

// CesiumMan: a rig with unnamed joints (a bones table), Z-up in the file under a root node, and
// facing along X; mapped by its joints' places (no hands: its forearms end the arms).
const std::vector<std::pair<std::string, std::string>> kCesiumManBones = {
    {"Hips", "#2"},           {"Spine", "#11"},         {"Chest", "#12"},
    {"Neck", "#19"},          {"Head", "#20"},          {"LeftShoulder", "#16"},
    {"LeftUpperArm", "#17"},  {"LeftLowerArm", "#18"},  {"RightShoulder", "#13"},
    {"RightUpperArm", "#14"}, {"RightLowerArm", "#15"}, {"LeftUpperLeg", "#7"},
    {"LeftLowerLeg", "#8"},   {"LeftFoot", "#9"},       {"LeftToes", "#10"},
    {"RightUpperLeg", "#3"},  {"RightLowerLeg", "#4"},  {"RightFoot", "#5"},
    {"RightToes", "#6"}};

TEST(VmcHumanoidRig, OtherRigsThroughABonesTable) {
  POSECAST_REQUIRE_SHARED("assets");
  std::string error;
  const auto cesium = daemon::LoadRigAsset(
      "cesium", (::posecast::testing::SharedDir() / "assets" / "cesium_man.gltf").string(), &error);
  ASSERT_NE(cesium, nullptr) << error;
  const anim::Skeleton& s = cesium->rig->skeleton;
  BoneMap map;
  std::vector<std::string> problems;
  ASSERT_TRUE(BuildBoneMap(s, kCesiumManBones, &map, &problems))
      << ::testing::PrintToString(problems);
  EXPECT_EQ(map.mapped(), 19);
  HumanoidRig rig;
  ASSERT_TRUE(HumanoidRig::Build(s, map, &rig, &error)) << error;
  EXPECT_GT(AngleDeg(rig.facing(), glm::quat(1, 0, 0, 0)), 45.0f);  // not a +Z-facing rig
  // Its T-pose: arms along its own lateral axis, legs down (model space, Y up).
  const Model t = Fk(s, rig.tpose());
  const glm::vec3 left = glm::conjugate(rig.facing()) * glm::vec3(1, 0, 0);
  EXPECT_NEAR(glm::length(Direction(t, Slot(s, "#17"), Slot(s, "#18")) - left), 0, 1e-4f);
  EXPECT_NEAR(glm::length(Direction(t, Slot(s, "#14"), Slot(s, "#15")) + left), 0, 1e-4f);
  EXPECT_NEAR(glm::length(Direction(t, Slot(s, "#3"), Slot(s, "#4")) - glm::vec3(0, -1, 0)), 0,
              1e-4f);

  // From the default character (A-pose, +Z) to CesiumMan: what arrives is what was sent, bone by
  // bone (CesiumMan lacks the UpperChest: its Neck takes the composed rotation).
  const HumanoidRig source = BuildDefault();
  const anim::Skeleton& ds = DefaultSkeleton();
  HumanoidRig::Scratch a, b;
  a.Resize(source.num_slots());
  b.Resize(rig.num_slots());
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> angle(-0.6f, 0.6f), unit(-1.0f, 1.0f);
  std::array<graph::JointOverride, kHumanBoneCount> overrides;
  std::array<glm::quat, kHumanBoneCount> world;
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<anim::Transform> pose = ds.rest_pose;
    for (auto& tr : pose) {
      tr.rotation = glm::normalize(
          tr.rotation *
          glm::angleAxis(angle(rng), glm::normalize(glm::vec3(unit(rng), unit(rng), unit(rng)) +
                                                    glm::vec3(1e-3f))));
    }
    pose[0] = ds.rest_pose[0];
    NormalizedPose sent, arrived;
    source.Normalize(pose, glm::vec3(0), glm::quat(1, 0, 0, 0), a, &sent);
    rig.Retarget(sent, overrides, world);
    std::vector<anim::Transform> local = s.rest_pose;
    ApplyOverrides(s, rig, overrides, local);
    rig.Normalize(local, glm::vec3(0), glm::quat(1, 0, 0, 0), b, &arrived);
    // Compare normalised world rotations (composed down each humanoid hierarchy).
    auto worlds = [](const NormalizedPose& p) {
      std::array<glm::quat, kHumanBoneCount> w;
      for (int bone = 0; bone < kHumanBoneCount; ++bone) {
        glm::quat q(1, 0, 0, 0);
        for (int x = bone; x >= 0; x = HumanBoneParent(x)) {
          if (p.present[static_cast<size_t>(x)]) q = p.bones[static_cast<size_t>(x)].rotation * q;
        }
        w[static_cast<size_t>(bone)] = q;
      }
      return w;
    };
    const auto ws = worlds(sent), wa = worlds(arrived);
    for (int bone = 0; bone < kHumanBoneCount; ++bone) {
      if (!arrived.present[static_cast<size_t>(bone)]) continue;
      EXPECT_LT(AngleDeg(ws[static_cast<size_t>(bone)], wa[static_cast<size_t>(bone)]), 0.01f)
          << HumanBoneName(bone);
    }
  }
}

}  // namespace
}  // namespace posecast::vmc
