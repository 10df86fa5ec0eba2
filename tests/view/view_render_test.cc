// Headless GPU rendering (EGL surfaceless on llvmpipe): silhouette bounds against projected
// CPU-skinned vertices, transform-feedback readback against CPU skinning, bad input, PNG.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include <glm/gtc/matrix_transform.hpp>

#include "client/skinning/skinning.h"
#include "client/view/headless_context.h"
#include "client/view/png_writer.h"
#include "client/view/renderer.h"
#include "client/view/scene.h"
#include "test_support.h"
#include "view_test_util.h"

// Mesa's llvmpipe keeps some allocations for the process lifetime.
extern "C" const char* __lsan_default_suppressions() {
  return "leak:libEGL_mesa\nleak:libgallium\nleak:swrast_dri\nleak:libLLVM\nleak:libglapi\n"
         "leak:libGLdispatch\nleak:libOpenGL\nleak:libEGL.so\n";
}

namespace posecast::view {
namespace {

class HeadlessTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    context_ = new HeadlessContext;
    std::string error;
    if (!context_->Create(&error)) {
      creation_error_ = error;
      return;
    }
    renderer_ = new Renderer;
    if (!renderer_->Init(&error)) creation_error_ = error;
  }
  static void TearDownTestSuite() {
    delete renderer_;
    delete context_;
    renderer_ = nullptr;
    context_ = nullptr;
  }
  void SetUp() override { ASSERT_EQ(creation_error_, "") << "headless OpenGL unavailable"; }

  static std::vector<glm::vec3> CpuSkin(const skinning::MeshAsset& mesh, std::span<const glm::mat4> palette,
                                        std::span<const float> morph, std::vector<glm::vec3>* normals) {
    skinning::SkinningScratch scratch;
    scratch.Resize(static_cast<int>(palette.size()));
    std::vector<glm::vec3> positions(mesh.mesh.positions.size());
    normals->assign(positions.size(), glm::vec3(0.0f));
    skinning::SkinningJob job;
    job.mesh = &mesh.mesh;
    job.palette = palette;
    job.morph_weights = morph;
    job.scratch = &scratch;
    job.positions = positions;
    if (!mesh.mesh.normals.empty()) job.normals = *normals;
    EXPECT_TRUE(job.Run()) << job.Validate();
    return positions;
  }

  static inline HeadlessContext* context_ = nullptr;
  static inline Renderer* renderer_ = nullptr;
  static inline std::string creation_error_;
};

float Diagonal(std::span<const glm::vec3> points, const glm::mat4& m) {
  Bounds b;
  for (const glm::vec3& p : points) b.Add(glm::vec3(m * glm::vec4(p, 1.0f)));
  return glm::length(b.max - b.min);
}

