// `posecast eval` as tools outside the project use it: runs the built binary on the shared
// assets and checks the JSON on stdout (one object), the exit status and stderr (only import
// warnings on success).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "anim/import/gltf_import.h"
#include "test_support.h"

namespace posecast {
namespace {

using Json = nlohmann::json;
using ::posecast::testing::BinaryDir;
using ::posecast::testing::SharedDir;

struct RunResult {
  int status = -1;
  std::string out;
  std::string err;
};

std::string ReadAll(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::string Quote(const std::string& s) {
  std::string q(1, '\'');
  for (char c : s) q.append(c == '\'' ? std::string("'\\''") : std::string(1, c));
  q.push_back('\'');
  return q;
}

RunResult Eval(const std::vector<std::string>& args) {
  std::string name = "posecast_eval_cli_";
  name.append(std::to_string(::getpid()));
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / name;
  std::filesystem::create_directories(dir);
  std::string cmd = Quote((BinaryDir() / "server" / "posecast").string());
  cmd.append(" eval");
  for (const std::string& a : args) cmd.append(" ").append(Quote(a));
  cmd.append(" >").append(Quote((dir / "out").string()));
  cmd.append(" 2>").append(Quote((dir / "err").string()));
  RunResult r;
  const int raw = std::system(cmd.c_str());
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = ReadAll(dir / "out");
  r.err = ReadAll(dir / "err");
  std::filesystem::remove_all(dir);
  return r;
}

std::string Asset(const char* name) { return (SharedDir() / "assets" / name).string(); }

// Success: one JSON object on stdout; stderr holds nothing but import warnings (into *warnings).
Json EvalJson(const std::vector<std::string>& args, std::string* warnings = nullptr) {
  const RunResult r = Eval(args);
  EXPECT_EQ(r.status, 0) << r.err;
  std::istringstream lines(r.err);
  for (std::string line; std::getline(lines, line);) {
    EXPECT_EQ(line.rfind("posecast eval: warning: ", 0), 0u) << r.err;
  }
  if (warnings != nullptr) *warnings = r.err;
  Json j = Json::parse(r.out, nullptr, false);
  EXPECT_TRUE(j.is_object()) << r.out.substr(0, 200);
  return j;
}

glm::mat4 Mat(const Json& a) {
  glm::mat4 m;
  for (int i = 0; i < 16; ++i) m[i / 4][i % 4] = a[static_cast<size_t>(i)].get<float>();
  return m;
}

void ExpectFiniteNumbers(const Json& j) {
  if (j.is_number()) {
    EXPECT_TRUE(std::isfinite(j.get<double>()));
  } else if (j.is_array() || j.is_object()) {
    for (const Json& e : j) ExpectFiniteNumbers(e);
  }
}

// Sum_i w_i * joint_world_i * IBM_i * v from the JSON's own joint_world and the file's data.
void ExpectSkinnedPositionsConsistent(const std::string& file, const Json& out) {
  anim::import::Asset asset;
  std::string error;
  ASSERT_TRUE(anim::import::ImportFile(file, &asset, &error)) << error;
  const anim::import::Rig& rig = asset.skins[0];
  const anim::import::Primitive& p = asset.meshes[static_cast<size_t>(rig.mesh)].primitives[0];
  for (const Json& frame : out["frames"]) {
    ASSERT_EQ(frame["skinned_positions"].size(), p.positions.size());
    for (size_t v = 0; v < p.positions.size(); v += 7) {
      glm::dvec3 want(0.0);
      for (size_t set = 0; set < p.joints.size(); ++set) {
        for (int k = 0; k < 4; ++k) {
          const uint32_t j = p.joints[set][v][k];
          const glm::mat4 m = Mat(frame["joint_world"][j]) * rig.skeleton.inverse_binds[j];
          want += double{p.weights[set][v][k]} * glm::dvec3(m * glm::vec4(p.positions[v], 1.0f));
        }
      }
      const Json& got = frame["skinned_positions"][v];
      for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(got[static_cast<size_t>(i)].get<double>(), want[i], 1e-4);
    }
  }
}

TEST(EvalCli, SimpleSkinWithVerticesAndNegativeTimes) {
  POSECAST_REQUIRE_SHARED("assets");
  const Json out = EvalJson(
      {Asset("SimpleSkin.gltf"), "--clip", "0", "--times", "-0.25,0,1.5,99", "--vertices"});
  EXPECT_EQ(out["joints"], Json({"#1", "#2"}));
  ASSERT_EQ(out["frames"].size(), 4u);
  EXPECT_EQ(out["frames"][0]["t"].get<double>(), -0.25);
  EXPECT_EQ(out["frames"][3]["t"].get<double>(), 99.0);
  for (const Json& f : out["frames"]) {
    ASSERT_EQ(f["joint_world"].size(), 2u);
    ASSERT_EQ(f["palette"].size(), 2u);
    for (const Json& m : f["joint_world"]) EXPECT_EQ(m.size(), 16u);
    for (const Json& m : f["palette"]) EXPECT_EQ(m.size(), 16u);
    EXPECT_EQ(f["skinned_positions"].size(), 10u);
  }
  ExpectFiniteNumbers(out);
  // Nothing loops: before the first key the first key holds (same as t = 0).
  EXPECT_EQ(out["frames"][0]["joint_world"], out["frames"][1]["joint_world"]);
  // The file's bind pose is its rest pose at t = 0: skinned positions are the POSITION data,
  // the glTF tutorial's 2 x 5 grid (x = -0.5 / 0.5, y = 0, 0.5, ... 2).
  const Json& rest = out["frames"][1]["skinned_positions"];
  for (size_t v = 0; v < 10; ++v) {
    EXPECT_NEAR(rest[v][0].get<double>(), v % 2 == 0 ? -0.5 : 0.5, 1e-6);
    EXPECT_NEAR(rest[v][1].get<double>(), 0.5 * static_cast<double>(v / 2), 1e-6);
  }
  ExpectSkinnedPositionsConsistent(Asset("SimpleSkin.gltf"), out);
  // The mesh node (node 0) has no transform, so palette = world * IBM.
  for (size_t j = 0; j < 2; ++j) {
    anim::import::Asset asset;
    std::string error;
    ASSERT_TRUE(anim::import::ImportFile(Asset("SimpleSkin.gltf"), &asset, &error)) << error;
    const glm::mat4 want =
        Mat(out["frames"][2]["joint_world"][j]) * asset.skins[0].skeleton.inverse_binds[j];
    const glm::mat4 got = Mat(out["frames"][2]["palette"][j]);
    for (int i = 0; i < 16; ++i) EXPECT_NEAR(got[i / 4][i % 4], want[i / 4][i % 4], 1e-6);
  }
}

TEST(EvalCli, TimesWithEqualsSignAndLeadingMinus) {
  POSECAST_REQUIRE_SHARED("assets");
  const Json a = EvalJson({Asset("SimpleSkin.gltf"), "--clip=0", "--times=-0.25,0,1.5"});
  const Json b = EvalJson({Asset("SimpleSkin.gltf"), "--clip", "0", "--times", "-0.25,0,1.5"});
  EXPECT_EQ(a["frames"], b["frames"]);
  EXPECT_EQ(a["frames"].size(), 3u);
  EXPECT_FALSE(a["frames"][0].contains("skinned_positions"));
}

TEST(EvalCli, CesiumManVerticesAndSkinOrder) {
  POSECAST_REQUIRE_SHARED("assets");
  std::string warnings;
  const Json out = EvalJson({Asset("cesium_man.gltf"), "--clip", "0", "--times", "0.5,1.25",
                             "--vertices", "--skin", "0"},
                            &warnings);
  // The file's weights do not all sum to 1; eval says so on stderr and goes on.
  EXPECT_EQ(warnings,
            "posecast eval: warning: cesium_man.gltf: meshes[0].primitives[0].attributes: 210 "
            "vertices have weights not summing to 1 (renormalised)\n");
  ASSERT_EQ(out["joints"].size(), 19u);
  EXPECT_EQ(out["joints"][0], "#2");
  EXPECT_EQ(out["joints"][1], "#11");
  ASSERT_EQ(out["frames"].size(), 2u);
  EXPECT_EQ(out["frames"][0]["skinned_positions"].size(), 3273u);
  ExpectFiniteNumbers(out);
  ExpectSkinnedPositionsConsistent(Asset("cesium_man.gltf"), out);
}

TEST(EvalCli, ClipByNameThenIndex) {
  POSECAST_REQUIRE_SHARED("assets");
  const Json by_name = EvalJson({Asset("Fox.glb"), "--clip", "Walk", "--times", "0.3"});
  const Json by_index = EvalJson({Asset("Fox.glb"), "--clip", "1", "--times", "0.3"});
  EXPECT_EQ(by_name["frames"], by_index["frames"]);
  EXPECT_EQ(by_name["joints"].size(), 24u);
  EXPECT_EQ(by_name["joints"][0], "_rootJoint");
  // A name that looks like an index wins over the index: animations [unnamed, "0"].
  Json doc = Json::parse(std::ifstream(Asset("box_animated.gltf")), nullptr, false);
  ASSERT_TRUE(doc.is_object());
  Json moved = doc["animations"][0];
  moved["name"] = "0";
  moved["channels"] = Json::array({doc["animations"][0]["channels"][1]});  // translation only
  doc["animations"].push_back(moved);
  std::string name = "posecast_named_zero_";
  name.append(std::to_string(::getpid())).append(".gltf");
  const auto file = std::filesystem::temp_directory_path() / name;
  std::ofstream(file) << doc.dump();
  const Json named = EvalJson({file.string(), "--clip", "0", "--times", "1"});
  const Json second = EvalJson({file.string(), "--clip", "1", "--times", "1"});
  std::filesystem::remove(file);
  EXPECT_EQ(named["nodes"].size(), 1u);  // the "0" animation moves one node
  EXPECT_EQ(named["frames"], second["frames"]);
}

TEST(EvalCli, NodesModeWithoutSkins) {
  POSECAST_REQUIRE_SHARED("assets");
  const Json box = EvalJson({Asset("box_animated.gltf"), "--clip", "0", "--times", "-1,0,1.5,9"});
  // Channels target node 2 (rotation) and node 0 (translation): node-index order, unnamed.
  EXPECT_EQ(box["nodes"], Json({"#0", "#2"}));
  ASSERT_EQ(box["frames"].size(), 4u);
  for (const Json& f : box["frames"]) EXPECT_EQ(f["nodes_world"].size(), 2u);
  EXPECT_EQ(box["frames"][0]["nodes_world"], box["frames"][1]["nodes_world"]);
  ExpectFiniteNumbers(box);

  // InterpolationTest "Step Scale" moves node 0 ("Cube", a root without TRS): at 0.5 s the
  // key at 0.4167 (scale 0.5) holds, so the world matrix is diag(0.5, 0.5, 0.5, 1).
  const Json step =
      EvalJson({Asset("interpolation_test.gltf"), "--clip", "Step Scale", "--times", "0.5"});
  EXPECT_EQ(step["nodes"], Json({"Cube"}));
  const Json& m = step["frames"][0]["nodes_world"][0];
  for (int i = 0; i < 16; ++i) {
    const double want = i == 15 ? 1.0 : (i % 5 == 0 ? 0.5 : 0.0);
    EXPECT_NEAR(m[static_cast<size_t>(i)].get<double>(), want, 1e-7) << i;
  }
}

TEST(EvalCli, MorphWeightsAtKeysEqualTheKeyValues) {
  POSECAST_REQUIRE_SHARED("assets");
  anim::import::Asset asset;
  std::string error;
  ASSERT_TRUE(anim::import::ImportFile(Asset("MorphStressTest.gltf"), &asset, &error)) << error;
  const anim::Clip& clip = asset.nodes.clips.at(1);  // Pulse
  ASSERT_EQ(clip.name, "Pulse");
  const anim::Track& track = clip.tracks.at(0);
  ASSERT_EQ(track.width, 8);
  const uint32_t k = 3;
  const double t = clip.times[track.first_key + k];
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.9g,-5", t);
  const Json out = EvalJson({Asset("MorphStressTest.gltf"), "--clip", "Pulse", "--times", buffer});
  EXPECT_EQ(out["nodes"].size(), 0u);
  EXPECT_EQ(out["weights_nodes"], Json({"Main"}));
  const Json& w = out["frames"][0]["weights"][0];
  ASSERT_EQ(w.size(), 8u);
  for (size_t i = 0; i < 8; ++i) {
    EXPECT_NEAR(w[i].get<double>(), clip.values[track.first_value + k * 8 + i], 1e-6) << i;
  }
  const Json& first = out["frames"][1]["weights"][0];  // t = -5: the first key holds
  for (size_t i = 0; i < 8; ++i) {
    EXPECT_NEAR(first[i].get<double>(), clip.values[track.first_value + i], 1e-7) << i;
  }
}

TEST(EvalCli, DefaultCharacter) {
  // The embedded rig needs no shared files.
  const Json out = EvalJson({"default", "--clip", "0", "--times", "0,0.5", "--vertices"});
  ASSERT_EQ(out["frames"].size(), 2u);
  EXPECT_GT(out["joints"].size(), 1u);
  EXPECT_GT(out["frames"][0]["skinned_positions"].size(), 0u);
  ExpectFiniteNumbers(out);
}

TEST(EvalCli, ErrorsExitOneWithEmptyStdout) {
  POSECAST_REQUIRE_SHARED("assets");
  const std::vector<std::vector<std::string>> bad = {
      {"/nonexistent/missing.gltf", "--clip", "0", "--times", "0"},
      {Asset("Fox.glb"), "--clip", "NoSuchClip", "--times", "0"},
      {Asset("Fox.glb"), "--clip", "9", "--times", "0"},
      {Asset("Fox.glb"), "--clip", "0", "--times", "0,abc"},
      {Asset("Fox.glb"), "--clip", "0", "--times", "nan"},
      {Asset("Fox.glb"), "--clip", "0"},
      {Asset("Fox.glb"), "--clip", "0", "--times", "0", "--skin", "3"},
      {Asset("box_animated.gltf"), "--clip", "0", "--times", "0", "--vertices"},
      {Asset("Fox.glb"), "--times", "0"},
      {"--clip", "0", "--times", "0"},
  };
  for (const auto& args : bad) {
    const RunResult r = Eval(args);
    SCOPED_TRACE(args[0] + " " + (args.size() > 2 ? args[2] : ""));
    EXPECT_EQ(r.status, 1);
    EXPECT_TRUE(r.out.empty()) << r.out.substr(0, 200);
    EXPECT_FALSE(r.err.empty());
  }
  const RunResult missing = Eval(bad[0]);
  EXPECT_NE(missing.err.find("missing.gltf"), std::string::npos) << missing.err;
}

}  // namespace
}  // namespace posecast
