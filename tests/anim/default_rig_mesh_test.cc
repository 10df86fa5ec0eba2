// The default character's skeleton, mesh and skin binding, read back through the importer.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>

#include "anim/default_rig/raw_character.h"
#include "default_rig_test_util.h"

namespace posecast::testing {
namespace {

TEST(DefaultRigSkeleton, HumanoidJointsInMetresYUpFacingZ) {
  const anim::import::Asset& asset = DefaultAsset();
  EXPECT_TRUE(asset.warnings.empty()) << asset.warnings.front();
  ASSERT_EQ(asset.skins.size(), 1u);
  const anim::Skeleton& s = DefaultRig().skeleton;
  EXPECT_GE(s.num_joints(), 20);
  std::set<std::string> names;
  for (int16_t slot : s.joint_slots) names.insert(s.names[static_cast<size_t>(slot)]);
  for (const char* required :
       {"pelvis", "spine_01", "spine_02", "spine_03", "neck", "head", "clavicle_l", "upperarm_l",
        "lowerarm_l", "hand_l", "clavicle_r", "upperarm_r", "lowerarm_r", "hand_r", "thigh_l",
        "calf_l", "foot_l", "toe_l", "thigh_r", "calf_r", "foot_r", "toe_r"}) {
    EXPECT_TRUE(names.count(required)) << "missing joint " << required;
  }
  RigEvaluator eval(DefaultRig(), DefaultPrimitive());
  eval.EvaluateRest();
  const glm::vec3 head = eval.Position(SlotOf(s, "head"));
  const glm::vec3 foot_l = eval.Position(SlotOf(s, "foot_l"));
  const glm::vec3 toe_l = eval.Position(SlotOf(s, "toe_l"));
  const glm::vec3 hand_l = eval.Position(SlotOf(s, "hand_l"));
  EXPECT_GT(head.y, 1.4f) << "Y up, metres: a head about 1.6 m high";
  EXPECT_LT(head.y, 1.9f);
  EXPECT_LT(foot_l.y, 0.15f);
  EXPECT_GT(toe_l.z, foot_l.z + 0.05f) << "toes point forward (+Z)";
  EXPECT_GT(hand_l.x, 0.2f) << "the character's left is +X when facing +Z";
}

TEST(DefaultRigSkeleton, BindPoseIsNotTheZeroPose) {
  const anim::Skeleton& s = DefaultRig().skeleton;
  int rotated = 0;
  for (int16_t slot : s.joint_slots) {
    const glm::quat q = s.rest_pose[static_cast<size_t>(slot)].rotation;
    const double angle = 2.0 * std::acos(std::min(1.0, std::abs(static_cast<double>(q.w))));
    if (angle > 0.5) ++rotated;
  }
  EXPECT_GE(rotated, 8) << "limbs need non-identity rest rotations (A-pose, bones along +Y)";
  // Inverse bind matrices invert the rest-pose world matrices, not the identity.
  RigEvaluator eval(DefaultRig(), DefaultPrimitive());
  eval.EvaluateRest();
  for (int j = 0; j < s.num_joints(); ++j) {
    const glm::mat4 product =
        eval.models()[static_cast<size_t>(s.joint_slots[static_cast<size_t>(j)])] *
        s.inverse_binds[static_cast<size_t>(j)];
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 4; ++r) {
        EXPECT_NEAR(product[c][r], c == r ? 1.0f : 0.0f, 2e-6f) << s.names[j];
      }
    }
  }
}

TEST(DefaultRigMesh, FewThousandVerticesWithUnitNormalsAndValidTriangles) {
  const anim::import::Primitive& p = DefaultPrimitive();
  EXPECT_GE(p.positions.size(), 2000u);
  EXPECT_LE(p.positions.size(), 20000u);
  ASSERT_EQ(p.normals.size(), p.positions.size());
  for (const glm::vec3& n : p.normals) EXPECT_NEAR(glm::length(n), 1.0f, 1e-5f);
  ASSERT_EQ(p.indices.size() % 3, 0u);
  ASSERT_GT(p.indices.size(), p.positions.size());
  for (uint32_t i : p.indices) ASSERT_LT(i, p.positions.size());
  // Outward winding: the mesh encloses positive volume (divergence theorem).
  double volume = 0.0;
  for (size_t i = 0; i < p.indices.size(); i += 3) {
    const glm::dvec3 a = p.positions[p.indices[i]], b = p.positions[p.indices[i + 1]],
                     c = p.positions[p.indices[i + 2]];
    volume += glm::dot(a, glm::cross(b, c)) / 6.0;
  }
  EXPECT_GT(volume, 0.03) << "a 1.8 m humanoid of capsules holds tens of litres";
  EXPECT_LT(volume, 0.2);
}

TEST(DefaultRigMesh, HasABreathingMorphTargetOnTheChest) {
  const anim::import::Primitive& p = DefaultPrimitive();
  ASSERT_EQ(p.target_positions.size(), 1u);
  ASSERT_EQ(p.target_positions[0].size(), p.positions.size());
  float largest = 0.0f;
  for (size_t v = 0; v < p.positions.size(); ++v) {
    const float d = glm::length(p.target_positions[0][v]);
    if (d > 0.0f) {
      EXPECT_GT(p.positions[v].y, 1.0f) << "only the chest breathes";
      EXPECT_LT(p.positions[v].y, 1.6f);
    }
    largest = std::max(largest, d);
  }
  EXPECT_GT(largest, 0.005f);
  EXPECT_LT(largest, 0.05f);
}