TEST_F(HeadlessTest, SilhouetteBoundsMatchProjectedCpuVertices) {
  testing::PosedRig rig;
  ASSERT_TRUE(testing::PoseRig("default", 1, 0.37f, &rig));  // walk
  std::string error;
  const int mesh = renderer_->AddMesh(rig.mesh, &error);
  ASSERT_GE(mesh, 0) << error;
  constexpr int kWidth = 640, kHeight = 480;
  Offscreen target;
  ASSERT_TRUE(target.Create(kWidth, kHeight, &error)) << error;
  DrawItem item;
  item.mesh = mesh;
  item.model = rig.model;
  item.palette = rig.palette;
  item.morph_weights = rig.morph_weights;
  // Frame the posed vertices: the walk clip's root travels forward (root motion the daemon
  // extracts), so the rest-pose box is not where the sampled character stands.
  std::vector<glm::vec3> normals;
  const std::vector<glm::vec3> skinned = CpuSkin(rig.mesh, rig.palette, rig.morph_weights, &normals);
  Bounds bounds;
  for (const glm::vec3& p : skinned) bounds.Add(glm::vec3(rig.model * glm::vec4(p, 1.0f)));
  OrbitCamera camera;
  glm::mat4 view, proj;
  camera.Frame(bounds, static_cast<float>(kWidth) / kHeight, &view, &proj);
  target.Bind();
  const glm::vec3 background(0.1f, 0.12f, 0.16f);
  ASSERT_EQ(renderer_->Draw(std::span<const DrawItem>(&item, 1), view, proj, kWidth, kHeight, background), 0);
  std::vector<uint8_t> rgb;
  target.ReadRgb(&rgb);

  // The frame's JSON as the viewer writes it, read back: the projection comes from the file.
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "posecast_view_render_test";
  std::filesystem::create_directories(dir);
  const std::string ids[] = {"demo"};
  ASSERT_TRUE(WriteFrameJson(dir / "frame_0000.json", 42, view, proj, ids, &error)) << error;
  ASSERT_TRUE(WritePng(dir / "frame_0000.png", rgb, kWidth, kHeight, 3, &error)) << error;
  std::ifstream file(dir / "frame_0000.json");
  const nlohmann::json json = nlohmann::json::parse(file);
  EXPECT_EQ(json["tick"], 42);
  EXPECT_EQ(json["entities"], nlohmann::json::array({"demo"}));
  glm::mat4 json_view, json_proj;
  for (int i = 0; i < 16; ++i) {
    json_view[i / 4][i % 4] = json["view"][static_cast<size_t>(i)].get<float>();
    json_proj[i / 4][i % 4] = json["proj"][static_cast<size_t>(i)].get<float>();
  }

  float lo_x = INFINITY, lo_y = INFINITY, hi_x = -INFINITY, hi_y = -INFINITY;
  for (const glm::vec3& p : skinned) {
    const glm::vec4 clip = json_proj * json_view * rig.model * glm::vec4(p, 1.0f);
    const float x = (clip.x / clip.w * 0.5f + 0.5f) * kWidth;
    const float y = (0.5f - clip.y / clip.w * 0.5f) * kHeight;  // image rows top-down
    lo_x = std::min(lo_x, x);
    hi_x = std::max(hi_x, x);
    lo_y = std::min(lo_y, y);
    hi_y = std::max(hi_y, y);
  }
  // Image bounds of every pixel that differs from the background (pixel i spans [i, i+1)).
  const uint8_t bg[3] = {static_cast<uint8_t>(std::lround(background.r * 255)),
                         static_cast<uint8_t>(std::lround(background.g * 255)),
                         static_cast<uint8_t>(std::lround(background.b * 255))};
  int min_x = kWidth, min_y = kHeight, max_x = -1, max_y = -1, lit = 0;
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      const uint8_t* px = &rgb[static_cast<size_t>((y * kWidth + x) * 3)];
      if (std::abs(px[0] - bg[0]) + std::abs(px[1] - bg[1]) + std::abs(px[2] - bg[2]) <= 3) continue;
      ++lit;
      min_x = std::min(min_x, x);
      max_x = std::max(max_x, x);
      min_y = std::min(min_y, y);
      max_y = std::max(max_y, y);
    }
  }
  ASSERT_GT(lit, 1000) << "nothing drawn";
  EXPECT_NEAR(min_x, lo_x, 2.0f);
  EXPECT_NEAR(max_x + 1, hi_x, 2.0f);
  EXPECT_NEAR(min_y, lo_y, 2.0f);
  EXPECT_NEAR(max_y + 1, hi_y, 2.0f);
  // The camera frames the character: it is large and fully inside the image.
  EXPECT_GT(max_y - min_y, kHeight / 3);
  EXPECT_GT(min_x, 0);
  EXPECT_LT(max_x, kWidth - 1);
  EXPECT_GT(min_y, 0);
  EXPECT_LT(max_y, kHeight - 1);
}

void ExpectCaptureMatchesCpu(Renderer* renderer, const skinning::MeshAsset& mesh, const glm::mat4& model,
                             std::span<const glm::mat4> palette, std::span<const float> morph,
                             std::vector<glm::vec3> (*cpu)(const skinning::MeshAsset&, std::span<const glm::mat4>,
                                                           std::span<const float>, std::vector<glm::vec3>*)) {
  std::string error;
  const int id = renderer->AddMesh(mesh, &error);
  ASSERT_GE(id, 0) << error;
  DrawItem item;
  item.mesh = id;
  item.model = model;
  item.palette = palette;
  item.morph_weights = morph;
  const size_t n = mesh.mesh.positions.size();
  std::vector<glm::vec3> gpu(n), gpu_normals(n);
  ASSERT_TRUE(renderer->Capture(item, gpu, gpu_normals, &error)) << error;
  std::vector<glm::vec3> cpu_normals;
  const std::vector<glm::vec3> expected = cpu(mesh, palette, morph, &cpu_normals);
  // H in mesh units (the comparison is mesh-local): diagonal of the skinned vertices.
  const float h = Diagonal(expected, glm::mat4(1.0f));
  float worst = 0.0f, worst_normal = 0.0f;
  for (size_t v = 0; v < n; ++v) {
    worst = std::max(worst, glm::length(gpu[v] - expected[v]));
    if (!mesh.mesh.normals.empty()) {
      const float len = glm::length(gpu_normals[v]);
      if (len > 0.0f) worst_normal = std::max(worst_normal, glm::length(gpu_normals[v] / len - cpu_normals[v]));
    }
  }
  EXPECT_LE(worst, 1e-5f * h) << "H=" << h;
  EXPECT_LE(worst_normal, 1e-4f);
}

