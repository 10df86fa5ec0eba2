// AimIkJob: the chosen axis ends up pointing at the target, the turn respects max_angle and
// weight, and degenerate targets give identity.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "anim/aim_ik_job.h"
#include "anim/transform.h"

namespace posecast::anim {
namespace {

struct Head {
  Transform parent, joint;
  glm::mat4 model;
  void Update() { model = ToMatrix(parent) * ToMatrix(joint); }
};

glm::quat RandomRotation(std::mt19937& rng) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  return glm::normalize(glm::quat(u(rng), u(rng), u(rng), u(rng)) + glm::quat(0.1f, 0, 0, 0));
}

float AxisAngleTo(const Head& h, const glm::vec3& axis, const glm::vec3& target) {
  const glm::vec3 dir = glm::normalize(glm::mat3(h.model) * axis);
  const glm::vec3 to = glm::normalize(target - glm::vec3(h.model[3]));
  return std::atan2(glm::length(glm::cross(dir, to)), glm::dot(dir, to));
}

TEST(AimIk, PointsTheChosenAxisAtTheTarget) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int i = 0; i < 300; ++i) {
    Head h;
    h.parent.rotation = RandomRotation(rng);
    h.parent.translation = {u(rng), u(rng), u(rng)};
    h.joint.rotation = RandomRotation(rng);
    h.joint.translation = {0, 0.2f, 0};
    h.Update();
    const glm::vec3 axis = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(1e-3f));
    const glm::vec3 target = glm::vec3(u(rng), u(rng), u(rng)) * 5.0f;
    glm::quat c;
    bool aligned = false;
    AimIkJob job;
    job.joint = &h.model;
    job.forward = axis * 3.0f;  // any length
    job.target = target;
    job.correction = &c;
    job.aligned = &aligned;
    ASSERT_TRUE(job.Run());
    h.joint.rotation = glm::normalize(h.joint.rotation * c);
    h.Update();
    EXPECT_LT(AxisAngleTo(h, axis, target), 1e-3f) << i;
    EXPECT_TRUE(aligned) << i;
  }
}

TEST(AimIk, RespectsTheAngleLimitAndWeight) {
  std::mt19937 rng(22);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int i = 0; i < 300; ++i) {
    Head h;
    h.joint.rotation = RandomRotation(rng);
    h.Update();
    const glm::vec3 axis(0, 0, 1);
    const glm::vec3 target = glm::vec3(u(rng), u(rng), u(rng)) * 2.0f + glm::vec3(1e-3f);
    const float before = AxisAngleTo(h, axis, target);
    const float limit = 0.5f;
    const float weight = i % 2 == 0 ? 1.0f : 0.5f;
    glm::quat c;
    bool aligned = true;
    AimIkJob job;
    job.joint = &h.model;
    job.forward = axis;
    job.target = target;
    job.max_angle = limit;
    job.weight = weight;
    job.correction = &c;
    job.aligned = &aligned;
    ASSERT_TRUE(job.Run());
    EXPECT_LE(glm::angle(c), std::min(before, limit) * weight + 1e-4f) << i;
    EXPECT_NEAR(glm::angle(c), std::min(before, limit) * weight, 1e-3f) << i;
    h.joint.rotation = glm::normalize(h.joint.rotation * c);
    h.Update();
    EXPECT_NEAR(AxisAngleTo(h, axis, target), before - std::min(before, limit) * weight, 2e-3f);
    if (before > limit + 1e-3f) {
      EXPECT_FALSE(aligned);
    }
  }
}

TEST(AimIk, DegenerateTargetsGiveIdentity) {
  Head h;
  h.joint.translation = {1, 2, 3};
  h.Update();
  glm::quat c(0, 1, 0, 0);
  AimIkJob job;
  job.joint = &h.model;
  job.target = {1, 2, 3};  // on the joint
  job.correction = &c;
  ASSERT_TRUE(job.Run());
  EXPECT_EQ(c, glm::quat(1, 0, 0, 0));
  job.target = {1, 2, -5};  // straight behind: a half turn about some perpendicular axis
  ASSERT_TRUE(job.Run());
  EXPECT_TRUE(std::isfinite(c.w) && std::isfinite(c.x) && std::isfinite(c.y) && std::isfinite(c.z));
  EXPECT_NEAR(glm::angle(c), glm::pi<float>(), 1e-3f);
  job.forward = glm::vec3(0.0f);
  EXPECT_FALSE(job.Validate());
  job.forward = {0, 0, 1};
  job.max_angle = -0.1f;
  EXPECT_FALSE(job.Validate());
}

}  // namespace
}  // namespace posecast::anim
