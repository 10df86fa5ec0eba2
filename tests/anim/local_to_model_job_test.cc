#include "anim/local_to_model_job.h"

#include <gtest/gtest.h>

#include <cstring>
#include <glm/gtc/matrix_transform.hpp>
#include <vector>

#include "anim/affine.h"
#include "tests/anim/runtime_test_rigs.h"

namespace posecast::anim {
namespace {

using testing::AxisAngle;
using testing::MakeBranchingRig;
using testing::MakeChain;

constexpr float kPi = 3.14159265358979f;

TEST(JobValidity, LocalToModelJob) {
  const Skeleton skeleton = MakeChain(3);
  std::vector<Transform> input(skeleton.rest_pose);
  std::vector<glm::mat4> output(3);
  const auto make_job = [&] {
    LocalToModelJob job;
    job.skeleton = &skeleton;
    job.input = input;
    job.output = output;
    return job;
  };
  EXPECT_TRUE(make_job().Validate());
  EXPECT_TRUE(make_job().Run());
  const glm::mat4 sentinel(42.0f);
  const auto expect_invalid = [&](const LocalToModelJob& job) {
    std::fill(output.begin(), output.end(), sentinel);
    EXPECT_FALSE(job.Validate());
    EXPECT_FALSE(job.Run());
    for (const glm::mat4& m : output) EXPECT_EQ(m, sentinel);
  };
  {
    LocalToModelJob job = make_job();
    job.skeleton = nullptr;
    expect_invalid(job);
  }
  {
    LocalToModelJob job = make_job();
    job.input = std::span<const Transform>(input).first(2);
    expect_invalid(job);
  }
  {
    LocalToModelJob job = make_job();
    job.output = std::span<glm::mat4>(output).first(2);
    expect_invalid(job);
  }
  {
    std::vector<glm::mat4> longer(4);
    LocalToModelJob job = make_job();
    job.output = longer;
    EXPECT_FALSE(job.Validate());
    EXPECT_FALSE(job.Run());
  }
}

glm::vec3 Origin(const glm::mat4& m) { return glm::vec3(m[3]); }

TEST(LocalToModel, TwoJointArmAtNinetyDegrees) {
  // Shoulder at the origin, elbow 1 along the upper arm, hand 1 along the forearm.
  Skeleton arm = MakeChain(3, {1.0f, 0.0f, 0.0f});
  std::vector<Transform> pose(arm.rest_pose);
  std::vector<glm::mat4> models(3);
  LocalToModelJob job;
  job.skeleton = &arm;
  job.input = pose;
  job.output = models;

  ASSERT_TRUE(job.Run());  // straight arm
  EXPECT_EQ(Origin(models[2]), glm::vec3(2, 0, 0));

  // Elbow bent 90 degrees about +z: the forearm now points along +y.
  pose[1].rotation = AxisAngle(kPi / 2, {0, 0, 1});
  ASSERT_TRUE(job.Run());
  EXPECT_NEAR(Origin(models[1]).x, 1.0f, 1e-6f);
  EXPECT_NEAR(Origin(models[1]).y, 0.0f, 1e-6f);
  EXPECT_NEAR(Origin(models[2]).x, 1.0f, 1e-6f);
  EXPECT_NEAR(Origin(models[2]).y, 1.0f, 1e-6f);
  EXPECT_NEAR(Origin(models[2]).z, 0.0f, 1e-6f);

  // Shoulder also 90 degrees about +z: elbow at (0,1,0), hand at (-1,1,0).
  pose[0].rotation = AxisAngle(kPi / 2, {0, 0, 1});
  ASSERT_TRUE(job.Run());
  EXPECT_NEAR(Origin(models[1]).x, 0.0f, 1e-6f);
  EXPECT_NEAR(Origin(models[1]).y, 1.0f, 1e-6f);
  EXPECT_NEAR(Origin(models[2]).x, -1.0f, 1e-6f);
  EXPECT_NEAR(Origin(models[2]).y, 1.0f, 1e-6f);
  // The hand's own x axis points along -x.
  EXPECT_NEAR(models[2][0].x, -1.0f, 1e-6f);

  // A scaled upper arm stretches everything below it; a root matrix moves the whole arm.
  pose[0].scale = glm::vec3(2.0f);
  job.root = glm::translate(glm::mat4(1.0f), glm::vec3(0, 0, 5));
  ASSERT_TRUE(job.Run());
  EXPECT_NEAR(Origin(models[2]).x, -2.0f, 1e-6f);
  EXPECT_NEAR(Origin(models[2]).y, 2.0f, 1e-6f);
  EXPECT_NEAR(Origin(models[2]).z, 5.0f, 1e-6f);
}

TEST(LocalToModel, EqualsTheProductOfLocalMatrices) {
  const Skeleton rig = MakeBranchingRig(24);
  std::vector<glm::mat4> models(24);
  LocalToModelJob job;
  job.skeleton = &rig;
  job.input = rig.rest_pose;
  job.output = models;
  job.root = glm::mat4(glm::vec4(1, 0, 0, 0), glm::vec4(0, 0, 1, 0), glm::vec4(0, -1, 0, 0),
                       glm::vec4(3, 4, 5, 1));  // z-up to y-up plus a shift
  ASSERT_TRUE(job.Run());
  for (int i = 0; i < 24; ++i) {
    glm::mat4 expected = ToMatrix(rig.rest_pose[static_cast<size_t>(i)]);
    for (int p = rig.parents[static_cast<size_t>(i)]; p != kNoParent;
         p = rig.parents[static_cast<size_t>(p)]) {
      expected = ToMatrix(rig.rest_pose[static_cast<size_t>(p)]) * expected;
    }
    expected = job.root * expected;
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 4; ++r) {
        EXPECT_NEAR(models[static_cast<size_t>(i)][c][r], expected[c][r], 1e-5f)
            << "slot " << i << " [" << c << "][" << r << "]";
      }
    }
  }
}

