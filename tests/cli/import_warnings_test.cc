// Import warnings reach the user: `posecast eval`, `posecast inspect` and posecastd (loading a
// rig) print the importer's warnings on stderr, one line per accessor naming it, and still
// succeed. The fixture: the importer tests' two-joint skinned triangle (support/
// gltf_test_file.h) whose rotation keys are not unit length.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "run_program.h"
#include "support/gltf_test_file.h"

namespace posecast::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;
namespace fs = std::filesystem;

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  size_t start = 0;
  while (start < text.size()) {
    const size_t end = text.find('\n', start);
    lines.push_back(text.substr(start, end - start));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return lines;
}

class ImportWarnings : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("posecast_import_warnings_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Two animations. "bend" rotates the tip with accessors[5] (key 0 has |q| = `length`);
  // "both" rotates the tip with accessors[5] again and the root with accessors[6]
  // (key 1 has |q| = `root_length`).
  fs::path Write(const std::string& name, float length, float root_length) {
    gltf::Data d;
    d.rotations = {0, 0, 0, length, 0, 0, 0.70710678f, 0.70710678f};
    gltf::TestFile f = gltf::Base(d);
    const std::vector<float> root = {0, 0, 0, 1, 0, root_length, 0, 0};
    const int root_rotations = f.AddAccessor(root, gltf::kFloat, "VEC4", 2);
    EXPECT_EQ(root_rotations, 6);
    f.json["animations"].push_back(
        {{"name", "both"},
         {"samplers",
          {{{"input", 4}, {"output", 5}, {"interpolation", "LINEAR"}},
           {{"input", 4}, {"output", root_rotations}, {"interpolation", "LINEAR"}}}},
         {"channels",
          {{{"sampler", 0}, {"target", {{"node", 2}, {"path", "rotation"}}}},
           {{"sampler", 1}, {"target", {{"node", 1}, {"path", "rotation"}}}}}}});
    const fs::path path = dir_ / name;
    std::ofstream(path) << f.Text();
    return path;
  }

  fs::path dir_;
};

// |q| = 1.5 on accessors[5] (used by two samplers) and 1.25 on accessors[6]: two lines.
TEST_F(ImportWarnings, EvalAndInspectPrintOneLinePerAccessorAndSucceed) {
  const std::string file = Write("flawed.gltf", 1.5f, 1.25f).string();
  const ProgramResult eval =
      RunProgram("posecast", {"eval", file, "--clip", "both", "--times", "0,0.5"});
  EXPECT_EQ(eval.status, 0) << eval.err;
  const nlohmann::json out = nlohmann::json::parse(eval.out, nullptr, false);
  ASSERT_TRUE(out.is_object()) << eval.out;
  EXPECT_EQ(out["frames"].size(), 2u);
  const ProgramResult inspect = RunProgram("posecast", {"inspect", file});
  EXPECT_EQ(inspect.status, 0) << inspect.err;
  EXPECT_THAT(inspect.out, StartsWith("flawed.gltf: 3 nodes"));

  for (const auto& [command, r] : {std::pair{"eval", &eval}, std::pair{"inspect", &inspect}}) {
    const std::vector<std::string> lines = Lines(r->err);
    ASSERT_EQ(lines.size(), 2u) << r->err;
    const std::string prefix = std::string("posecast ") + command + ": warning: flawed.gltf: ";
    EXPECT_EQ(lines[0], prefix +
                            "animations[0].samplers[0].output: accessors[5]: 1 of 2 rotation keys "
                            "not unit length (|q| off by up to 0.5 at key 0; renormalised)");
    EXPECT_EQ(lines[1], prefix +
                            "animations[1].samplers[1].output: accessors[6]: 1 of 2 rotation keys "
                            "not unit length (|q| off by up to 0.25 at key 1; renormalised)");
  }
}

// Off by 5e-4 (inside the 1e-3 tolerance): silent, and nothing else changes.
TEST_F(ImportWarnings, NearlyUnitKeysAreQuiet) {
  const std::string file = Write("near.gltf", 1.0005f, 0.9995f).string();
  const ProgramResult eval = RunProgram("posecast", {"eval", file, "--clip", "0", "--times", "0"});
  EXPECT_EQ(eval.status, 0);
  EXPECT_TRUE(eval.err.empty()) << eval.err;
  const ProgramResult inspect = RunProgram("posecast", {"inspect", file});
  EXPECT_EQ(inspect.status, 0);
  EXPECT_TRUE(inspect.err.empty()) << inspect.err;
  // Just past the tolerance on one accessor only.
  const std::string past = Write("past.gltf", 1.0f, 1.0011f).string();
  const ProgramResult warned =
      RunProgram("posecast", {"eval", past, "--clip", "1", "--times", "0"});
  EXPECT_EQ(warned.status, 0);
  ASSERT_EQ(Lines(warned.err).size(), 1u) << warned.err;
  EXPECT_THAT(warned.err, HasSubstr("accessors[6]: 1 of 2 rotation keys not unit length"));
}

// posecastd logs the warnings of a rig it loads and serves it anyway.
TEST_F(ImportWarnings, PosecastdLogsThemWhenItLoadsTheRig) {
  Write("flawed.gltf", 1.5f, 1.25f);
  const fs::path config = dir_ / "posecastd.toml";
  std::ofstream(config) << "listen = \"127.0.0.1:0\"\n[rigs.flawed]\npath = \"flawed.gltf\"\n";
  const ProgramResult r = RunProgram("posecastd", {"--config", config.string(), "--for", "300ms"});
  EXPECT_EQ(r.status, 0) << r.err;
  std::vector<std::string> warnings;
  for (const std::string& line : Lines(r.err)) {
    if (line.find("rig_import") != std::string::npos) warnings.push_back(line);
  }
  ASSERT_EQ(warnings.size(), 2u) << r.err;
  EXPECT_THAT(warnings[0], StartsWith("posecastd: warn rig_import rig=flawed file="));
  EXPECT_THAT(warnings[0], HasSubstr("flawed.gltf problem=\"animations[0].samplers[0].output: "
                                     "accessors[5]: 1 of 2 rotation keys not unit length"));
  EXPECT_THAT(warnings[1], HasSubstr("accessors[6]: 1 of 2 rotation keys not unit length"));
  EXPECT_THAT(r.err, HasSubstr("tick statistics: ticks="));
}

}  // namespace
}  // namespace posecast::testing
