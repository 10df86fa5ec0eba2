#include "anim/capsule.h"

#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>
#include <vector>

namespace posecast::anim {
namespace {

constexpr float kEps = 1e-5f;
const glm::vec3 kX(1, 0, 0), kY(0, 1, 0), kZ(0, 0, 1);

// A capsule along +Y from the origin to (0, 2, 0), radius 0.5.
Capsule Upright() { return Capsule{glm::vec3(0), glm::vec3(0, 2, 0), 0.5f}; }

TEST(RayCapsule, HitsTheCylinder) {
  float t = -1.0f;
  ASSERT_TRUE(RayCapsule(glm::vec3(-3, 1, 0), kX, 1000.0f, Upright(), &t));
  EXPECT_NEAR(t, 2.5f, kEps);  // enters at x = -0.5
  // Obliquely: from (-3, 0.5, -3) towards (0, 1.5, 0)'s axis point; the ray is at distance
  // 0.5 from the axis where its horizontal part has covered 3*sqrt(2) - 0.5.
  const glm::vec3 d = glm::normalize(glm::vec3(3, 1, 3));
  ASSERT_TRUE(RayCapsule(glm::vec3(-3, 0.5f, -3), d, 1000.0f, Upright(), &t));
  const float horizontal = 3.0f * std::sqrt(2.0f) - 0.5f;
  EXPECT_NEAR(t, horizontal * glm::length(glm::vec3(3, 1, 3)) / (3.0f * std::sqrt(2.0f)), 1e-4f);
}

TEST(RayCapsule, HitsTheCaps) {
  float t = -1.0f;
  // 0.3 above the top end: the sphere there has half-chord sqrt(0.25 - 0.09) = 0.4.
  ASSERT_TRUE(RayCapsule(glm::vec3(-3, 2.3f, 0), kX, 1000.0f, Upright(), &t));
  EXPECT_NEAR(t, 2.6f, kEps);
  // 0.3 below the bottom end, from the other side.
  ASSERT_TRUE(RayCapsule(glm::vec3(0, -0.3f, 5), -kZ, 1000.0f, Upright(), &t));
  EXPECT_NEAR(t, 4.6f, kEps);
}

TEST(RayCapsule, MissesBeside) {
  float t = -1.0f;
  EXPECT_FALSE(RayCapsule(glm::vec3(-3, 1, 0.6f), kX, 1000.0f, Upright(), &t));  // beside
  EXPECT_FALSE(RayCapsule(glm::vec3(-3, 2.6f, 0), kX, 1000.0f, Upright(), &t));  // over the top
  EXPECT_FALSE(RayCapsule(glm::vec3(-3, 1, 0), -kX, 1000.0f, Upright(), &t));    // pointing away
  EXPECT_FALSE(RayCapsule(glm::vec3(-3, 1, 0), kX, 2.4f, Upright(), &t));        // too far
  EXPECT_TRUE(RayCapsule(glm::vec3(-3, 1, 0), kX, 2.5001f, Upright(), &t));
  EXPECT_NEAR(t, 2.5f, kEps);
}

TEST(RayCapsule, StartsInside) {
  float t = -1.0f;
  ASSERT_TRUE(RayCapsule(glm::vec3(0.1f, 1, 0), kX, 1000.0f, Upright(), &t));
  EXPECT_EQ(t, 0.0f);
  ASSERT_TRUE(RayCapsule(glm::vec3(0, 2.4f, 0), kY, 1000.0f, Upright(), &t));  // in a cap
  EXPECT_EQ(t, 0.0f);
}

TEST(RayCapsule, ParallelToTheAxis) {
  float t = -1.0f;
  // Along the axis: the bottom sphere's pole.
  ASSERT_TRUE(RayCapsule(glm::vec3(0, -5, 0), kY, 1000.0f, Upright(), &t));
  EXPECT_NEAR(t, 4.5f, kEps);
  // Off the axis by 0.3: the sphere at the bottom end, half-chord 0.4.
  ASSERT_TRUE(RayCapsule(glm::vec3(0.3f, -5, 0), kY, 1000.0f, Upright(), &t));
  EXPECT_NEAR(t, 4.6f, kEps);
  // From above, downwards.
  ASSERT_TRUE(RayCapsule(glm::vec3(0, 9, 0.3f), -kY, 1000.0f, Upright(), &t));
  EXPECT_NEAR(t, 6.6f, kEps);
  EXPECT_FALSE(RayCapsule(glm::vec3(0.6f, -5, 0), kY, 1000.0f, Upright(), &t));
}

TEST(RayCapsule, ZeroLengthIsASphere) {
  const Capsule ball{glm::vec3(1, 1, 1), glm::vec3(1, 1, 1), 0.5f};
  float t = -1.0f;
  ASSERT_TRUE(RayCapsule(glm::vec3(1, 1, -2), kZ, 1000.0f, ball, &t));
  EXPECT_NEAR(t, 2.5f, kEps);
  ASSERT_TRUE(RayCapsule(glm::vec3(1, 1.3f, -2), kZ, 1000.0f, ball, &t));
  EXPECT_NEAR(t, 2.6f, kEps);
  EXPECT_FALSE(RayCapsule(glm::vec3(1, 1.6f, -2), kZ, 1000.0f, ball, &t));
  const Capsule none{glm::vec3(1, 1, 1), glm::vec3(1, 1, 1), 0.0f};
  EXPECT_FALSE(RayCapsule(glm::vec3(1, 1, 1), kZ, 1000.0f, none, &t));
}

// A two-joint skin: a root at the origin with a child at (0, 1, 0). The root's vertices ring
// the segment between them at 0.2; the child (a leaf) holds a ball of radius 0.2 around
// (0, 1.2, 0): its six poles.
struct TwoJointSkin {
  std::vector<int16_t> parents{-1, 0};
  std::vector<glm::mat4> inverse_binds{glm::mat4(1.0f),
                                       glm::translate(glm::mat4(1.0f), glm::vec3(0, -1, 0))};
  std::vector<glm::vec3> positions;
  std::vector<glm::u16vec4> joints;
  std::vector<glm::vec4> weights;
  std::vector<Capsule> capsules = std::vector<Capsule>(2);

