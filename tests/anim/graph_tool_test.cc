// `posecast graph check|show|run`: exit statuses, exact output lines, and the recorded pose hash
// that must be the same in every build type.
#include <gtest/gtest.h>

#include <cinttypes>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "anim/graph/default_graph.h"
#include "anim/graph/graph_instance.h"
#include "anim/graph/graph_rig.h"
#include "tests/test_support.h"

namespace posecast::graph {
namespace {

struct RunResult {
  int status = -1;
  std::vector<std::string> lines;
  std::string errors;
};

std::filesystem::path TempDir() {
  auto dir = std::filesystem::temp_directory_path() /
             ("posecast_graph_tool_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

RunResult RunTool(const std::string& args) {
  const auto tool = posecast::testing::BinaryDir() / "server/posecast";
  const auto err = TempDir() / "stderr.txt";
  const std::string command = tool.string() + " " + args + " 2>" + err.string();
  RunResult result;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) return result;
  std::string out;
  char buffer[4096];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) out.append(buffer, n);
  const int status = ::pclose(pipe);
  result.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::istringstream lines(out);
  for (std::string line; std::getline(lines, line);) result.lines.push_back(line);
  std::ifstream e(err);
  std::stringstream es;
  es << e.rdbuf();
  result.errors = es.str();
  return result;
}

std::string Write(const std::string& name, const std::string& text) {
  const auto path = TempDir() / name;
  std::ofstream(path) << text;
  return path.string();
}

TEST(GraphTool, ShowDefaultPrintsAGraphThatCheckAccepts) {
  const RunResult shown = RunTool("graph show default");
  ASSERT_EQ(shown.status, 0);
  std::string text;
  for (const std::string& line : shown.lines) text += line + "\n";
  EXPECT_EQ(text, std::string(DefaultGraphToml()));
  const RunResult checked = RunTool("graph check " + Write("shown.graph.toml", text));
  EXPECT_EQ(checked.status, 0) << checked.errors;
  ASSERT_EQ(checked.lines.size(), 1u);
  EXPECT_EQ(checked.lines[0], "shown.graph.toml: ok");
}

TEST(GraphTool, CheckPrintsEveryProblemAndFails) {
  const std::string path = Write("broken.graph.toml",
                                 "rig = \"default\"\n[params.speed]\ntype = \"float\"\n"
                                 "[params.extra]\ntype = \"bool\"\n[clips.w]\nsource = \"walk\"\n"
                                 "[[layers]]\nname = \"base\"\nmachine = \"m\"\n[machines.m]\n"
                                 "entry = \"a\"\n[machines.m.states.a]\nclip = \"w\"\n"
                                 "[machines.m.states.b]\nclip = \"w\"\n"
                                 "[[machines.m.transitions]]\nfrom = \"a\"\nto = \"b\"\n"
                                 "when = \"sped > 1\"\n");
  const RunResult r = RunTool("graph check " + path);
  EXPECT_EQ(r.status, 1);
  const std::vector<std::string> expected = {
      "broken.graph.toml: machines.m.transitions[0].when: unknown parameter 'sped'",
      "broken.graph.toml: params.extra: parameter 'extra' is declared but never used",
      "broken.graph.toml: params.speed: parameter 'speed' is declared but never used",
  };
  EXPECT_EQ(r.lines, expected);
}

std::string InputsFile() {
  return Write("inputs.jsonl",
               "{\"tick\":3,\"set\":{\"speed\":2.5}}\n"
               "{\"tick\":20,\"fire\":[\"wave\"]}\n"
               "{\"tick\":90,\"set\":{\"speed\":12.0}}\n"
               "{\"tick\":150,\"set\":{\"speed\":0.0}}\n");
}

TEST(GraphTool, RunPrintsExactlyOneJsonLinePerTick) {
  const RunResult r = RunTool("graph run default --ticks 240 --inputs " + InputsFile());
  ASSERT_EQ(r.status, 0) << r.errors;
  ASSERT_EQ(r.lines.size(), 240u);
  EXPECT_NE(r.errors.find("clamped"), std::string::npos) << "speed 12 is outside [0, 8]";
  int started_loco = -1, started_wave = -1, started_idle = -1;
  int footsteps = 0;
  for (size_t k = 0; k < r.lines.size(); ++k) {
    const auto j = nlohmann::ordered_json::parse(r.lines[k]);
    std::vector<std::string> keys;
    for (const auto& [key, value] : j.items()) keys.push_back(key);
    ASSERT_EQ(keys, (std::vector<std::string>{"tick", "layers", "transitions", "events",
                                              "pose_hash", "root_motion", "placement"}));
    ASSERT_EQ(j["root_motion"].size(), 4u);
    ASSERT_EQ(j["placement"].size(), 4u);
    EXPECT_EQ(j["tick"].get<size_t>(), k);
    ASSERT_EQ(j["layers"].size(), 2u);
    EXPECT_EQ(j["layers"][0]["name"], "base");
    EXPECT_EQ(j["layers"][1]["name"], "upper_body");
    for (const auto& layer : j["layers"]) {
      double sum = 0.0;
      for (const auto& s : layer["states"]) sum += s["weight"].get<double>();
      EXPECT_NEAR(sum, 1.0, 1e-5) << r.lines[k];
    }
    const std::string hash = j["pose_hash"];
    EXPECT_EQ(hash.size(), 16u);
    EXPECT_EQ(hash.find_first_not_of("0123456789abcdef"), std::string::npos);
    for (const auto& name : j["transitions"]["started"]) {
      if (name == "base:idle->locomotion") started_loco = static_cast<int>(k);
      if (name == "upper_body:none->wave") started_wave = static_cast<int>(k);
      if (name == "base:locomotion->idle") started_idle = static_cast<int>(k);
    }
    for (const auto& e : j["events"]) {
      ++footsteps;
      EXPECT_LE(e["tick"].get<int>(), static_cast<int>(k));
      EXPECT_GE(e["sub_tick"].get<double>(), 0.0);
      EXPECT_LT(e["sub_tick"].get<double>(), 1.0);
    }
  }
  EXPECT_EQ(started_loco, 3);
  EXPECT_EQ(started_wave, 20);
  EXPECT_EQ(started_idle, 150);
  EXPECT_GT(footsteps, 4);
}

// The tool's hashes equal an in-process run (palette bytes hashed as documented), and the last
// one equals a constant recorded from this build. The constant was produced by running
//   build/server/posecast graph run default --ticks 240 --inputs <InputsFile() above>
// in a Release build and copying the last line's pose_hash; Debug, Release and ASan builds must
// all reproduce it (-ffp-contract=off, no fast-math, fixed accumulation order). Change it only
// with a commit note saying why the poses changed.
constexpr const char* kRecordedFinalHash = "e45a15fed89bace0";

TEST(GraphTool, PoseHashesMatchInProcessRunAndTheRecordedConstant) {
  const RunResult r = RunTool("graph run default --ticks 240 --inputs " + InputsFile());
  ASSERT_EQ(r.lines.size(), 240u);
  LoadResult loaded = LoadGraphWithRig(DefaultGraphToml(), "default.graph.toml", ".", "");
  ASSERT_NE(loaded.graph, nullptr);
  GraphInstance instance(loaded.graph);
  const int speed = loaded.graph->FindParam("speed");
  for (int k = 0; k < 240; ++k) {
    if (k == 3) instance.SetFloat(speed, 2.5f);
    if (k == 20) instance.Fire(loaded.graph->FindParam("wave"));
    if (k == 90) instance.SetFloat(speed, 12.0f);
    if (k == 150) instance.SetFloat(speed, 0.0f);
    instance.Tick();
    // Independent hash of the palette: FNV-1a 64 over the 12 floats of each joint's 3x4.
    uint64_t h = 14695981039346656037ULL;  // FNV-1a 64 offset basis
    for (const glm::mat4& m : instance.palette()) {
      for (int c = 0; c < 4; ++c) {
        for (int row = 0; row < 3; ++row) {
          const float f = m[c][row];
          unsigned char bytes[4];
          std::memcpy(bytes, &f, 4);
          for (unsigned char b : bytes) h = (h ^ b) * 1099511628211ULL;
        }
      }
    }
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016" PRIx64, h);
    const auto j = nlohmann::json::parse(r.lines[k]);
    ASSERT_EQ(j["pose_hash"].get<std::string>(), hex) << k;
  }
  const auto last = nlohmann::json::parse(r.lines.back());
  EXPECT_EQ(last["pose_hash"].get<std::string>(), kRecordedFinalHash);
}

}  // namespace
}  // namespace posecast::graph
