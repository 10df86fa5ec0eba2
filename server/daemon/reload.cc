#include "server/daemon/reload.h"

#include <algorithm>

#include "anim/graph/graph_instance.h"
#include "server/daemon/engine.h"
#include "server/daemon/puppet.h"

namespace posecast::daemon {

std::vector<EntityConfig> DeclaredEntities(const DaemonConfig& config) {
  std::vector<EntityConfig> wanted = config.entities;
  if (!config.entities_declared) wanted.push_back(DemoEntity());
  return wanted;
}

ReloadPlan PlanReload(std::span<const LiveEntity> live, std::span<const std::string> declared,
                      std::span<const EntityConfig> wanted, const GraphLookup& newest_graph,
                      std::string_view label) {
  ReloadPlan plan;
  for (const EntityConfig& w : wanted) {
    const std::shared_ptr<const graph::GraphDef> def = newest_graph(w.graph);
    if (def == nullptr) {
      plan.problems.push_back("entity '" + w.id + "': unknown graph '" + w.graph + "'");
      continue;
    }
    for (const EntityConfig::Param& p : w.params) {
      if (def->FindParam(p.name) < 0) {
        plan.problems.push_back("entity '" + w.id + "': unknown parameter '" + p.name +
                                "' in graph '" + w.graph + "'");
      }
    }
    if (!w.input.bindings.empty()) {
      const graph::GraphInstance probe(def);
      std::vector<ResolvedBinding> resolved;
      ResolveBindings(w.input, *def, probe, label, &resolved, &plan.problems);
    }
  }
  if (!plan.problems.empty()) return plan;
  auto wanted_named = [&](std::string_view name) -> const EntityConfig* {
    for (const EntityConfig& w : wanted) {
      if (w.id == name) return &w;
    }
    return nullptr;
  };
  for (const LiveEntity& e : live) {
    const EntityConfig* w = wanted_named(e.name);
    if (w == nullptr) {
      const bool was_declared =
          std::find(declared.begin(), declared.end(), e.name) != declared.end();
      if (was_declared) plan.remove.push_back(e.id);
      continue;
    }
    if (w->graph != e.graph || newest_graph(w->graph).get() != e.def) {
      plan.replace.emplace_back(e.id, *w);
    }
  }
  for (const EntityConfig& w : wanted) {
    const bool is_live =
        std::any_of(live.begin(), live.end(), [&](const LiveEntity& e) { return e.name == w.id; });
    if (!is_live) plan.create.push_back(w);
  }
  return plan;
}

ReloadOutcome ApplyReload(Engine& engine, const DaemonConfig& next, std::string_view label,
                          std::vector<std::string>* declared, LogRing& log) {
  engine.CollectRetired();  // what earlier ticks retired is freed here, not on the tick thread
  std::vector<std::string> problems;
  for (const RigConfig& r : next.rigs) {
    std::string error;
    if (!engine.AddRig(r, &error)) problems.push_back("rig '" + r.name + "': " + error);
  }
  for (const GraphConfig& g : next.graphs) {
    std::vector<std::string> graph_problems;
    if (!engine.AddGraph(g, &graph_problems)) {
      for (std::string& p : graph_problems) problems.push_back(std::move(p));
    }
  }
  const std::shared_ptr<const Catalog> catalog = engine.catalog();
  std::vector<LiveEntity> live;
  for (const CatalogEntity& e : catalog->entities)
    live.push_back({e.id, e.name, e.graph, e.def.get()});
  const std::vector<EntityConfig> wanted = DeclaredEntities(next);
  ReloadPlan plan;
  if (problems.empty()) {
    const GraphLookup newest =
        [&](std::string_view name) -> std::shared_ptr<const graph::GraphDef> {
      for (const GraphEntry& g : catalog->graphs) {
        if (g.name == name) return g.def;
      }
      return nullptr;
    };
    plan = PlanReload(live, *declared, wanted, newest, label);
    problems = std::move(plan.problems);
  }
  if (!problems.empty()) {
    for (const std::string& p : problems) {
      log.Printf("posecastd: error reload_refused problem=\"%s\"", p.c_str());
    }
    log.Printf("posecastd: info reload status=refused (the running config stays)");
    return ReloadOutcome::kRefused;
  }
  auto name_of = [&](uint32_t id) {
    const CatalogEntity* e = catalog->FindEntity(id);
    return e == nullptr ? std::string() : e->name;
  };
  bool ok = true;
  for (uint32_t id : plan.remove) {
    engine.DestroyEntity(id);
    log.Printf("posecastd: info entity_removed id=%u name=%s", id, name_of(id).c_str());
  }
  for (const auto& [id, config] : plan.replace) {
    engine.DestroyEntity(id);
    CreateOptions options;
    options.id = id;
    const CreateResult r = engine.Create(config, options);
    if (r.id == 0) {
      log.Printf("posecastd: error entity_replace id=%u name=%s problem=\"%s\"", id,
                 config.id.c_str(), r.error.c_str());
      ok = false;
    } else {
      log.Printf(
          "posecastd: info entity_replaced id=%u name=%s graph=%s (its graph changed: "
          "started fresh)",
          id, config.id.c_str(), config.graph.c_str());
    }
  }
  for (const EntityConfig& w : plan.create) {
    const CreateResult r = engine.Create(w, CreateOptions{});
    if (r.id == 0) {
      log.Printf("posecastd: error entity_create problem=\"%s\"", r.error.c_str());
      ok = false;
    } else {
      log.Printf("posecastd: info entity_created id=%u name=%s graph=%s", r.id, w.id.c_str(),
                 w.graph.c_str());
    }
  }
  declared->clear();
  for (const EntityConfig& w : wanted) declared->push_back(w.id);
  log.Printf("posecastd: info reload status=%s entities=%zu removed=%zu replaced=%zu created=%zu",
             ok ? "ok" : "partial", engine.catalog()->entities.size(), plan.remove.size(),
             plan.replace.size(), plan.create.size());
  return ok ? ReloadOutcome::kApplied : ReloadOutcome::kPartial;
}

}  // namespace posecast::daemon