TEST_F(HeadlessTest, TransformFeedbackMatchesCpuSkinningOnDefaultCharacter) {
  testing::PosedRig rig;
  ASSERT_TRUE(testing::PoseRig("default", 3, 0.8f, &rig));  // wave
  // The breathing morph at full weight, so the morph path is on.
  std::vector<float> morph(rig.morph_weights.size(), 1.0f);
  ASSERT_FALSE(morph.empty());
  ExpectCaptureMatchesCpu(renderer_, rig.mesh, rig.model, rig.palette, morph, &CpuSkin);
}

TEST_F(HeadlessTest, TransformFeedbackMatchesCpuSkinningOnSharedAssets) {
  POSECAST_REQUIRE_SHARED("assets");
  for (const char* name : {"cesium_man.gltf", "Fox.glb"}) {
    SCOPED_TRACE(name);
    testing::PosedRig rig;
    ASSERT_TRUE(testing::PoseRig((testing::SharedDir() / "assets" / name).string(), 0, 0.5f, &rig));
    ExpectCaptureMatchesCpu(renderer_, rig.mesh, rig.model, rig.palette, {}, &CpuSkin);
  }
}

TEST_F(HeadlessTest, TransformFeedbackMatchesCpuWithTwoSkinSetsAndNonUniformScale) {
  // A strip of vertices each weighted over two JOINTS/WEIGHTS sets (up to 8 influences).
  skinning::MeshAsset asset;
  skinning::SkinMesh& m = asset.mesh;
  m.num_sets = 2;
  constexpr int kJoints = 300;  // more than fit in a uniform array of mat4
  for (int v = 0; v < 40; ++v) {
    const float x = static_cast<float>(v % 10), y = static_cast<float>(v / 10);
    m.positions.push_back({x, y, 0.1f * x * y});
    m.normals.push_back(glm::normalize(glm::vec3(0.1f * x, 0.2f, 1.0f)));
    for (int s = 0; s < 2; ++s) {
      const uint32_t base = static_cast<uint32_t>((v * 7 + s * 131) % (kJoints - 4));
      m.joints.push_back({base, base + 1, base + 2, base + 3});
      m.weights.push_back(glm::vec4(0.1f, 0.2f, 0.05f, 0.15f) * (s == 0 ? 1.0f : 1.0f));
    }
  }
  for (int v = 0; v + 11 < 40; ++v) {
    if (v % 10 == 9) continue;
    const uint32_t a = static_cast<uint32_t>(v);
    m.indices.insert(m.indices.end(), {a, a + 1, a + 10, a + 1, a + 11, a + 10});
  }
  ASSERT_EQ(m.Finalize(), "");
  asset.num_joints = kJoints;
  std::vector<glm::mat4> palette;
  for (int j = 0; j < kJoints; ++j) {
    const float f = static_cast<float>(j);
    palette.push_back(glm::translate(glm::mat4(1.0f), glm::vec3(0.01f * f, -0.02f * f, 0.5f)) *
                      glm::rotate(glm::mat4(1.0f), 0.05f * f, glm::normalize(glm::vec3(1, f, 2))) *
                      glm::scale(glm::mat4(1.0f), glm::vec3(1.0f + 0.002f * f, 0.7f, 1.3f)));
  }
  ExpectCaptureMatchesCpu(renderer_, asset, glm::mat4(1.0f), palette, {}, &CpuSkin);
}