  void Add(const glm::vec3& p, int joint, float w = 1.0f, int other = 0) {
    positions.push_back(p);
    joints.emplace_back(joint, other, 0, 0);
    weights.emplace_back(w, 1.0f - w, 0, 0);
  }
  TwoJointSkin() {
    for (float y : {0.1f, 0.5f, 0.9f}) {
      Add(glm::vec3(0.2f, y, 0), 0);
      Add(glm::vec3(0, y, -0.2f), 0, 0.6f, 1);  // mostly the root's
    }
    const glm::vec3 c(0, 1.2f, 0);
    for (const glm::vec3& d : {kX, -kX, kY, -kY, kZ, -kZ}) Add(c + 0.2f * d, 1);
  }
  CapsuleJob Job() {
    CapsuleJob job;
    job.joint_parents = parents;
    job.inverse_binds = inverse_binds;
    job.positions = positions;
    job.vertex_joints = joints;
    job.vertex_weights = weights;
    job.capsules = capsules;
    return job;
  }
};

TEST(CapsuleJob, JointToChildAndALeafAlongItsBone) {
  TwoJointSkin skin;
  ASSERT_TRUE(skin.Job().Run());
  const Capsule& root = skin.capsules[0];
  EXPECT_NEAR(glm::length(root.a - glm::vec3(0)), 0.0f, kEps);
  EXPECT_NEAR(glm::length(root.b - glm::vec3(0, 1, 0)), 0.0f, kEps);
  EXPECT_NEAR(root.radius, 0.2f, kEps);
  // The head-like leaf: its vertices span y in [1.0, 1.4] at most 0.2 off the axis, so both
  // ends are pulled in by 0.2 to the ball's centre and the radius is the ball's.
  const Capsule& head = skin.capsules[1];
  EXPECT_NEAR(glm::length(head.a - glm::vec3(0, 1.2f, 0)), 0.0f, kEps);
  EXPECT_NEAR(glm::length(head.b - glm::vec3(0, 1.2f, 0)), 0.0f, kEps);
  EXPECT_NEAR(head.radius, 0.2f, kEps);
}

TEST(CapsuleJob, ALongLeafKeepsItsLength) {
  TwoJointSkin skin;
  // Replace the ball by a rod along +Y from 1.0 to 2.0, 0.1 thick.
  skin.positions.resize(6), skin.joints.resize(6), skin.weights.resize(6);
  for (float y : {1.0f, 1.5f, 2.0f}) skin.Add(glm::vec3(0.1f, y, 0), 1);
  ASSERT_TRUE(skin.Job().Run());
  const Capsule& rod = skin.capsules[1];
  EXPECT_NEAR(glm::length(rod.a - glm::vec3(0, 1.1f, 0)), 0.0f, kEps);
  EXPECT_NEAR(glm::length(rod.b - glm::vec3(0, 1.9f, 0)), 0.0f, kEps);
  EXPECT_NEAR(rod.radius, std::sqrt(0.02f), kEps);  // the rod's corners, (0.1, 0.1) away
}

TEST(CapsuleJob, ChoosesTheChildItsVerticesLieAlong) {
  TwoJointSkin skin;
  // A second child of the root, off to the side at (1, 0, 0), with no vertices.
  skin.parents.push_back(0);
  skin.inverse_binds.push_back(glm::translate(glm::mat4(1.0f), glm::vec3(-1, 0, 0)));
  skin.capsules.resize(3);
  ASSERT_TRUE(skin.Job().Run());
  EXPECT_NEAR(glm::length(skin.capsules[0].b - glm::vec3(0, 1, 0)), 0.0f, kEps);
  EXPECT_EQ(skin.capsules[2].radius, 0.0f);  // no vertex bound: no capsule
  float t = 0.0f;
  EXPECT_FALSE(RayCapsule(glm::vec3(1, 0, -1), kZ, 1000.0f, skin.capsules[2], &t));
}

TEST(JobValidity, CapsuleJob) {
  TwoJointSkin skin;
  EXPECT_TRUE(skin.Job().Validate());
  CapsuleJob job = skin.Job();
  job.capsules = std::span<Capsule>(skin.capsules.data(), 1);
  EXPECT_FALSE(job.Validate());
  skin.parents[1] = 1;  // its own parent
  EXPECT_FALSE(skin.Job().Validate());
  skin.parents[1] = 2;  // no such joint
  EXPECT_FALSE(skin.Job().Run());
  skin.parents[1] = 0;
  skin.positions[0].x = NAN;
  EXPECT_FALSE(skin.Job().Validate());
  skin.positions[0].x = 0.2f;
  skin.weights.pop_back();
  EXPECT_FALSE(skin.Job().Validate());
  skin.weights.emplace_back(1, 0, 0, 0);
  skin.inverse_binds[0][3][0] = INFINITY;
  EXPECT_FALSE(skin.Job().Validate());
}

}  // namespace
}  // namespace posecast::anim
