// CPU reference skinning: analytic cases for LBS, normals, skin sets, morphs, dual quaternions;
// CesiumMan and Fox against `posecast eval --vertices`.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include <glm/gtc/matrix_transform.hpp>

#include "client/skinning/skinning.h"
#include "test_support.h"
#include "view_test_util.h"

namespace posecast::skinning {
namespace {

// One vertex, `sets` skin sets.
SkinMesh OneVertex(glm::vec3 p, glm::vec3 n, std::vector<std::array<uint32_t, 4>> joints,
                   std::vector<glm::vec4> weights) {
  SkinMesh m;
  m.positions = {p};
  m.normals = {n};
  m.num_sets = static_cast<int>(joints.size());
  m.joints = std::move(joints);
  m.weights = std::move(weights);
  EXPECT_EQ(m.Finalize(), "");
  return m;
}

struct Result {
  glm::vec3 p, n;
};

Result Skin(const SkinMesh& m, std::span<const glm::mat4> palette, Method method,
            std::span<const float> morph = {}) {
  SkinningScratch scratch;
  scratch.Resize(static_cast<int>(palette.size()));
  std::vector<glm::vec3> p(m.positions.size()), n(m.positions.size());
  SkinningJob job;
  job.mesh = &m;
  job.palette = palette;
  job.morph_weights = morph;
  job.method = method;
  job.scratch = &scratch;
  job.positions = p;
  job.normals = n;
  EXPECT_EQ(job.Validate(), "");
  EXPECT_TRUE(job.Run());
  return {p[0], n[0]};
}

void ExpectNear(glm::vec3 a, glm::vec3 b, float tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

TEST(CpuSkinning, LinearBlendIsWeightedSumOfJointTransforms) {
  const glm::mat4 a = glm::translate(glm::mat4(1.0f), glm::vec3(1, 0, 0));
  const glm::mat4 b = glm::rotate(glm::mat4(1.0f), glm::radians(90.0f), glm::vec3(0, 0, 1));
  const SkinMesh m = OneVertex({1, 0, 0}, {0, 1, 0}, {{0, 1, 0, 0}}, {{0.25f, 0.75f, 0, 0}});
  const glm::mat4 palette[] = {a, b};
  // 0.25 * (2,0,0) + 0.75 * (0,1,0)
  ExpectNear(Skin(m, palette, Method::kLinearBlend).p, {0.5f, 0.75f, 0.0f}, 1e-6f);
}

TEST(CpuSkinning, EverySkinSetContributes) {
  const glm::mat4 palette[] = {glm::translate(glm::mat4(1.0f), glm::vec3(0, 10, 0)),
                               glm::translate(glm::mat4(1.0f), glm::vec3(0, 0, 100)),
                               glm::mat4(1.0f)};
  // Set 0: joint 0 weight 0.5; set 1: joint 1 weight 0.3, joint 2 weight 0.2.
  const SkinMesh m = OneVertex({1, 2, 3}, {0, 0, 1}, {{0, 0, 0, 0}, {1, 2, 0, 0}},
                               {{0.5f, 0, 0, 0}, {0.3f, 0.2f, 0, 0}});
  ExpectNear(Skin(m, palette, Method::kLinearBlend).p, {1.0f, 2.0f + 5.0f, 3.0f + 30.0f}, 1e-5f);
  EXPECT_EQ(m.min_palette_size(), 3);
}

TEST(CpuSkinning, NormalsUseInverseTransposeUnderNonUniformScale) {
  // A 45-degree plane x = y has normal (1,-1,0)/sqrt2. Scaling x by 2 maps the plane to x = 2y,
  // whose normal is (1,-2,0)/sqrt5 (not the naively scaled (2,-1,0)).
  const glm::mat4 scale = glm::scale(glm::mat4(1.0f), glm::vec3(2, 1, 1));
  const SkinMesh m = OneVertex({1, 1, 0}, glm::normalize(glm::vec3(1, -1, 0)), {{0, 0, 0, 0}},
                               {{1, 0, 0, 0}});
  const glm::mat4 palette[] = {scale};
  const Result r = Skin(m, palette, Method::kLinearBlend);
  ExpectNear(r.p, {2, 1, 0}, 1e-6f);
  ExpectNear(r.n, glm::normalize(glm::vec3(1, -2, 0)), 1e-6f);
  // Dual quaternions carry the stretch the same way.
  const Result d = Skin(m, palette, Method::kDualQuaternion);
  ExpectNear(d.p, {2, 1, 0}, 1e-5f);
  ExpectNear(d.n, glm::normalize(glm::vec3(1, -2, 0)), 1e-5f);
}

TEST(CpuSkinning, MorphTargetsApplyBeforeSkinning) {
  SkinMesh m = OneVertex({0, 0, 0}, {0, 0, 1}, {{0, 0, 0, 0}}, {{1, 0, 0, 0}});
  m.num_targets = 2;
  m.target_positions = {{1, 0, 0}, {0, 2, 0}};
  m.target_normals = {{0, 0, 0}, {0, 0, 0}};
  ASSERT_EQ(m.Finalize(), "");
  const glm::mat4 palette[] = {glm::translate(glm::mat4(1.0f), glm::vec3(0, 0, 5))};
  const float weights[] = {0.5f, 0.25f};
  ExpectNear(Skin(m, palette, Method::kLinearBlend, weights).p, {0.5f, 0.5f, 5.0f}, 1e-6f);
}

TEST(CpuSkinning, DualQuaternionMatchesLinearForOneRigidJoint) {
  const glm::mat4 rigid = glm::translate(glm::mat4(1.0f), glm::vec3(0.3f, -2, 7)) *
                          glm::rotate(glm::mat4(1.0f), 1.1f, glm::normalize(glm::vec3(1, 2, 3)));
  const SkinMesh m = OneVertex({0.5f, 1.5f, -2}, glm::normalize(glm::vec3(1, 1, 0)), {{0, 0, 0, 0}},
                               {{1, 0, 0, 0}});
  const glm::mat4 palette[] = {rigid};
  const Result lbs = Skin(m, palette, Method::kLinearBlend);
  const Result dqs = Skin(m, palette, Method::kDualQuaternion);
  ExpectNear(dqs.p, lbs.p, 1e-5f);
  ExpectNear(dqs.n, lbs.n, 1e-5f);
}

TEST(CpuSkinning, DualQuaternionAvoidsTwistCollapse) {
  // Half the weight on a joint twisted 180 degrees about the bone axis (Y): linear blending
  // averages (1,0,0) and (-1,0,0) into the axis; dual quaternions keep the radius.
  const glm::mat4 palette[] = {glm::mat4(1.0f),
                               glm::rotate(glm::mat4(1.0f), glm::radians(179.0f), glm::vec3(0, 1, 0))};
  const SkinMesh m = OneVertex({1, 0.5f, 0}, {1, 0, 0}, {{0, 1, 0, 0}}, {{0.5f, 0.5f, 0, 0}});
  const Result lbs = Skin(m, palette, Method::kLinearBlend);
  const Result dqs = Skin(m, palette, Method::kDualQuaternion);
  EXPECT_LT(glm::length(glm::vec2(lbs.p.x, lbs.p.z)), 0.01f);
  EXPECT_NEAR(glm::length(glm::vec2(dqs.p.x, dqs.p.z)), 1.0f, 1e-5f);
  EXPECT_NEAR(dqs.p.y, 0.5f, 1e-6f);
}

TEST(CpuSkinning, PolarDecompositionReproducesTheMatrix) {
  const glm::mat3 a = glm::mat3(glm::rotate(glm::mat4(1.0f), 0.7f, glm::normalize(glm::vec3(3, 1, 2)))) *
                      glm::mat3(glm::scale(glm::mat4(1.0f), glm::vec3(1.5f, 0.5f, -2.0f)));
  glm::quat q;
  glm::mat3 s;
  PolarDecompose(a, &q, &s);
  const glm::mat3 back = glm::mat3_cast(q) * s;
  for (int c = 0; c < 3; ++c) ExpectNear(back[c], a[c], 1e-5f);
  EXPECT_NEAR(glm::length(q), 1.0f, 1e-6f);
}

TEST(CpuSkinning, ValidateRejectsShortPaletteAndBadSizes) {
  const SkinMesh m = OneVertex({0, 0, 0}, {0, 0, 1}, {{0, 3, 0, 0}}, {{0.5f, 0.5f, 0, 0}});
  const glm::mat4 palette[3] = {};
  SkinningScratch scratch;
  scratch.Resize(3);
  std::vector<glm::vec3> p(1);
  SkinningJob job;
  job.mesh = &m;
  job.palette = palette;
  job.scratch = &scratch;
  job.positions = p;
  EXPECT_NE(job.Validate().find("palette has 3 joints, mesh needs 4"), std::string::npos);
  EXPECT_FALSE(job.Run());
  const glm::mat4 good[4] = {glm::mat4(1.0f), glm::mat4(1.0f), glm::mat4(1.0f), glm::mat4(1.0f)};
  job.palette = good;
  EXPECT_NE(job.Validate(), "");  // scratch sized for 3
  scratch.Resize(4);
  EXPECT_EQ(job.Validate(), "");
  const float morph[] = {1.0f};
  job.morph_weights = morph;
  EXPECT_NE(job.Validate(), "");  // mesh has no targets
  job.morph_weights = {};
  std::vector<glm::vec3> wrong(2);
  job.positions = wrong;
  EXPECT_NE(job.Validate(), "");
}

TEST(CpuSkinning, FinalizeRejectsInconsistentMeshes) {
  SkinMesh m;
  m.positions = {{0, 0, 0}};
  m.num_sets = 1;
  EXPECT_NE(m.Finalize(), "");  // no joints/weights for the set
  m.joints = {{0, 0, 0, 0}};
  m.weights = {glm::vec4(1, 0, 0, 0)};
  m.indices = {0, 0, 1};
  EXPECT_NE(m.Finalize().find("out of range"), std::string::npos);
  m.indices = {0, 0, 0};
  m.weights = {glm::vec4(NAN, 0, 0, 0)};
  EXPECT_NE(m.Finalize(), "");
}

TEST(CpuSkinning, MeshAssetRejectsGarbage) {
  const uint8_t garbage[] = {'g', 'l', 'T', 'F', 2, 0, 0, 0, 99, 0, 0, 0};
  MeshAsset asset;
  std::string error;
  EXPECT_FALSE(LoadMeshAsset(garbage, "garbage.glb", 0, &asset, &error));
  EXPECT_NE(error.find("garbage.glb"), std::string::npos) << error;
}

// CPU skinning of the eval palette, times world(meshNode), against eval's own vertices.
void CompareWithEval(const std::string& file, int clip, const char* times) {
  testing::PosedRig rig;
  ASSERT_TRUE(testing::PoseRig(file, clip, 0.0f, &rig));
  const std::string command = (testing::BinaryDir() / "server/posecast").string() + " eval '" + file +
                              "' --clip " + std::to_string(clip) + " --times " + times + " --vertices";
  std::FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string text;
  char buffer[65536];
  for (size_t got; (got = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) text.append(buffer, got);
  ASSERT_EQ(pclose(pipe), 0) << command;
  const nlohmann::json out = nlohmann::json::parse(text);
  const MeshAsset& mesh = rig.mesh;
  ASSERT_FALSE(mesh.primitive_vertices.empty());
  const auto [first, count] = mesh.primitive_vertices[0];
  // H = world bbox diagonal of the bind pose.
  glm::vec3 lo(INFINITY), hi(-INFINITY);
  for (const glm::vec3& p : mesh.mesh.positions) {
    const glm::vec3 w(rig.model * glm::vec4(p, 1.0f));
    lo = glm::min(lo, w);
    hi = glm::max(hi, w);
  }
  const float h = glm::length(hi - lo);
  SkinningScratch scratch;
  scratch.Resize(mesh.num_joints);
  std::vector<glm::vec3> skinned(mesh.mesh.positions.size());
  ASSERT_FALSE(out["frames"].empty());
  for (const nlohmann::json& frame : out["frames"]) {
    std::vector<glm::mat4> palette;
    for (const nlohmann::json& m : frame["palette"]) {
      glm::mat4 p;
      for (int i = 0; i < 16; ++i) p[i / 4][i % 4] = m[static_cast<size_t>(i)].get<float>();
      palette.push_back(p);
    }
    std::vector<float> morph;
    if (frame.contains("morph_weights")) morph = frame["morph_weights"].get<std::vector<float>>();
    SkinningJob job;
    job.mesh = &mesh.mesh;
    job.palette = palette;
    job.morph_weights = morph;
    job.scratch = &scratch;
    job.positions = skinned;
    ASSERT_TRUE(job.Run()) << job.Validate();
    const nlohmann::json& expected = frame["skinned_positions"];
    ASSERT_EQ(expected.size(), static_cast<size_t>(count));
    float worst = 0.0f;
    for (int v = 0; v < count; ++v) {
      const glm::vec3 world(rig.model * glm::vec4(skinned[static_cast<size_t>(first + v)], 1.0f));
      const nlohmann::json& e = expected[static_cast<size_t>(v)];
      worst = std::max(worst, glm::length(world - glm::vec3(e[0].get<float>(), e[1].get<float>(),
                                                           e[2].get<float>())));
    }
    EXPECT_LE(worst, 1e-5f * h) << file << " t=" << frame["t"] << " H=" << h;
  }
}

TEST(CpuSkinning, CesiumManTimesModelEqualsEvalVertices) {
  POSECAST_REQUIRE_SHARED("assets");
  CompareWithEval((testing::SharedDir() / "assets/cesium_man.gltf").string(), 0, "0,0.37,1.25");
}

TEST(CpuSkinning, FoxTimesModelEqualsEvalVertices) {
  POSECAST_REQUIRE_SHARED("assets");
  CompareWithEval((testing::SharedDir() / "assets/Fox.glb").string(), 2, "0,0.4,0.9");
}

}  // namespace
}  // namespace posecast::skinning