TEST_F(HeadlessTest, MismatchedPaletteIsRefusedNotDrawn) {
  testing::PosedRig rig;
  ASSERT_TRUE(testing::PoseRig("default", 0, 0.0f, &rig));
  std::string error;
  const int mesh = renderer_->AddMesh(rig.mesh, &error);
  ASSERT_GE(mesh, 0) << error;
  DrawItem item;
  item.mesh = mesh;
  item.palette = std::span<const glm::mat4>(rig.palette).first(rig.palette.size() - 1);
  EXPECT_NE(renderer_->Check(item).find("palette has"), std::string::npos);
  const float too_many[5] = {};
  item.palette = rig.palette;
  item.morph_weights = too_many;
  EXPECT_NE(renderer_->Check(item).find("morph weights"), std::string::npos);
  item.morph_weights = {};
  EXPECT_EQ(renderer_->Check(item), "");
  DrawItem bad = item;
  bad.palette = {};
  const DrawItem items[] = {bad, item};
  Offscreen target;
  ASSERT_TRUE(target.Create(64, 64, &error)) << error;
  target.Bind();
  EXPECT_EQ(renderer_->Draw(items, glm::mat4(1.0f), glm::mat4(1.0f), 64, 64, glm::vec3(0.0f)), 1);
  std::vector<glm::vec3> out(rig.mesh.mesh.positions.size());
  EXPECT_FALSE(renderer_->Capture(bad, out, {}, &error));
}

TEST(PngWriter, RoundTripsThroughZlib) {
  constexpr int kW = 5, kH = 3;
  std::vector<uint8_t> rgb(kW * kH * 3);
  for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<uint8_t>(i * 37);
  std::vector<uint8_t> png;
  std::string error;
  ASSERT_TRUE(EncodePng(rgb, kW, kH, 3, &png, &error)) << error;
  const uint8_t signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  ASSERT_TRUE(std::equal(signature, signature + 8, png.begin()));
  // Walk the chunks: IHDR fields, CRCs, then inflate IDAT and strip the filter bytes.
  size_t at = 8;
  std::vector<uint8_t> idat;
  auto u32 = [&](size_t i) {
    return (uint32_t{png[i]} << 24) | (uint32_t{png[i + 1]} << 16) | (uint32_t{png[i + 2]} << 8) | png[i + 3];
  };
  std::vector<std::string> types;
  while (at + 12 <= png.size()) {
    const uint32_t len = u32(at);
    const std::string type(png.begin() + static_cast<long>(at + 4), png.begin() + static_cast<long>(at + 8));
    types.push_back(type);
    const uint32_t crc = static_cast<uint32_t>(crc32(0, png.data() + at + 4, len + 4));
    EXPECT_EQ(crc, u32(at + 8 + len)) << type;
    if (type == "IHDR") {
      EXPECT_EQ(u32(at + 8), static_cast<uint32_t>(kW));
      EXPECT_EQ(u32(at + 12), static_cast<uint32_t>(kH));
      EXPECT_EQ(png[at + 16], 8);   // bit depth
      EXPECT_EQ(png[at + 17], 2);   // RGB
      EXPECT_EQ(png[at + 20], 0);   // not interlaced
    }
    if (type == "IDAT") idat.insert(idat.end(), png.begin() + static_cast<long>(at + 8), png.begin() + static_cast<long>(at + 8 + len));
    at += 12 + len;
  }
  EXPECT_EQ(types, (std::vector<std::string>{"IHDR", "IDAT", "IEND"}));
  std::vector<uint8_t> raw((kW * 3 + 1) * kH);
  uLongf raw_size = static_cast<uLongf>(raw.size());
  ASSERT_EQ(uncompress(raw.data(), &raw_size, idat.data(), static_cast<uLong>(idat.size())), Z_OK);
  ASSERT_EQ(raw_size, raw.size());
  for (int y = 0; y < kH; ++y) {
    EXPECT_EQ(raw[static_cast<size_t>(y * (kW * 3 + 1))], 0);
    EXPECT_TRUE(std::equal(rgb.begin() + y * kW * 3, rgb.begin() + (y + 1) * kW * 3,
                           raw.begin() + y * (kW * 3 + 1) + 1));
  }
  EXPECT_FALSE(EncodePng(rgb, kW, kH + 1, 3, &png, &error));
}

TEST(Scene, GridPlacementSpreadsEntitiesAndKeepsSingleOnesInPlace) {
  const glm::mat4 model = glm::translate(glm::mat4(1.0f), glm::vec3(5, 1, 7));
  EXPECT_EQ(GridPlacement(model, 0, 1, 2.0f), model);
  std::vector<glm::vec3> cells;
  for (int i = 0; i < 16; ++i) cells.push_back(glm::vec3(GridPlacement(model, i, 16, 2.0f)[3]));
  for (size_t i = 0; i < cells.size(); ++i) {
    EXPECT_EQ(cells[i].y, 1.0f);
    for (size_t j = i + 1; j < cells.size(); ++j) EXPECT_GE(glm::length(cells[i] - cells[j]), 2.0f - 1e-5f);
  }
}

}  // namespace
}  // namespace posecast::view
