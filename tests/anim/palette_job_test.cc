#include "anim/palette_job.h"

#include <gtest/gtest.h>

#include <cstring>
#include <glm/gtc/matrix_transform.hpp>
#include <vector>

#include "anim/affine.h"
#include "anim/local_to_model_job.h"
#include "tests/anim/runtime_test_rigs.h"

namespace posecast::anim {
namespace {

using testing::AxisAngle;
using testing::MakeBranchingRig;

void ExpectNear(const glm::mat4& a, const glm::mat4& b, float tolerance) {
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) EXPECT_NEAR(a[c][r], b[c][r], tolerance) << c << "," << r;
  }
}

void ExpectNear(const glm::mat3& a, const glm::mat3& b, float tolerance) {
  for (int c = 0; c < 3; ++c) {
    for (int r = 0; r < 3; ++r) EXPECT_NEAR(a[c][r], b[c][r], tolerance) << c << "," << r;
  }
}

TEST(JobValidity, PaletteJob) {
  Skeleton rig = MakeBranchingRig(6);
  rig.mesh_slot = 2;
  std::vector<glm::mat4> models(6, glm::mat4(1.0f)), palette(6);
  std::vector<glm::mat3> normals(6);
  const auto make_job = [&] {
    PaletteJob job;
    job.skeleton = &rig;
    job.models = models;
    job.palette = palette;
    job.normals = normals;
    return job;
  };
  EXPECT_TRUE(make_job().Validate());
  EXPECT_TRUE(make_job().Run());
  const glm::mat4 sentinel(42.0f);
  const auto expect_invalid = [&](const PaletteJob& job) {
    std::fill(palette.begin(), palette.end(), sentinel);
    EXPECT_FALSE(job.Validate());
    EXPECT_FALSE(job.Run());
    for (const glm::mat4& m : palette) EXPECT_EQ(m, sentinel);
  };
  {
    PaletteJob job = make_job();
    job.skeleton = nullptr;
    expect_invalid(job);
  }
  {
    PaletteJob job = make_job();
    job.models = std::span<const glm::mat4>(models).first(5);
    expect_invalid(job);
  }
  {
    PaletteJob job = make_job();
    job.palette = std::span<glm::mat4>(palette).first(5);
    expect_invalid(job);
  }
  {
    PaletteJob job = make_job();
    job.normals = std::span<glm::mat3>(normals).first(5);
    expect_invalid(job);
  }
  {
    models[2] = glm::scale(glm::mat4(1.0f), glm::vec3(1, 0, 1));  // singular mesh node
    expect_invalid(make_job());
    models[2][3][0] = INFINITY;
    expect_invalid(make_job());
    models[2] = glm::mat4(1.0f);
  }
  EXPECT_TRUE(make_job().Run());
}

TEST(Palette, EqualsTheGltfJointMatrixFormula) {
  Skeleton rig = MakeBranchingRig(12);
  // Pose away from the bind pose, and put the mesh node on a transformed slot.
  std::vector<Transform> pose(rig.rest_pose);
  for (size_t i = 0; i < pose.size(); ++i) {
    pose[i].rotation =
        AxisAngle(0.2f + 0.1f * static_cast<float>(i), {0, 1, 0.5f}) * pose[i].rotation;
    pose[i].scale = glm::vec3(1.0f, 1.5f, 0.75f);
  }
  std::vector<glm::mat4> models(12), palette(12);
  std::vector<glm::mat3> normals(12);
  LocalToModelJob fk;
  fk.skeleton = &rig;
  fk.input = pose;
  fk.output = models;
  ASSERT_TRUE(fk.Run());

  for (const int mesh_slot : {int{kNoParent}, 3}) {
    rig.mesh_slot = static_cast<int16_t>(mesh_slot);
    PaletteJob job;
    job.skeleton = &rig;
    job.models = models;
    job.palette = palette;
    job.normals = normals;
    ASSERT_TRUE(job.Run());
    const glm::mat4 mesh_world =
        mesh_slot == kNoParent ? glm::mat4(1.0f) : models[static_cast<size_t>(mesh_slot)];
    for (int j = 0; j < rig.num_joints(); ++j) {
      const size_t slot = static_cast<size_t>(rig.joint_slots[static_cast<size_t>(j)]);
      const glm::mat4 expected =
          glm::inverse(mesh_world) * models[slot] * rig.inverse_binds[static_cast<size_t>(j)];
      ExpectNear(palette[static_cast<size_t>(j)], expected, 2e-5f);
      const glm::mat3 expected_normal = glm::transpose(glm::inverse(glm::mat3(expected)));
      ExpectNear(normals[static_cast<size_t>(j)], expected_normal, 2e-5f);
    }
  }
}

