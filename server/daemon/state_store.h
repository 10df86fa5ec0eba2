// The state directory: entities (ids, names, rig, graph, placement, parameter values, demo
// wander) written as DIR/state.json (write to a temporary file, then rename, so a crash never
// leaves half a file) at an interval and at shutdown, and read back at start, with each
// entity's graph state (GraphInstance::Snapshot bytes, hex) so machine stacks and clip phases
// continue exactly; a graph state that does not restore is logged and the entity starts fresh.
#pragma once

#include <condition_variable>
#include <filesystem>
#include <functional>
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
  // The tick thread calls Kick() (a flag and a notify under a mutex held only for flags, never
  // during disk writes); the writer thread then calls `source` and writes what it returns.
  void SetSource(std::function<std::optional<EngineSnapshot>()> source);
  void Kick();
  // Writes `snapshot` now on the calling thread (shutdown).
  bool WriteNow(const EngineSnapshot& snapshot);

 private:
  void Loop();
  std::filesystem::path dir_;
  LogRing* log_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::mutex write_mutex_;  // one file write at a time (interval vs shutdown)
  std::optional<EngineSnapshot> pending_;
  std::function<std::optional<EngineSnapshot>()> source_;
  bool kicked_ = false;
  bool final_written_ = false;  // guarded by write_mutex_
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace posecast::daemon
