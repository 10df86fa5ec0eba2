// posecastd's live input side: the InputHub (hidapi + libusb backends, or one recording with
// --hid-replay), the Puppet applying bindings and recording takes, the VMC links (vmc_live.h),
// and the engine hooks that connect them to the tick. Nothing is started when no entity has
// bindings or a vmc table and no take is asked for: the daemon then runs exactly as without.
#pragma once

#include <filesystem>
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
};

class LiveInput {
 public:
  ~LiveInput();
  // Builds and hooks everything into `engine` (before Engine::Run). Returns null with problems
  // (load errors of bindings, unreadable recording) when the daemon must not start.
  static std::unique_ptr<LiveInput> Start(const LiveInputFlags& flags, const DaemonConfig& config,
                                          Engine& engine, LogRing& log,
                                          std::vector<std::string>* problems);
  Puppet* puppet() { return puppet_.get(); }
  VmcLive* vmc() { return vmc_.get(); }
  // Stops the readers and closes the takes (flushed); the engine must no longer tick.
  void Stop();

 private:
  LiveInput() = default;
  input::PadMappingSet pads_;
  std::unique_ptr<input::InputHub> hub_;
  std::unique_ptr<Puppet> puppet_;
  std::unique_ptr<VmcLive> vmc_;
  Engine* engine_ = nullptr;
};

// The descriptor sidecar of a *.events recording: FILE with ".events" replaced by ".desc.hex",
// if it exists ("" otherwise).
std::string EventsSidecar(const std::string& events_path);

}  // namespace posecast::daemon
