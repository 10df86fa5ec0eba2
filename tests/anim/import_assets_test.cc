// Real files from ../shared/assets: every file loads, the facts listed in its README hold, and
// sampled poses are continuous (no joint jumps more than 1% of the rig's size in 1 ms except at
// STEP keys).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "anim/import/gltf_import.h"
#include "anim/local_to_model_job.h"
#include "anim/sampling_job.h"
#include "test_support.h"

namespace posecast::anim::import {
namespace {

using ::posecast::testing::SharedDir;

Asset Load(const std::string& file) {
  Asset asset;
  std::string error;
  EXPECT_TRUE(ImportFile(SharedDir() / "assets" / file, &asset, &error)) << error;
  return asset;
}

struct ClipFact {
  std::string name;
  int channels;
  double end_seconds;  // README "duration": the last key time, 3 decimals
  std::set<std::string> interpolations;
  std::set<std::string> paths;
};

struct FileFact {
  std::string file;
  int nodes;
  int skins;
  int joints;  // of skin 0
  std::vector<ClipFact> clips;
  int skinned_vertices;  // primitive 0 of skin 0's mesh; -1 without skins
  int morph_targets;     // of the first mesh with targets (0 when none)
};

// Transcribed from ../shared/assets/README.md ("Facts" table).
const std::vector<FileFact>& Facts() {
  static const std::vector<FileFact> facts = {
      {"Fox.glb",
       26,
       1,
       24,
       {{"Survey", 21, 3.417, {"LINEAR"}, {"rotation", "translation"}},
        {"Walk", 21, 0.708, {"LINEAR"}, {"rotation", "translation"}},
        {"Run", 21, 1.158, {"LINEAR"}, {"rotation", "translation"}}},
       1728,
       0},
      {"MorphStressTest.gltf",
       1,
       0,
       0,
       {{"Individuals", 1, 9.333, {"LINEAR"}, {"weights"}},
        {"Pulse", 1, 6.333, {"LINEAR"}, {"weights"}},
        {"TheWave", 1, 1.958, {"LINEAR"}, {"weights"}}},
       -1,
       8},
      {"SimpleSkin.gltf", 3, 1, 2, {{"#0", 1, 5.5, {"LINEAR"}, {"rotation"}}}, 10, 0},
      {"box_animated.gltf",
       4,
       0,
       0,
       {{"#0", 2, 3.708, {"LINEAR"}, {"rotation", "translation"}}},
       -1,
       0},
      {"cesium_man.gltf",
       22,
       1,
       19,
       {{"#0", 57, 2.0, {"LINEAR"}, {"rotation", "scale", "translation"}}},
       3273,
       0},
      {"interpolation_test.gltf",
       12,
       0,
       0,
       {{"Step Scale", 1, 1.667, {"STEP"}, {"scale"}},
        {"Linear Scale", 1, 1.667, {"CUBICSPLINE"}, {"scale"}},
        {"CubicSpline Scale", 1, 1.667, {"CUBICSPLINE"}, {"scale"}},
        {"Step Rotation", 1, 1.708, {"STEP"}, {"rotation"}},
        {"CubicSpline Rotation", 1, 1.708, {"CUBICSPLINE"}, {"rotation"}},
        {"Linear Rotation", 1, 1.708, {"LINEAR"}, {"rotation"}},
        {"Step Translation", 1, 1.708, {"STEP"}, {"translation"}},
        {"CubicSpline Translation", 1, 1.667, {"CUBICSPLINE"}, {"translation"}},
        {"Linear Translation", 1, 1.667, {"LINEAR"}, {"translation"}}},
       -1,
       0},
      {"rigged_simple.gltf",
       5,
       1,
       2,
       {{"#0", 3, 2.083, {"LINEAR"}, {"rotation", "scale", "translation"}}},
       160,
       0},
  };
  return facts;
}

std::string InterpolationName(Interpolation i) {
  return i == Interpolation::kStep     ? "STEP"
         : i == Interpolation::kLinear ? "LINEAR"
                                       : "CUBICSPLINE";
}

std::string PathName(TrackPath p) {
  switch (p) {
    case TrackPath::kTranslation:
      return "translation";
    case TrackPath::kRotation:
      return "rotation";
    case TrackPath::kScale:
      return "scale";
    case TrackPath::kWeights:
      return "weights";
  }
  return "?";
}

TEST(ImportAssets, EveryFileInTheFolderLoads) {
  POSECAST_REQUIRE_SHARED("assets");
  int loaded = 0;
  for (const auto& entry : std::filesystem::directory_iterator(SharedDir() / "assets")) {
    const std::string ext = entry.path().extension().string();
    if (ext != ".gltf" && ext != ".glb") continue;
    Asset asset;
    std::string error;
    EXPECT_TRUE(ImportFile(entry.path(), &asset, &error)) << error;
    ++loaded;
  }
  EXPECT_EQ(loaded, static_cast<int>(Facts().size()));
}

TEST(ImportAssets, ReadmeFacts) {
  POSECAST_REQUIRE_SHARED("assets");
  for (const FileFact& fact : Facts()) {
    SCOPED_TRACE(fact.file);
    const Asset asset = Load(fact.file);
    EXPECT_EQ(asset.num_nodes, fact.nodes);
    ASSERT_EQ(static_cast<int>(asset.skins.size()), fact.skins);
    if (fact.skins > 0) {
      EXPECT_EQ(asset.skins[0].skeleton.num_joints(), fact.joints);
    }
    // The node rig sees every channel of every animation.
    ASSERT_EQ(asset.nodes.clips.size(), fact.clips.size());
    for (size_t c = 0; c < fact.clips.size(); ++c) {
      const Clip& clip = asset.nodes.clips[c];
      const ClipFact& expected = fact.clips[c];
      SCOPED_TRACE(expected.name);
      EXPECT_EQ(clip.name, expected.name);
      EXPECT_EQ(clip.num_tracks(), expected.channels);
      EXPECT_NEAR(clip.end_time, expected.end_seconds, 0.0005);
      std::set<std::string> interpolations, paths;
      for (const Track& t : clip.tracks) {
        interpolations.insert(InterpolationName(t.interpolation));
        paths.insert(PathName(t.path));
      }
      EXPECT_EQ(interpolations, expected.interpolations);
      EXPECT_EQ(paths, expected.paths);
      // Every skin rig carries the same animation list, by index.
      for (const Rig& rig : asset.skins) EXPECT_EQ(rig.clips[c].name, expected.name);
    }
    if (fact.skinned_vertices >= 0) {
      const Rig& rig = asset.skins[0];
      ASSERT_GE(rig.mesh, 0);
      const Primitive& p = asset.meshes[static_cast<size_t>(rig.mesh)].primitives[0];
      EXPECT_EQ(static_cast<int>(p.positions.size()), fact.skinned_vertices);
      ASSERT_FALSE(p.joints.empty());
      EXPECT_EQ(p.joints[0].size(), p.positions.size());
    }
    int targets = 0;
    for (const Mesh& m : asset.meshes) targets = std::max(targets, m.num_targets());
    EXPECT_EQ(targets, fact.morph_targets);
  }
}

TEST(ImportAssets, SkinOrderIsKeptAndParentsComeFirst) {
  POSECAST_REQUIRE_SHARED("assets");
  const Asset cesium = Load("cesium_man.gltf");
  ASSERT_EQ(cesium.skins.size(), 1u);
  const Skeleton& cs = cesium.skins[0].skeleton;
  const std::vector<int> cesium_order = {2,  11, 12, 19, 20, 16, 13, 17, 14, 18,
                                         15, 7,  3,  8,  4,  9,  5,  10, 6};
  ASSERT_EQ(cs.num_joints(), static_cast<int>(cesium_order.size()));
  for (size_t j = 0; j < cesium_order.size(); ++j) {
    EXPECT_EQ(cs.source_nodes[static_cast<size_t>(cs.joint_slots[j])], cesium_order[j]) << j;
    std::string unnamed = "#";
    unnamed.append(std::to_string(cesium_order[j]));
    EXPECT_EQ(cs.names[static_cast<size_t>(cs.joint_slots[j])], unnamed);
  }
  const Asset fox = Load("Fox.glb");
  ASSERT_EQ(fox.skins.size(), 1u);
  const Skeleton& fs = fox.skins[0].skeleton;
  const std::vector<std::string> fox_order = {
      "_rootJoint",        "b_Root_00",        "b_Hip_01",          "b_Spine01_02",
      "b_Spine02_03",      "b_Neck_04",        "b_Head_05",         "b_RightUpperArm_06",
      "b_RightForeArm_07", "b_RightHand_08",   "b_LeftUpperArm_09", "b_LeftForeArm_010",
      "b_LeftHand_011",    "b_Tail01_012",     "b_Tail02_013",      "b_Tail03_014",
      "b_LeftLeg01_015",   "b_LeftLeg02_016",  "b_LeftFoot01_017",  "b_LeftFoot02_018",
      "b_RightLeg01_019",  "b_RightLeg02_020", "b_RightFoot01_021", "b_RightFoot02_022"};
  ASSERT_EQ(fs.num_joints(), static_cast<int>(fox_order.size()));
  for (size_t j = 0; j < fox_order.size(); ++j) {
    EXPECT_EQ(fs.names[static_cast<size_t>(fs.joint_slots[j])], fox_order[j]) << j;
  }
  for (const Skeleton* s : {&cs, &fs}) {
    EXPECT_EQ(s->Validate(), "");
    for (int i = 0; i < s->num_slots(); ++i) EXPECT_LT(s->parents[static_cast<size_t>(i)], i);
    EXPECT_NE(s->mesh_slot, kNoParent);
  }
}

TEST(ImportAssets, PositionBoundingBoxes) {
  POSECAST_REQUIRE_SHARED("assets");
  struct Box {
    std::string file;
    glm::dvec3 min, max;
  };
  const Box boxes[] = {
      {"cesium_man.gltf",
       {-0.13099999725818637, -0.5691370964050293, 0.0},
       {0.1809539943933487, 0.569136917591095, 1.5065499544143677}},
      {"Fox.glb",
       {-12.592718124389648, -0.12174476683139801, -88.09500122070312},
       {12.592718124389648, 78.90718841552734, 66.62486267089844}},
  };
  for (const Box& box : boxes) {
    SCOPED_TRACE(box.file);
    const Asset asset = Load(box.file);
    ASSERT_FALSE(asset.skins.empty());
    const Primitive& p = asset.meshes[static_cast<size_t>(asset.skins[0].mesh)].primitives[0];
    for (int i = 0; i < 3; ++i) {
      EXPECT_FLOAT_EQ(p.min[i], static_cast<float>(box.min[i])) << i;
      EXPECT_FLOAT_EQ(p.max[i], static_cast<float>(box.max[i])) << i;
    }
  }
}

// World matrices of every slot at time t (no wrapping: tracks clamp).
std::vector<glm::mat4> Models(const Rig& rig, const Clip* clip, float t, SamplingContext* context) {
  const Skeleton& s = rig.skeleton;
  std::vector<Transform> locals = s.rest_pose;
  std::vector<glm::mat4> models(locals.size());
  if (clip != nullptr) {
    SamplingJob sampling;
    sampling.skeleton = &s;
    sampling.clip = clip;
    sampling.time = t;
    sampling.context = context;
    sampling.output = locals;
    EXPECT_TRUE(sampling.Run());
  }
  LocalToModelJob fk;
  fk.skeleton = &s;
  fk.input = locals;
  fk.output = models;
  EXPECT_TRUE(fk.Run());
  return models;
}

// Diagonal of the world-space box of the rest-pose skinned vertices (all primitives).
double RigSize(const Asset& asset, const Rig& rig) {
  const Skeleton& s = rig.skeleton;
  const std::vector<glm::mat4> models = Models(rig, nullptr, 0.0f, nullptr);
  glm::dvec3 lo(1e30), hi(-1e30);
  for (const Primitive& p : asset.meshes[static_cast<size_t>(rig.mesh)].primitives) {
    for (size_t v = 0; v < p.positions.size(); ++v) {
      glm::dvec3 sum(0.0);
      for (size_t set = 0; set < p.joints.size(); ++set) {
        for (int k = 0; k < 4; ++k) {
          const uint32_t j = p.joints[set][v][k];
          const glm::mat4 m = models[static_cast<size_t>(s.joint_slots[j])] * s.inverse_binds[j];
          sum += double{p.weights[set][v][k]} * glm::dvec3(m * glm::vec4(p.positions[v], 1.0f));
        }
      }
      lo = glm::min(lo, sum);
      hi = glm::max(hi, sum);
    }
  }
  return glm::length(hi - lo);
}

TEST(ImportAssets, JointsMoveContinuouslyExceptAtStepKeys) {
  POSECAST_REQUIRE_SHARED("assets");
  const std::map<std::string, std::pair<double, double>> expected_size = {
      // Loose sanity bounds from the README's notes (CesiumMan ~1.5 m, Fox ~79 units tall).
      {"cesium_man.gltf", {1.4, 2.5}},
      {"Fox.glb", {75.0, 200.0}},
      {"SimpleSkin.gltf", {0.1, 100.0}},
      {"rigged_simple.gltf", {0.1, 100.0}}};
  for (const auto& [file, bounds] : expected_size) {
    SCOPED_TRACE(file);
    const Asset asset = Load(file);
    ASSERT_FALSE(asset.skins.empty());
    const Rig& rig = asset.skins[0];
    const double size = RigSize(asset, rig);
    EXPECT_GT(size, bounds.first);
    EXPECT_LT(size, bounds.second);
    const double limit = 0.01 * size;
    for (const Clip& clip : rig.clips) {
      SCOPED_TRACE(clip.name);
      SamplingContext context;
      context.Resize(clip.num_tracks());
      std::vector<float> step_times;
      for (const Track& t : clip.tracks) {
        if (t.interpolation != Interpolation::kStep) continue;
        for (uint32_t k = 0; k < t.num_keys; ++k) step_times.push_back(clip.times[t.first_key + k]);
      }
      const double dt = 0.001;
      std::vector<glm::mat4> previous = Models(rig, &clip, clip.start_time, &context);
      double worst = 0.0;
      for (double t = clip.start_time + dt; t <= clip.end_time + dt; t += dt) {
        const std::vector<glm::mat4> now = Models(rig, &clip, static_cast<float>(t), &context);
        const bool crosses_step = std::any_of(step_times.begin(), step_times.end(),
                                              [&](float k) { return k > t - dt && k <= t; });
        for (int16_t slot : rig.skeleton.joint_slots) {
          const double d = glm::length(glm::dvec3(now[static_cast<size_t>(slot)][3]) -
                                       glm::dvec3(previous[static_cast<size_t>(slot)][3]));
          if (!crosses_step) worst = std::max(worst, d);
        }
        previous = now;
      }
      EXPECT_LE(worst, limit) << "largest 1 ms joint move " << worst << ", rig size " << size;
    }
  }
}

}  // namespace
}  // namespace posecast::anim::import
