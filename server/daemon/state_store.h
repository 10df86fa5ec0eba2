// The state directory: entities (ids, names, rig, graph, placement, parameter values, demo
// wander) written as DIR/state.json (write to a temporary file, then rename, so a crash never
// leaves half a file) at an interval and at shutdown, and read back at start. Graph-internal
// state (machine stacks, clip phases) is not persisted: graph snapshots are a later issue.
#pragma once

#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "server/daemon/engine.h"

namespace posecast::daemon {

bool WriteStateFile(const std::filesystem::path& dir, const EngineSnapshot& snapshot,
                    std::string* error);
// nullopt with an empty *error when there is no state file yet; nullopt with *error when it
// cannot be read or parsed.
std::optional<EngineSnapshot> ReadStateFile(const std::filesystem::path& dir, std::string* error);
// Parses the text of a state file (exposed for tests and fuzzing).
std::optional<EngineSnapshot> ParseState(std::string_view text, std::string* error);

// Writes snapshots on its own thread so the tick never waits for the disk; only the newest
// pending snapshot is written.
class StateWriter {
 public:
  StateWriter(std::filesystem::path dir, LogRing* log);
  ~StateWriter();
  void Submit(EngineSnapshot snapshot);
  // Writes `snapshot` now on the calling thread (shutdown).
  bool WriteNow(const EngineSnapshot& snapshot);

 private:
  void Loop();
  std::filesystem::path dir_;
  LogRing* log_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::optional<EngineSnapshot> pending_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace posecast::daemon
