// How far an input got in a fuzz target: each target marks the stages it reaches ("imported",
// "restored", "decoded", ...). The corpus replay (replay_main.cc) records them per seed and fails
// when a seed no longer reaches the stage corpus/<target>.reach says it was made for (a snapshot
// seed of an old format version, a glTF the importer now refuses): such a seed still replays
// without a crash, but it no longer guards the code it was kept for. In libFuzzer builds no
// recorder is installed and a mark is one untaken branch.
#pragma once

#include <set>
#include <string>

namespace posecast::fuzzing {

inline std::set<std::string>*& ReachRecorder() {
  static std::set<std::string>* recorder = nullptr;
  return recorder;
}

inline void Reached(const char* stage) {
  if (std::set<std::string>* r = ReachRecorder()) r->insert(stage);
}

}  // namespace posecast::fuzzing