// Weights as stored in the file (before the importer could renormalise anything).
TEST(DefaultRigSkin, StoredWeightsSumToOneWithAtMostFourInfluences) {
  const default_rig::RawCharacter& raw = default_rig::DefaultRawCharacter();
  ASSERT_EQ(raw.mesh.weights.size(), raw.mesh.positions.size());
  for (size_t v = 0; v < raw.mesh.weights.size(); ++v) {
    double sum = 0.0;
    for (float w : raw.mesh.weights[v]) {
      EXPECT_GE(w, 0.0f);
      sum += w;
    }
    ASSERT_NEAR(sum, 1.0, 1e-6) << "vertex " << v;
  }
  // The importer saw normalised weights (it warns when it has to renormalise).
  const anim::import::Primitive& p = DefaultPrimitive();
  ASSERT_EQ(p.weights.size(), 1u) << "one JOINTS_0/WEIGHTS_0 set: at most 4 influences";
  for (size_t v = 0; v < p.positions.size(); ++v) {
    const glm::vec4 w = p.weights[0][v];
    ASSERT_NEAR(static_cast<double>(w.x) + w.y + w.z + w.w, 1.0, 1e-6) << "vertex " << v;
    // Joints with a non-zero weight are distinct.
    for (int a = 0; a < 4; ++a) {
      for (int b = a + 1; b < 4; ++b) {
        if (w[a] > 0.0f && w[b] > 0.0f) {
          EXPECT_NE(p.joints[0][v][a], p.joints[0][v][b]);
        }
      }
    }
  }
  EXPECT_TRUE(DefaultAsset().warnings.empty());
}

double PointSegmentDistance(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b) {
  const glm::dvec3 ab = b - a;
  const double len2 = glm::dot(ab, ab);
  const double t = len2 > 0.0 ? std::clamp(glm::dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
  return glm::length(p - (a + t * ab));
}

// Every influence belongs to a bone near the vertex. Bones are derived here from the imported
// bind pose alone: a joint's bone runs to each of its children; a leaf is its joint point.
TEST(DefaultRigSkin, InfluencesOnlyNearbyBones) {
  const anim::Skeleton& s = DefaultRig().skeleton;
  const anim::import::Primitive& p = DefaultPrimitive();
  const size_t joints = static_cast<size_t>(s.num_joints());
  std::vector<glm::dvec3> bind(joints);
  std::vector<int> joint_of_slot(static_cast<size_t>(s.num_slots()), -1);
  for (size_t j = 0; j < joints; ++j) {
    bind[j] = glm::dvec3(glm::inverse(s.inverse_binds[j])[3]);
    joint_of_slot[static_cast<size_t>(s.joint_slots[j])] = static_cast<int>(j);
  }
  std::vector<std::vector<size_t>> children(joints);
  for (size_t j = 0; j < joints; ++j) {
    const int parent_slot = s.parents[static_cast<size_t>(s.joint_slots[j])];
    if (parent_slot >= 0 && joint_of_slot[static_cast<size_t>(parent_slot)] >= 0) {
      children[static_cast<size_t>(joint_of_slot[static_cast<size_t>(parent_slot)])].push_back(j);
    }
  }
  auto bone_distance = [&](const glm::dvec3& v, size_t j) {
    if (children[j].empty()) return glm::length(v - bind[j]);
    double d = std::numeric_limits<double>::max();
    for (size_t c : children[j]) d = std::min(d, PointSegmentDistance(v, bind[j], bind[c]));
    return d;
  };
  // The thickest part (chest) has radius 0.135 m, a leaf reaches 0.22 m from its joint (the
  // head top); weights fall off to zero within 0.05 m beyond the nearest bone.
  constexpr double kAbsoluteBound = 0.25;
  constexpr double kBeyondNearest = 0.08;
  double worst_absolute = 0.0, worst_excess = 0.0;
  for (size_t v = 0; v < p.positions.size(); ++v) {
    const glm::dvec3 pos = p.positions[v];
    double nearest = std::numeric_limits<double>::max();
    for (size_t j = 0; j < joints; ++j) {
      if (s.parents[static_cast<size_t>(s.joint_slots[j])] == anim::kNoParent) continue;  // root
      nearest = std::min(nearest, bone_distance(pos, j));
    }
    for (int i = 0; i < 4; ++i) {
      if (p.weights[0][v][i] == 0.0f) continue;
      const double d = bone_distance(pos, p.joints[0][v][i]);
      worst_absolute = std::max(worst_absolute, d);
      worst_excess = std::max(worst_excess, d - nearest);
    }
  }
  EXPECT_LE(worst_absolute, kAbsoluteBound);
  EXPECT_LE(worst_excess, kBeyondNearest);
  std::printf("farthest influence %.4f m, most beyond nearest bone %.4f m\n", worst_absolute,
              worst_excess);
}

}  // namespace
}  // namespace posecast::testing