// The job converts four slots at a time and keeps the previous slot's matrix in registers; the
// result is MultiplyByTrs of each slot's parent result (what the graph's IK uses for subtrees),
// bit for bit, for every slot count (whole and partial groups of four) and any root.
TEST(LocalToModel, EqualsMultiplyByTrsBitForBit) {
  for (int count = 1; count <= 13; ++count) {
    Skeleton rig = MakeBranchingRig(count);
    std::vector<Transform> pose(rig.rest_pose);
    for (size_t i = 0; i < pose.size(); ++i) {
      const float f = static_cast<float>(i);
      pose[i].rotation = AxisAngle(0.3f + 0.17f * f, {1, -0.5f * f, 0.25f}) * pose[i].rotation;
      pose[i].scale = glm::vec3(1.0f + 0.1f * f, 0.9f, 1.2f);
      pose[i].translation += glm::vec3(0.01f * f, -0.02f, 0.03f);
    }
    for (const glm::mat4& root :
         {glm::mat4(1.0f),
          glm::translate(glm::mat4(1.0f), glm::vec3(1, 2, 3)) *
              glm::mat4_cast(AxisAngle(1.0f, {0, 0, 1})),
          glm::mat4(glm::vec4(1, 0, 0, 0.1f), glm::vec4(0, 1, 0, 0), glm::vec4(0, 0, 1, 0),
                    glm::vec4(0, 0, 0, 2))}) {  // not affine
      std::vector<glm::mat4> models(static_cast<size_t>(count));
      LocalToModelJob job;
      job.skeleton = &rig;
      job.input = pose;
      job.output = models;
      job.root = root;
      ASSERT_TRUE(job.Run());
      for (size_t i = 0; i < models.size(); ++i) {
        const int parent = rig.parents[i];
        const glm::mat4 expected = MultiplyByTrs(
            parent == kNoParent ? root : models[static_cast<size_t>(parent)], pose[i]);
        ASSERT_EQ(std::memcmp(&models[i], &expected, sizeof(glm::mat4)), 0)
            << "count " << count << " slot " << i;
      }
    }
  }
}

}  // namespace
}  // namespace posecast::anim
