// The generator's deterministic math (anim/default_rig/det_math.h) against libm and GLM.
#include <gtest/gtest.h>

#include <cmath>

#include "anim/default_rig/det_math.h"

namespace posecast::default_rig {
namespace {

TEST(DefaultRigMath, SinCosMatchLibmOverManyTurns) {
  double worst = 0.0;  // error relative to the documented bound
  for (int i = -20000; i <= 20000; ++i) {
    const double x = i * 0.00731;  // about +-146 rad, every quadrant many times
    const double bound = 1e-15 + 2e-16 * std::abs(x);
    worst = std::max(worst, std::abs(dmath::Sin(x) - std::sin(x)) / bound);
    worst = std::max(worst, std::abs(dmath::Cos(x) - std::cos(x)) / bound);
  }
  EXPECT_LE(worst, 1.0);
  double small = 0.0;  // the generator's range: a few turns
  for (int i = -10000; i <= 10000; ++i) {
    const double x = i * 0.0013;
    small = std::max(small, std::abs(dmath::Sin(x) - std::sin(x)));
    small = std::max(small, std::abs(dmath::Cos(x) - std::cos(x)));
  }
  EXPECT_LT(small, 4e-15);
  EXPECT_EQ(dmath::Sin(0.0), 0.0);
  EXPECT_EQ(dmath::Cos(0.0), 1.0);
  EXPECT_NEAR(dmath::Sin(dmath::kPi / 6), 0.5, 1e-16);
}

TEST(DefaultRigMath, AxisAngleRotatesAsExpected) {
  const glm::dvec3 x(1, 0, 0);
  const glm::dvec3 turned = dmath::RotZ(dmath::kPi / 2) * x;  // +X to +Y about +Z
  EXPECT_NEAR(turned.x, 0.0, 1e-15);
  EXPECT_NEAR(turned.y, 1.0, 1e-15);
  EXPECT_NEAR(glm::length(dmath::RotX(0.7)), 1.0, 1e-15);
}

TEST(DefaultRigMath, FromBasisInvertsMat3Cast) {
  // Every Shepperd branch: rotations by large angles about each axis and a generic one.
  const glm::dquat cases[] = {dmath::RotX(0.3), dmath::RotX(3.0), dmath::RotY(2.9),
                              dmath::RotZ(3.1), glm::normalize(glm::dquat(0.1, -0.7, 0.5, 0.3))};
  for (const glm::dquat& q : cases) {
    const glm::dmat3 m = glm::mat3_cast(q);
    const glm::dquat back = dmath::FromBasis(m[0], m[1], m[2]);
    EXPECT_NEAR(std::abs(glm::dot(back, q)), 1.0, 1e-12);
  }
}

TEST(DefaultRigMath, BoneFramePutsYAlongTheBoneAndZTowardsTheHint) {
  const glm::dvec3 bone(0.6, -0.8, 0.0);
  const glm::dquat q = dmath::BoneFrame(bone, glm::dvec3(0, 0, 1));
  const glm::dvec3 y = q * glm::dvec3(0, 1, 0), z = q * glm::dvec3(0, 0, 1);
  EXPECT_NEAR(glm::length(y - bone), 0.0, 1e-15);
  EXPECT_NEAR(z.z, 1.0, 1e-15);
}

}  // namespace
}  // namespace posecast::default_rig
