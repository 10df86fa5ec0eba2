// The exported GLB: deterministic bytes, valid per the Khronos validator, and evaluating the
// exported file gives the same numbers as evaluating `default`.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "anim/default_rig/glb_writer.h"
#include "anim/default_rig/raw_character.h"
#include "default_rig_test_util.h"
#include "protocol/crypto.h"
#include "test_support.h"

namespace posecast::testing {
namespace {

namespace fs = std::filesystem;

std::string Posecast() { return (BinaryDir() / "server" / "posecast").string(); }

fs::path ScratchDir() {
  const fs::path dir = BinaryDir() / "tests" / "default_rig_scratch";
  fs::create_directories(dir);
  return dir;
}

std::vector<uint8_t> ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

// Generating the character from scratch twice gives identical bytes (nothing depends on
// addresses, time or uninitialised memory), equal to the cached copy.
TEST(DefaultRigExport, GenerationIsDeterministicInProcess) {
  std::vector<uint8_t> first, second;
  for (std::vector<uint8_t>* out : {&first, &second}) {
    default_rig::RawCharacter c;
    default_rig::BuildRig(c);
    default_rig::BuildClips(c);
    *out = default_rig::WriteGlb(c);
  }
  ASSERT_FALSE(first.empty());
  EXPECT_TRUE(first == second);
  EXPECT_TRUE(first == default_rig::DefaultCharacterGlb());
  EXPECT_EQ(first.size() % 4, 0u);
}

// The character's identity on the wire: the SHA-256 of its bytes, as protocol::Sha256 computes
// it and as an independent tool (coreutils' sha256sum) does, and as the tool prints it.
std::string DefaultSha256() {
  return protocol::HexString(protocol::Sha256(default_rig::DefaultCharacterGlb()));
}

// A second process (`posecast export-default`) writes the same bytes as this one.
TEST(DefaultRigExport, ExportDefaultWritesTheSameBytesInAnotherProcess) {
  const fs::path out = ScratchDir() / "export_default.glb";
  fs::remove(out);
  std::string stdout_text;
  ASSERT_EQ(RunCommand(Posecast() + " export-default " + out.string(), &stdout_text), 0);
  EXPECT_TRUE(stdout_text.empty()) << "export-default prints nothing on stdout";
  const std::vector<uint8_t> written = ReadBytes(out);
  EXPECT_EQ(protocol::HexString(protocol::Sha256(written)), DefaultSha256());
  EXPECT_TRUE(written == default_rig::DefaultCharacterGlb());
  EXPECT_FALSE(fs::exists(out.string() + ".tmp"));
  // coreutils agrees with libcrypto, and the tool reports the same hash on stderr.
  std::string sha256sum, reported;
  ASSERT_EQ(RunCommand("sha256sum " + out.string(), &sha256sum), 0);
  EXPECT_EQ(sha256sum.substr(0, 64), DefaultSha256());
  ASSERT_EQ(RunCommand(Posecast() + " export-default " + out.string() + " 2>&1", &reported), 0);
  EXPECT_NE(reported.find("sha256 " + DefaultSha256()), std::string::npos) << reported;
}

TEST(DefaultRigExport, ExportDefaultRejectsBadArguments) {
  std::string ignored;
  EXPECT_EQ(RunCommand(Posecast() + " export-default 2>/dev/null", &ignored), 2);
  EXPECT_EQ(RunCommand(Posecast() + " export-default a.glb b.glb 2>/dev/null", &ignored), 2);
  EXPECT_EQ(RunCommand(Posecast() + " export-default /nonexistent-dir/x.glb 2>/dev/null",
                       &ignored),
            1);
}

// The Khronos glTF validator (npm gltf-validator, pinned in tests/package.json) reports zero
// errors. Needs node and `npm ci --prefix tests`; skipped without them unless CI is set.
TEST(DefaultRigExport, KhronosValidatorReportsNoErrors) {
  const fs::path script = SourceDir() / "tests" / "validate_gltf.mjs";
  const fs::path package = SourceDir() / "tests" / "node_modules" / "gltf-validator";
  std::string ignored;
  const bool have_node = RunCommand("node --version >/dev/null 2>&1", &ignored) == 0;
  if (!have_node || !fs::is_directory(package)) {
    const std::string why = !have_node ? "node is not installed"
                                       : "gltf-validator missing (npm ci --prefix tests)";
    if (RunningInCi()) FAIL() << why << " under CI";
    GTEST_SKIP() << why;
  }
  const fs::path out = ScratchDir() / "validate.glb";
  {
    std::ofstream f(out, std::ios::binary);
    const std::vector<uint8_t>& glb = default_rig::DefaultCharacterGlb();
    f.write(reinterpret_cast<const char*>(glb.data()), static_cast<std::streamsize>(glb.size()));
  }
  std::string report;
  const int status = RunCommand("node " + script.string() + " " + out.string() + " 2>&1", &report);
  std::printf("%s", report.c_str());
  EXPECT_EQ(status, 0) << report;
  EXPECT_NE(report.find(": 0 errors,"), std::string::npos) << report;

  // The script itself fails on a broken file, so a pass above means something.
  const fs::path broken = ScratchDir() / "broken.glb";
  {
    std::ofstream f(broken, std::ios::binary);
    const std::vector<uint8_t>& glb = default_rig::DefaultCharacterGlb();
    f.write(reinterpret_cast<const char*>(glb.data()),
            static_cast<std::streamsize>(glb.size() / 2));
  }
  std::string broken_report;
  EXPECT_NE(RunCommand("node " + script.string() + " " + broken.string() + " 2>&1",
                       &broken_report),
            0)
      << broken_report;
}

// The main job until the daemon exists: a summary on stdout and the exported file.
TEST(DefaultRigExport, DemoPrintsASummaryAndWritesTheGlb) {
  const fs::path out = ScratchDir() / "demo.glb";
  fs::remove(out);
  std::string text;
  ASSERT_EQ(RunCommand(Posecast() + " demo --out " + out.string(), &text), 0);
  const std::string sha256 = DefaultSha256();
  for (const char* expected : {"23 joints", "walk", "run", "idle", "wave", "1.40 m/s", "foot_l",
                               "hand_r", "head", sha256.c_str()}) {
    EXPECT_NE(text.find(expected), std::string::npos) << expected << " in:\n" << text;
  }
  EXPECT_TRUE(ReadBytes(out) == default_rig::DefaultCharacterGlb());
}

// `posecast eval default ...` and `posecast eval EXPORTED.glb ...` print the same numbers.
TEST(DefaultRigExport, EvalDefaultEqualsEvalOfTheExportedFile) {
  const fs::path out = ScratchDir() / "eval_default.glb";
  std::string ignored;
  ASSERT_EQ(RunCommand(Posecast() + " export-default " + out.string() + " 2>/dev/null", &ignored),
            0);
  for (const char* clip : {"idle", "walk", "run", "wave"}) {
    // Skinned vertices (with the breathing morph) for two clips keep the run short.
    const bool vertices = std::string(clip) == "idle" || std::string(clip) == "walk";
    const std::string args = std::string(" --clip ") + clip + " --times -0.5,0,0.3337,0.71,9" +
                             (vertices ? " --vertices" : "");
    std::string from_default, from_file;
    ASSERT_EQ(RunCommand(Posecast() + " eval default" + args, &from_default), 0) << clip;
    ASSERT_EQ(RunCommand(Posecast() + " eval " + out.string() + args, &from_file), 0) << clip;
    nlohmann::json a = nlohmann::json::parse(from_default);
    nlohmann::json b = nlohmann::json::parse(from_file);
    a.erase("file");  // the asset's display name differs, nothing else may
    b.erase("file");
    ASSERT_EQ(a["frames"].size(), 5u);
    if (vertices) {
      EXPECT_EQ(a["frames"][0]["skinned_positions"].size(), DefaultPrimitive().positions.size());
    }
    EXPECT_TRUE(a == b) << clip;
  }
}

}  // namespace
}  // namespace posecast::testing
