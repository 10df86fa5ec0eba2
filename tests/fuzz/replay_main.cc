// Replays fuzz corpora as plain tests: `fuzz_replay --target NAME [--reach FILE] PATH...` sends
// every file under PATH (folders recursively) through target NAME's LLVMFuzzerTestOneInput once
// (each target's entry point is renamed PosecastFuzz_NAME in this build; fuzz_targets.inc lists
// them). A crash, sanitizer report or abort fails the test. With --reach, FILE says what each seed
// is for, one line per seed:
//
//   seed_file_name: stage[, stage...]   # the seed must reach each stage (fuzz_reach.h)
//   seed_file_name: -                   # no stage: an input that must only be refused safely
//
// and the replay also fails when a seed misses a stage it was made for (a seed the code no
// longer accepts, e.g. a snapshot of an older format version), when a seed is not listed, and
// when a listed seed no longer exists.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "tests/fuzz/fuzz_reach.h"

#define POSECAST_FUZZ_TARGET(name) extern "C" int PosecastFuzz_##name(const uint8_t*, size_t);
#include "fuzz_targets.inc"
#undef POSECAST_FUZZ_TARGET

namespace {

using EntryPoint = int (*)(const uint8_t*, size_t);
struct Target {
  const char* name;
  EntryPoint run;
};
#define POSECAST_FUZZ_TARGET(name) {#name, &PosecastFuzz_##name},
constexpr Target kTargets[] = {
#include "fuzz_targets.inc"
};
#undef POSECAST_FUZZ_TARGET

std::string Trim(std::string_view s) {
  const size_t a = s.find_first_not_of(" \t\r");
  if (a == std::string_view::npos) return {};
  const size_t b = s.find_last_not_of(" \t\r");
  return std::string(s.substr(a, b - a + 1));
}

// Seed name -> stages it must reach; false (with a message) on a malformed line.
bool ReadReach(const std::filesystem::path& path,
               std::map<std::string, std::set<std::string>>* out) {
  std::ifstream in(path);
  if (!in) {
    std::fprintf(stderr, "%s: cannot read\n", path.c_str());
    return false;
  }
  std::string line;
  int number = 0;
  bool ok = true;
  while (std::getline(in, line)) {
    ++number;
    const std::string text = Trim(line.substr(0, line.find('#')));
    if (text.empty()) continue;
    const size_t colon = text.find(':');
    if (colon == std::string::npos || Trim(text.substr(0, colon)).empty()) {
      std::fprintf(stderr, "%s: line %d: expected 'seed: stage, ...' or 'seed: -'\n", path.c_str(),
                   number);
      ok = false;
      continue;
    }
    std::set<std::string>& stages = (*out)[Trim(text.substr(0, colon))];
    std::stringstream list(text.substr(colon + 1));
    for (std::string stage; std::getline(list, stage, ',');) {
      stage = Trim(stage);
      if (!stage.empty() && stage != "-") stages.insert(stage);
    }
  }
  return ok;
}

std::string Joined(const std::set<std::string>& stages) {
  std::string out;
  for (const std::string& s : stages) out += (out.empty() ? "" : ", ") + s;
  return out.empty() ? "none" : out;
}

}  // namespace

int main(int argc, char** argv) {
  const Target* target = nullptr;
  std::filesystem::path reach_file;
  std::vector<std::filesystem::path> paths;
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    if (arg == "--target" && i + 1 < argc) {
      const std::string_view name = argv[++i];
      for (const Target& t : kTargets) {
        if (name == t.name) target = &t;
      }
      if (target == nullptr) {
        std::fprintf(stderr, "fuzz_replay: no target '%s'\n", argv[i]);
        return 2;
      }
    } else if (arg == "--reach" && i + 1 < argc) {
      reach_file = argv[++i];
    } else {
      paths.emplace_back(argv[i]);
    }
  }
  if (target == nullptr || paths.empty()) {
    std::fprintf(stderr, "usage: fuzz_replay --target NAME [--reach FILE] PATH...\n");
    return 2;
  }
  std::map<std::string, std::set<std::string>> expected;
  if (!reach_file.empty() && !ReadReach(reach_file, &expected)) return 1;

  std::vector<std::filesystem::path> files;
  for (const std::filesystem::path& p : paths) {
    if (std::filesystem::is_directory(p)) {
      for (const auto& entry : std::filesystem::recursive_directory_iterator(p)) {
        if (entry.is_regular_file()) files.push_back(entry.path());
      }
    } else {
      files.push_back(p);
    }
  }
  int failures = 0;
  std::set<std::string> seen;
  std::set<std::string> reached;
  posecast::fuzzing::ReachRecorder() = &reached;
  for (const std::filesystem::path& file : files) {
    std::ifstream in(file, std::ios::binary);
    if (!in) {
      std::fprintf(stderr, "cannot read %s\n", file.c_str());
      ++failures;
      continue;
    }
    const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                     std::istreambuf_iterator<char>());
    reached.clear();
    target->run(bytes.data(), bytes.size());
    const std::string seed = file.filename().string();
    seen.insert(seed);
    if (reach_file.empty()) continue;
    const auto it = expected.find(seed);
    if (it == expected.end()) {
      std::fprintf(stderr,
                   "%s: seed not listed in %s: add '%s: STAGE' for the stage it was made for "
                   "(reached: %s), or '%s: -' for an input that must only be refused\n",
                   file.c_str(), reach_file.c_str(), seed.c_str(), Joined(reached).c_str(),
                   seed.c_str());
      ++failures;
      continue;
    }
    for (const std::string& stage : it->second) {
      if (reached.count(stage) == 0) {
        std::fprintf(stderr,
                     "%s: no longer reaches '%s', the stage it was kept for (reached: %s): "
                     "regenerate the seed or say what it is for now in %s\n",
                     file.c_str(), stage.c_str(), Joined(reached).c_str(), reach_file.c_str());
        ++failures;
      }
    }
  }
  posecast::fuzzing::ReachRecorder() = nullptr;
  for (const auto& [seed, stages] : expected) {
    if (seen.count(seed) == 0) {
      std::fprintf(stderr, "%s lists '%s', which is not in the corpus\n", reach_file.c_str(),
                   seed.c_str());
      ++failures;
    }
  }
  std::printf("%s: replayed %zu corpus files, %d problems\n", target->name, files.size(), failures);
  if (files.empty()) {
    std::fprintf(stderr, "empty corpus: nothing replayed\n");
    return 1;
  }
  return failures == 0 ? 0 : 1;
}