TEST(Palette, RestPoseGivesIdentityJointMatrices) {
  // Inverse binds are the inverse rest world matrices, so the rest pose skins to the bind pose.
  const Skeleton rig = MakeBranchingRig(10);
  std::vector<glm::mat4> models(10), palette(10);
  LocalToModelJob fk;
  fk.skeleton = &rig;
  fk.input = rig.rest_pose;
  fk.output = models;
  ASSERT_TRUE(fk.Run());
  PaletteJob job;
  job.skeleton = &rig;
  job.models = models;
  job.palette = palette;
  ASSERT_TRUE(job.Run());
  for (const glm::mat4& m : palette) ExpectNear(m, glm::mat4(1.0f), 1e-5f);
}

TEST(Palette, SingularJointGetsAFiniteNormalMatrix) {
  Skeleton rig = testing::MakeChain(2);
  std::vector<glm::mat4> models = {glm::mat4(1.0f),
                                   glm::scale(glm::mat4(1.0f), glm::vec3(0.0f, 2.0f, 1.0f))};
  std::vector<glm::mat4> palette(2);
  std::vector<glm::mat3> normals(2);
  PaletteJob job;
  job.skeleton = &rig;
  job.models = models;
  job.palette = palette;
  job.normals = normals;
  ASSERT_TRUE(job.Run());
  for (int c = 0; c < 3; ++c) {
    for (int r = 0; r < 3; ++r) EXPECT_TRUE(std::isfinite(normals[1][c][r]));
  }
  // Cofactor of diag(0, 2, 1) is diag(2, 0, 0): normals along x survive, as the limit does.
  EXPECT_EQ(normals[1][0][0], 2.0f);
}

// Each joint matrix is the product of affine.h, bit for bit: MultiplyAffine when its right-hand
// side is affine (the usual case), Multiply otherwise (a non-affine inverse bind or model).
TEST(Palette, EqualsTheAffineProductsBitForBit) {
  Skeleton rig = MakeBranchingRig(9);
  rig.inverse_binds[2][0][3] = 0.25f;  // not affine: the full product
  std::vector<Transform> pose(rig.rest_pose);
  for (size_t i = 0; i < pose.size(); ++i) {
    pose[i].rotation = AxisAngle(0.4f * static_cast<float>(i), {1, 1, 0}) * pose[i].rotation;
  }
  std::vector<glm::mat4> models(9), palette(9);
  LocalToModelJob fk;
  fk.skeleton = &rig;
  fk.input = pose;
  fk.output = models;
  ASSERT_TRUE(fk.Run());
  models[5][1][3] = -0.5f;  // a non-affine model (as a non-affine FK root would give)
  const auto product = [](const glm::mat4& a, const glm::mat4& b) {
    return IsAffine(b) ? MultiplyAffine(a, b) : Multiply(a, b);
  };
  for (const int mesh_slot : {int{kNoParent}, 4}) {
    rig.mesh_slot = static_cast<int16_t>(mesh_slot);
    PaletteJob job;
    job.skeleton = &rig;
    job.models = models;
    job.palette = palette;
    ASSERT_TRUE(job.Run());
    for (size_t j = 0; j < palette.size(); ++j) {
      const glm::mat4& model = models[static_cast<size_t>(rig.joint_slots[j])];
      glm::mat4 expected;
      if (mesh_slot == kNoParent) {
        expected = product(model, rig.inverse_binds[j]);
      } else {
        const glm::mat4& mesh = models[static_cast<size_t>(mesh_slot)];
        const glm::mat4 inverse = glm::inverse(mesh);
        expected = product(product(inverse, model), rig.inverse_binds[j]);
        // The job's affine inverse (cofactors) and glm's differ in rounding only.
        ExpectNear(palette[j], expected, 1e-5f);
        continue;
      }
      ASSERT_EQ(std::memcmp(&palette[j], &expected, sizeof(glm::mat4)), 0) << "joint " << j;
    }
  }
}

}  // namespace
}  // namespace posecast::anim
