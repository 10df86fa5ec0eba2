// posecastd's VMC links (server/vmc/): per entity with a `vmc` table (or the command line's
// --vmc-in / --vmc-out with --vmc-entity), a receiver thread feeding its joint overrides and
// morph weights (posecast as a Marionette) and/or a sender thread streaming its pose every tick
// (posecast as a Performer). On the tick thread (the live input hooks) it only reads the newest
// received input, sets overrides through the instance, and copies the evaluated pose into the
// sender's preallocated slot: no socket, no lock, no allocation. VMC input is recorded in takes
// through the Puppet like controller input. Links are made at start (not on SIGHUP).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "server/daemon/config.h"
#include "server/daemon/log.h"
#include "server/vmc/performer.h"

namespace posecast::daemon {

class Engine;
class Puppet;

// The command line's link: --vmc-in HOST:PORT / --vmc-out HOST:PORT for --vmc-entity ID.
struct VmcFlags {
  std::string in, out, entity;
  bool empty() const { return in.empty() && out.empty(); }
};

// Applies the command line's link to `config` (the entity's vmc table gains in / out). False
// with *error for a bad address or an entity the config does not declare. Without --vmc-entity
// the only entity is meant (the demo entity without a config).
bool ApplyVmcFlags(const VmcFlags& flags, DaemonConfig* config, std::string* error);

class VmcLive {
 public:
  ~VmcLive();
  // Resolves every entity's vmc table against the engine's catalog (bone map, mask, morph
  // names), binds the inputs and opens the outputs. `puppet` (may be null) records takes.
  // Returns null with problems ("FILE: line N: entities[i].vmc: ..."). Threads start at Start.
  static std::unique_ptr<VmcLive> Open(const DaemonConfig& config, std::string_view label,
                                       Engine& engine, Puppet* puppet, LogRing& log,
                                       std::vector<std::string>* problems);
  void Start();
  // The entities a vmc `in` drives (to record them in takes).
  static std::vector<std::string> InputEntities(const DaemonConfig& config);

  bool empty() const { return links_.empty(); }
  // Tick thread (the engine's input hook, after the Puppet's; and the evaluated hook).
  void OnInput(int64_t tick, int advance);
  // The puppet whose takes record VMC input from now on (tick thread; null: none).
  void set_puppet(Puppet* puppet) { puppet_ = puppet; }
  void OnEvaluated(int64_t tick, int advance);
  // Stops the receiver and sender threads (the engine must no longer tick; the instances keep
  // the overrides last set, as the daemon is shutting down).
  void Stop();

  // The newest VMC input a tick applied: that tick and the datagram's receive time.
  struct Applied {
    int64_t tick = -1;
    int64_t receive_ns = 0;
    uint64_t count = 0;
  };
  Applied last_applied() const;
  // Sender threads: after each frame went out (benchmarks; before Start).
  void set_on_sent(std::function<void(const vmc::PerformerFrame&, size_t bytes)> fn);
  // Bound input ports, in link order (port 0 in the config picks one).
  std::vector<uint16_t> input_ports() const;

 private:
  struct Link;
  VmcLive() = default;
  Engine* engine_ = nullptr;
  Puppet* puppet_ = nullptr;
  std::vector<std::unique_ptr<Link>> links_;
  std::atomic<int64_t> applied_tick_{-1}, applied_ns_{0};
  std::atomic<uint64_t> applied_count_{0};
};

}  // namespace posecast::daemon
