// SIGHUP reloads: what a re-read config changes in the running daemon, planned without side
// effects (PlanReload) and applied through the engine's control API (ApplyReload, on the I/O
// thread; the tick applies the prepared entity changes at its next start). A live entity keeps
// its id, parameter values and graph state unless its declaration changed:
//  - an entity the previous config declared and the new one does not is destroyed;
//  - a new declaration is created;
//  - a declared entity whose graph changed (another graph name, or its graph file was edited)
//    is recreated under the same id, starting fresh on the new graph (other changes to a live
//    entity's declaration, placement or initial parameters, apply at the next restart);
//  - entities no config declared (created by controllers, restored from the state directory)
//    are left alone.
// A reload is refused as a whole, no entity changed, when a rig or graph does not load, or an
// entity names an unknown graph or parameter, or its controller bindings do not resolve against
// its graph (rigs and graphs that did load stay registered, unused until a later reload names
// them). Rig files are read once per name.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "anim/graph/graph_def.h"
#include "server/daemon/config.h"
#include "server/daemon/log.h"

namespace posecast::daemon {

class Engine;

struct LiveEntity {
  uint32_t id = 0;
  std::string name, graph;
  const graph::GraphDef* def = nullptr;  // the definition it runs
};

struct ReloadPlan {
  std::vector<uint32_t> remove;
  std::vector<std::pair<uint32_t, EntityConfig>> replace;  // same id, recreated
  std::vector<EntityConfig> create;
  std::vector<std::string> problems;  // non-empty: refuse the reload, change nothing
};

using GraphLookup = std::function<std::shared_ptr<const graph::GraphDef>(std::string_view name)>;

// `declared` names the entities the running config declared; `wanted` is what the new one
// declares (the demo entity included when it declares none); `newest_graph` returns the graph a
// name now resolves to (null when unknown). `label` (the config file name) starts binding
// problems, as at startup.
ReloadPlan PlanReload(std::span<const LiveEntity> live, std::span<const std::string> declared,
                      std::span<const EntityConfig> wanted, const GraphLookup& newest_graph,
                      std::string_view label);

// The entities a config declares, the demo entity when it declares none.
std::vector<EntityConfig> DeclaredEntities(const DaemonConfig& config);

enum class ReloadOutcome {
  kRefused,  // nothing changed
  kPartial,  // applied, but some entity could not be created (logged)
  kApplied,
};

// Loads the new config's rigs and graphs, plans and applies. Every problem and change is logged
// ("reload_refused", "entity_removed", "entity_replaced", "entity_created", and one "reload
// status=" line). Unless refused, *declared becomes the new config's declared names.
ReloadOutcome ApplyReload(Engine& engine, const DaemonConfig& next, std::string_view label,
                          std::vector<std::string>* declared, LogRing& log);

}  // namespace posecast::daemon
