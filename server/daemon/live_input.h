// posecastd's live input side: the InputHub (hidapi + libusb backends, or one recording with
// --hid-replay), the Puppet applying bindings and recording takes, the VMC links (vmc_live.h),
// and the engine hooks that connect them to the tick. Nothing is started when no entity has
// bindings or a vmc table and no take is asked for: the daemon then runs exactly as without.
//
// Bindings are re-read on every SIGHUP reload (Reload): a new Puppet is resolved against the
// reloaded entities on the I/O thread and handed to the tick, which switches to it at its next
// hook call; the previous one is freed on a later reload, once the tick no longer uses it. The
// hub (and its open devices) is kept while the set of controller selectors stays the same, and
// replaced when it changes (with --hid-replay the recording then starts over). Bindings that do
// not resolve are logged (reload_bindings_refused) and the previous ones stay. With takes on, a
// reload closes the running takes and starts new ones (the graphs may have changed). VMC links
// are opened once at start and kept; they record into the current generation's takes.
#pragma once

#include <atomic>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "server/daemon/config.h"
#include "server/daemon/log.h"
#include "server/daemon/puppet.h"
#include "server/daemon/vmc_live.h"
#include "server/input/input_hub.h"
#include "server/input/pad_mapping.h"

namespace posecast::daemon {

struct LiveInputFlags {
  std::string hid_replay;          // --hid-replay FILE
  std::string hid_descriptor;      // --hid-descriptor F (for *.events; default: a sidecar)
  std::filesystem::path take_dir;  // --take-dir DIR
  std::string config_label;        // config file name (for problems)
  VmcFlags vmc;                    // --vmc-in / --vmc-out / --vmc-entity
  bool reloadable = false;         // a config file is re-read on SIGHUP: hooks stay installed
};

class LiveInput {
 public:
  ~LiveInput();
  // Builds and hooks everything into `engine` (before Engine::Run). Returns null with problems
  // (load errors of bindings, unreadable recording) when the daemon must not start.
  static std::unique_ptr<LiveInput> Start(const LiveInputFlags& flags, const DaemonConfig& config,
                                          Engine& engine, LogRing& log,
                                          std::vector<std::string>* problems);
  // After a SIGHUP reload applied `config` (I/O thread, while the engine ticks).
  void Reload(const DaemonConfig& config);
  // The puppet the tick uses now (null without bindings and takes); tests.
  Puppet* puppet();
  VmcLive* vmc() { return vmc_.get(); }
  // Stops the readers and closes the takes (flushed); the engine must no longer tick.
  void Stop();

 private:
  struct Generation {
    std::shared_ptr<input::InputHub> hub;  // null without bindings
    std::vector<std::string> selectors;    // the hub's slots, by selector text
    std::unique_ptr<Puppet> puppet;        // null without bindings and takes
    bool clock_logged = false;             // tick thread
  };
  LiveInput() = default;
  // Builds the generation for `config`; null with problems. Reuses `reuse`'s hub when it has
  // the same selectors.
  std::unique_ptr<Generation> Build(const DaemonConfig& config, const Generation* reuse,
                                    std::vector<std::string>* problems);
  void InstallHooks();
  // Tick thread: the published generation, announced in adopted_ before use (see Reload).
  Generation* Current();
  void FreeUnused();

  LiveInputFlags flags_;
  Engine* engine_ = nullptr;
  LogRing* log_ = nullptr;
  input::PadMappingSet pads_;
  bool pads_loaded_ = false;
  std::vector<std::unique_ptr<Generation>> generations_;  // owned; I/O (or main) thread only
  std::atomic<Generation*> published_{nullptr};
  std::atomic<Generation*> adopted_{nullptr};
  bool hooked_ = false;
  std::unique_ptr<VmcLive> vmc_;  // opened at start, kept across reloads
};

// The descriptor sidecar of a *.events recording: FILE with ".events" replaced by ".desc.hex",
// if it exists ("" otherwise).
std::string EventsSidecar(const std::string& events_path);

}  // namespace posecast::daemon
