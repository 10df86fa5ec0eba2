// Direct joint overrides (GraphInstance::SetJointOverride): weight, the graph's override mask,
// local and model-space targets, clearing.
#include <gtest/gtest.h>

#include <cmath>

#include "tests/anim/graph_test_rig.h"

namespace posecast::graph {
namespace {

using testing::LoadTestGraph;
using testing::SpineAngle;

constexpr std::string_view kGraph = R"toml(
rig = "test"
[clips.a]
source = "a"
[[layers]]
name = "base"
machine = "m"
[machines.m]
entry = "s"
[machines.m.states.s]
clip = "a"
)toml";

// Same, with an override mask: spine's subtree only, head at 0.5.
constexpr std::string_view kMaskedGraph = R"toml(
rig = "test"
override_mask = "spine_up"
[clips.a]
source = "a"
[masks.spine_up]
include = ["spine"]
weights = { "head" = 0.5 }
[[layers]]
name = "base"
machine = "m"
[machines.m]
entry = "s"
[machines.m.states.s]
clip = "a"
)toml";

float QuatDistance(const glm::quat& a, const glm::quat& b) {
  return 1.0f - std::fabs(glm::dot(glm::normalize(a), glm::normalize(b)));
}

JointOverride RotZ(float angle, float weight) {
  JointOverride o;
  o.rotation = glm::angleAxis(angle, glm::vec3(0, 0, 1));
  o.weight = weight;
  return o;
}

TEST(GraphOverride, WeightZeroChangesNothingAndWeightOneIsExact) {
  auto graph = LoadTestGraph(kGraph);
  ASSERT_NE(graph, nullptr);
  GraphInstance plain(graph), zero(graph), one(graph), half(graph);
  EXPECT_EQ(zero.SetJointOverride(2, RotZ(1.0f, 0.0f)), SetStatus::kOk);
  JointOverride full = RotZ(1.0f, 1.0f);
  full.has_translation = true;
  full.translation = glm::vec3(0.25f, 2.0f, -1.0f);
  EXPECT_EQ(one.SetJointOverride(2, full), SetStatus::kOk);
  EXPECT_EQ(half.SetJointOverride(2, RotZ(1.0f, 0.5f)), SetStatus::kOk);
  for (int t = 0; t < 20; ++t) {
    plain.Tick();
    zero.Tick();
    one.Tick();
    half.Tick();
    EXPECT_EQ(zero.PoseHash(), plain.PoseHash()) << t;
    EXPECT_NEAR(SpineAngle(one), 1.0f, 1e-6f) << t;
    EXPECT_EQ(one.local_pose()[2].translation, full.translation) << t;
    // Half weight: half-way (slerp) between the animated angle and the override.
    EXPECT_NEAR(SpineAngle(half), 0.5f * (SpineAngle(plain) + 1.0f), 1e-5f) << t;
    EXPECT_EQ(half.local_pose()[2].translation, plain.local_pose()[2].translation) << t;
    // Other joints untouched.
    EXPECT_EQ(one.local_pose()[0].translation, plain.local_pose()[0].translation) << t;
  }
  one.ClearJointOverride(2);
  EXPECT_FALSE(one.has_joint_override(2));
  one.Tick();
  plain.Tick();
  EXPECT_EQ(one.PoseHash(), plain.PoseHash());
}

TEST(GraphOverride, BadInputIsRefusedOrClamped) {
  auto graph = LoadTestGraph(kGraph);
  ASSERT_NE(graph, nullptr);
  GraphInstance instance(graph);
  EXPECT_EQ(instance.SetJointOverride(-1, JointOverride{}), SetStatus::kUnknown);
  EXPECT_EQ(instance.SetJointOverride(5, JointOverride{}), SetStatus::kUnknown);
  EXPECT_EQ(instance.SetJointOverride(2, RotZ(0.3f, 1.5f)), SetStatus::kClamped);
  JointOverride nan = RotZ(0.3f, 1.0f);
  nan.rotation.x = NAN;
  EXPECT_EQ(instance.SetJointOverride(3, nan), SetStatus::kClamped);
  JointOverride bad_t = RotZ(0.3f, 1.0f);
  bad_t.has_translation = true;
  bad_t.translation.y = INFINITY;
  EXPECT_EQ(instance.SetJointOverride(4, bad_t), SetStatus::kClamped);
  instance.Tick();
  EXPECT_NEAR(SpineAngle(instance, 2), 0.3f, 1e-6f);  // weight clamped to 1
  EXPECT_NEAR(SpineAngle(instance, 3), 0.0f, 1e-6f);  // NaN rotation became identity
  for (const anim::Transform& t : instance.local_pose()) {
    EXPECT_TRUE(std::isfinite(t.translation.y));
  }
}

TEST(GraphOverride, MaskLimitsWhichJointsAndHowMuch) {
  auto graph = LoadTestGraph(kMaskedGraph);
  ASSERT_NE(graph, nullptr);
  GraphInstance instance(graph), plain(graph);
  instance.SetJointOverride(1, RotZ(0.7f, 1.0f));  // hips: outside the mask
  instance.SetJointOverride(2, RotZ(0.7f, 1.0f));  // spine: mask 1
  instance.SetJointOverride(3, RotZ(0.6f, 1.0f));  // head: mask 0.5
  instance.Tick();
  plain.Tick();
  EXPECT_EQ(instance.local_pose()[1].rotation, plain.local_pose()[1].rotation);
  EXPECT_NEAR(SpineAngle(instance, 2), 0.7f, 1e-6f);
  EXPECT_NEAR(SpineAngle(instance, 3), 0.3f, 1e-5f);  // head rests at 0: half-way to 0.6
  LoadResult unknown = LoadGraph("override_mask = \"nope\"\n" + std::string(kGraph), "t.toml",
                                 testing::MakeTestRig());
  EXPECT_EQ(unknown.graph, nullptr);
}

TEST(GraphOverride, ModelSpaceOverridePutsTheModelRotationWhereAsked) {
  auto graph = LoadTestGraph(kGraph);
  ASSERT_NE(graph, nullptr);
  GraphInstance instance(graph);
  // The spine animates its local rotation; ask for a fixed model rotation of the head and a
  // model position, and (as a parent-first check) a local override on the spine too.
  instance.SetJointOverride(2, RotZ(0.4f, 1.0f));
  JointOverride head;
  head.rotation = glm::normalize(glm::angleAxis(1.1f, glm::normalize(glm::vec3(1, 2, 0.5f))));
  head.translation = glm::vec3(0.5f, 3.0f, 0.25f);
  head.has_translation = true;
  head.model_space = true;
  ASSERT_EQ(instance.SetJointOverride(3, head), SetStatus::kOk);
  for (int t = 0; t < 30; ++t) {
    instance.Tick();
    // Palette = model * inverse bind (identity here): the head's model matrix.
    const glm::mat4& m = instance.palette()[3];
    const glm::quat model_rotation = glm::quat_cast(glm::mat3(m));
    EXPECT_LT(QuatDistance(model_rotation, head.rotation), 1e-6f) << t;
    EXPECT_NEAR(glm::length(glm::vec3(m[3]) - head.translation), 0.0f, 1e-5f) << t;
  }
  instance.ClearJointOverrides();
  EXPECT_FALSE(instance.has_joint_override(2));
  EXPECT_FALSE(instance.has_joint_override(3));
}

}  // namespace
}  // namespace posecast::graph
