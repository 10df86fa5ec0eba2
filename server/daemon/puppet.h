// Live puppeteering: applies each entity's controller bindings (bindings.h) on the tick thread
// from InputHub::Latest (a copy, never waits for a device) and records takes (take.h). Built
// once the engine has its graphs and entities; every name is resolved then (bad ones are load
// errors), so a tick only reads the pad copy, shapes numbers and calls the instance's setters:
// no allocation, no lookup by name except the raw-usage scan of the pad copy.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "anim/graph/graph_instance.h"
#include "server/daemon/bindings.h"
#include "server/daemon/config.h"
#include "server/daemon/take.h"
#include "server/input/input_hub.h"

namespace posecast::daemon {

class Engine;

// One binding with its names resolved against the entity's graph and rig.
struct ResolvedBinding {
  BindingConfig config;
  int param = -1;  // kAxis, kButton
  graph::ValueType param_type = graph::ValueType::kFloat;
  float lo = -1.0f, hi = 1.0f;             // kAxis output range
  int joint = -1;                          // kJoint: skeleton slot
  glm::quat rest{1.0f, 0.0f, 0.0f, 0.0f};  // kJoint: rest rotation (local or model)
  int target = -1;                         // kTarget: slot
  // Runtime state.
  float smoothed[2] = {0, 0};
  bool pressed = false;
  bool has_written = false;
  graph::Value written;
  bool active = false;             // kJoint / kTarget: set on the instance
  float smoothed_out[2] = {0, 0};  // kJoint / kTarget: the deflection last applied
};

// Resolves the bindings of one entity; problems are "LABEL: line N: PLACE: message".
// `graph_probe` is an instance of the entity's graph (target slots are looked up on it).
bool ResolveBindings(const EntityInputConfig& input, const graph::GraphDef& graph,
                     const graph::GraphInstance& graph_probe, std::string_view label,
                     std::vector<ResolvedBinding>* out, std::vector<std::string>* problems);

// Applies resolved bindings for one tick: `dt` seconds since the previous application. Writes go
// to the instance and, when `on_write` is set, are reported (for takes) in application order.
// A disconnected pad clears the bindings' joint overrides and targets and writes nothing else.
void ApplyBindings(std::span<ResolvedBinding> bindings, const input::PadSnapshot& pad, float dt,
                   graph::GraphInstance& instance, TakeWriter* take, int64_t tick);

struct PuppetOptions {
  std::string label;               // config file name, for problems
  std::filesystem::path take_dir;  // empty: entities with record = true are not recorded
  bool record_all = false;         // --take-dir without any `record = true`: every bound entity
  // Entities other live inputs drive (VMC in): recorded like bound ones under record_all, their
  // writes arriving through OnApplied.
  std::vector<std::string> also_driven;
  // Hub slots by controller selector text, added by the caller (LiveInput, so a reload can keep
  // a running hub); null: Create adds one slot per distinct selector to the hub.
  const std::map<std::string, int>* slots = nullptr;
};

class Puppet {
 public:
  ~Puppet();
  // Resolves every configured entity's bindings against the engine's catalog and adds one hub
  // slot per distinct controller selector (before hub->Start()). `hub` may be null when no
  // entity has bindings. Returns null with problems on any bad binding.
  static std::unique_ptr<Puppet> Create(const DaemonConfig& config, Engine& engine,
                                        input::InputHub* hub, PuppetOptions options,
                                        std::vector<std::string>* problems);
  // True when some entity has bindings (a hub is needed).
  static bool NeedsInput(const DaemonConfig& config);

  // Tick thread hooks (Engine::set_input_hook / set_evaluated_hook / set_input_observer).
  void OnInput(int64_t tick, int advance);
  void OnEvaluated(int64_t tick, int advance);
  void OnApplied(int64_t tick, uint32_t entity_id, const TakeWrite& write);
  // An engine command or wander write as applied (Engine::set_input_observer).
  void OnCommand(int64_t tick, const struct Command& command);

  std::vector<std::filesystem::path> take_files() const;
  // Ticks at which a new pad report was first applied, with the report's read time (latency
  // measurements); the newest only.
  struct Applied {
    int64_t tick = -1;
    int64_t report_ns = 0;
    uint64_t reports = 0;
  };
  Applied last_applied() const;

 private:
  struct Bound;
  Puppet() = default;
  Engine* engine_ = nullptr;
  input::InputHub* hub_ = nullptr;
  std::vector<std::unique_ptr<Bound>> bound_;
  int64_t period_ns_ = 16'666'667;
  std::atomic<int64_t> applied_tick_{-1}, applied_report_ns_{0};
  std::atomic<uint64_t> applied_reports_{0};
};

}  // namespace posecast::daemon
