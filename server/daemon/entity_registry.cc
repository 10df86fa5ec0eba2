#include "server/daemon/entity_registry.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <filesystem>

#include "anim/graph/default_graph.h"
#include "anim/graph/graph_loader.h"
#include "anim/transform.h"

namespace posecast::daemon {

EntityRegistry::EntityRegistry(RegistryOptions options, CommandQueue& commands, LogRing* log)
    : options_(options), commands_(commands), log_(log) {
  options_.max_entities = std::clamp(options_.max_entities, 1, static_cast<int>(kMaxLiveEntities));
  entities_.reserve(static_cast<size_t>(options_.max_entities));
  std::lock_guard<std::mutex> lock(mutex_);
  PublishLocked();
}

void EntityRegistry::Log(const char* format, ...) {
  if (log_ == nullptr) return;
  va_list args;
  va_start(args, format);
  log_->VPrintf(format, args);
  va_end(args);
}

bool EntityRegistry::AddRig(const RigConfig& config, std::string* error) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& r : rigs_) {
    if (r->name == config.name) return true;
  }
  std::shared_ptr<const LoadedRig> rig =
      LoadRigAsset(config.name, config.path, error, config.capsules);
  if (rig == nullptr) return false;
  for (const std::string& w : rig->warnings) {
    Log("posecastd: warn rig_import rig=%s file=%s problem=\"%s\"", rig->name.c_str(),
        rig->source.c_str(), w.c_str());
  }
  rigs_.push_back(std::move(rig));
  dirty_ = true;
  return true;
}

bool EntityRegistry::AddGraph(const GraphConfig& config, std::vector<std::string>* problems) {
  std::lock_guard<std::mutex> lock(mutex_);
  const GraphEntry* loaded = nullptr;
  for (const GraphEntry& g : graphs_) {
    if (g.name == config.name) loaded = &g;  // the newest definition of the name
  }
  if (loaded != nullptr && config.path == "default") return true;
  std::shared_ptr<const LoadedRig> rig;
  for (const auto& r : rigs_) {
    if (r->name == config.rig) rig = r;
  }
  if (rig == nullptr) {
    problems->push_back("graph '" + config.name + "': unknown rig '" + config.rig + "'");
    return false;
  }
  graph::LoadResult result;
  std::string text;
  if (config.path == "default") {
    result = graph::LoadGraph(graph::DefaultGraphToml(), "default", rig->rig);
  } else {
    if (std::FILE* f = std::fopen(config.path.c_str(), "rb")) {
      char buffer[65536];
      size_t n = 0;
      while ((n = std::fread(buffer, 1, sizeof(buffer), f)) > 0 && text.size() < (16u << 20)) {
        text.append(buffer, n);
      }
      std::fclose(f);
    } else {
      problems->push_back(config.path + ": cannot read the graph file");
      return false;
    }
    if (loaded != nullptr && loaded->source == text && loaded->rig == config.rig) return true;
    const std::string label = std::filesystem::path(config.path).filename().string();
    result = graph::LoadGraph(text, label, rig->rig);
  }
  if (result.graph == nullptr) {
    for (std::string& p : result.problems) problems->push_back(std::move(p));
    return false;
  }
  if (result.graph->tick_hz != options_.tick_rate_hz) {
    problems->push_back("graph '" + config.name + "' ticks at " +
                        std::to_string(result.graph->tick_hz) + " Hz, the daemon at " +
                        std::to_string(options_.tick_rate_hz) + " Hz");
    return false;
  }
  graphs_.push_back({config.name, config.rig, std::move(result.graph), std::move(text)});
  dirty_ = true;
  return true;
}

uint32_t EntityRegistry::FindEntityByName(std::string_view name) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = names_.find(std::string(name));
  return it == names_.end() ? 0 : it->second;
}

CreateResult EntityRegistry::Create(const EntityConfig& config, const CreateOptions& options) {
  CreateResult result;
  auto refuse = [&](protocol::ErrorCode code, std::string text) {
    result.code = code;
    result.error = std::move(text);
    return result;
  };
  std::lock_guard<std::mutex> lock(mutex_);
  if (config.id.empty() || config.id.size() > protocol::kMaxNameBytes) {
    return refuse(protocol::ErrorCode::kBadValue, "entity name must be 1 to 64 bytes");
  }
  if (names_.count(config.id) != 0) {
    return refuse(protocol::ErrorCode::kDuplicateName, "entity '" + config.id + "' already exists");
  }
  if (entities_.size() >= static_cast<size_t>(options_.max_entities)) {
    return refuse(protocol::ErrorCode::kLimitExceeded,
                  "entity limit reached (" + std::to_string(options_.max_entities) + ")");
  }
  const GraphEntry* graph = nullptr;
  for (const GraphEntry& g : graphs_) {
    if (g.name == config.graph) graph = &g;
  }
  if (graph == nullptr) {
    return refuse(protocol::ErrorCode::kUnknownGraph,
                  "entity '" + config.id + "': unknown graph '" + config.graph + "'");
  }
  if (!options.rig.empty()) {
    bool known = false;
    for (const auto& r : rigs_) known = known || r->name == options.rig;
    if (!known) {
      return refuse(protocol::ErrorCode::kUnknownRig,
                    "no rig named '" + std::string(options.rig) + "'");
    }
    if (graph->rig != options.rig) {
      return refuse(protocol::ErrorCode::kBadValue, "graph '" + graph->name + "' drives rig '" +
                                                        graph->rig + "', not '" +
                                                        std::string(options.rig) + "'");
    }
  }
  const uint32_t id = options.id == 0 ? next_id_ : options.id;
  if (live_.count(id) != 0) {
    return refuse(protocol::ErrorCode::kInternal,
                  "entity id " + std::to_string(id) + " already in use");
  }
  auto e = std::make_shared<Entity>();
  e->id = id;
  e->name = config.id;
  e->graph_name = config.graph;
  e->def = graph->def;
  for (const auto& r : rigs_) {
    if (r->name == graph->rig) e->rig = r;
  }
  std::copy(config.position, config.position + 3, e->placement.translation);
  std::copy(config.rotation, config.rotation + 4, e->placement.rotation);
  e->placement.scale = config.scale;
  const glm::quat q(config.rotation[3], config.rotation[0], config.rotation[1], config.rotation[2]);
  anim::Transform t;
  t.translation = glm::vec3(config.position[0], config.position[1], config.position[2]);
  t.rotation = glm::normalize(q);
  t.scale = glm::vec3(config.scale);
  e->placement_matrix = anim::ToMatrix(t);
  e->instance = std::make_unique<graph::GraphInstance>(e->def);
  for (const EntityConfig::Param& p : config.params) {
    const int index = e->def->FindParam(p.name);
    if (index < 0) {
      return refuse(protocol::ErrorCode::kUnknownParameter,
                    "entity '" + config.id + "': unknown parameter '" + p.name + "'");
    }
    const graph::ParamSignature& sig = e->def->params[static_cast<size_t>(index)].signature;
    protocol::ParamValue wire;
    switch (p.kind) {
      case EntityConfig::Param::Kind::kNumber:
        wire.type = sig.type == graph::ValueType::kInt ? protocol::ParamType::kInt
                                                       : protocol::ParamType::kFloat;
        wire.f[0] = static_cast<float>(p.number);
        wire.i = static_cast<int32_t>(std::clamp(p.number, -2e9, 2e9));
        break;
      case EntityConfig::Param::Kind::kBool:
        wire.type = protocol::ParamType::kBool;
        wire.b = p.boolean;
        break;
      case EntityConfig::Param::Kind::kString:
        wire.type = protocol::ParamType::kEnum;
        wire.enum_name = p.text;
        break;
      case EntityConfig::Param::Kind::kVec2:
        wire.type = protocol::ParamType::kVec2;
        wire.f[0] = p.vec[0];
        wire.f[1] = p.vec[1];
        break;
    }
    graph::Value value;
    std::string why;
    if (!ToGraphValue(sig, wire, &value, &why)) {
      return refuse(protocol::ErrorCode::kBadValue, "entity '" + config.id + "': " + why);
    }
    e->instance->SetParam(index, value);
  }
  if (!options.graph_state.empty()) {
    // Untrusted bytes (the state directory): Restore leaves the instance unchanged on refusal.
    std::string why;
    if (e->instance->Restore(options.graph_state, &why)) {
      result.graph_state_restored = true;
    } else {
      result.warning = "graph state refused (" + why + "): started fresh";
    }
  }
  e->wander = BindWander(*e->def, config.wander, config.seed);
  const protocol::RigCodec& codec = e->rig->codec;
  e->morphs = e->rig->rig->skeleton.rest_morph_weights;
  e->history = std::make_shared<WorldHistory>(codec.binds, options_.history_ticks);
  auto shadow = std::make_shared<Shadow>();
  shadow->id = id;
  shadow->name = e->name;
  shadow->graph_name = e->graph_name;
  shadow->rig_name = e->rig->name;
  shadow->placement = e->placement;
  shadow->seed = config.seed;
  shadow->wander = config.wander;
  shadow->instance = std::make_unique<graph::GraphInstance>(*e->instance);
  e->shadow = std::move(shadow);
  next_id_ = std::max(next_id_, id + 1);
  next_id_published_.store(next_id_, std::memory_order_relaxed);

  CatalogEntity ce;
  ce.id = e->id;
  ce.name = e->name;
  ce.rig = e->rig->name;
  ce.graph = e->graph_name;
  ce.placement = e->placement;
  ce.def = e->def;
  ce.rig_asset = e->rig;
  ce.history = e->history;
  ce.placement_matrix = e->placement_matrix;
  const auto at = std::lower_bound(entities_.begin(), entities_.end(), id,
                                   [](const CatalogEntity& x, uint32_t v) { return x.id < v; });
  entities_.insert(at, std::move(ce));
  names_[e->name] = id;
  live_[id] = e;
  dirty_ = true;
  // Subscribers that stream it get room first; then the entity, with its stream state when
  // somebody watches it. Same queue as the session's later commands for this id: they apply
  // after the entity.
  std::vector<Command> reserve;
  if (planner_.EntityComing(id, {entities_, rigs_}, &reserve)) {
    e->stream.store(new EntityStream(*e->rig, id), std::memory_order_release);
  }
  for (Command& r : reserve) commands_.Push(std::move(r));
  Command c;
  c.kind = Command::Kind::kAddEntity;
  c.entity_id = id;
  c.prepared = std::move(e);
  commands_.Push(std::move(c));
  result.id = id;
  return result;
}

bool EntityRegistry::Destroy(uint32_t id) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto at = std::lower_bound(entities_.begin(), entities_.end(), id,
                                   [](const CatalogEntity& x, uint32_t v) { return x.id < v; });
  if (at == entities_.end() || at->id != id) return false;
  names_.erase(at->name);
  entities_.erase(at);
  live_.erase(id);
  planner_.EntityGone(id);
  dirty_ = true;
  Command c;
  c.kind = Command::Kind::kRemoveEntity;
  c.entity_id = id;
  commands_.Push(std::move(c));
  return true;
}

void EntityRegistry::Subscription(Command command) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (command.kind == Command::Kind::kSessionClosed) {
    planner_.SessionClosed(command.session_id);
  } else {
    for (uint32_t id : planner_.Plan(command, {entities_, rigs_})) AttachStreamLocked(id);
  }
  commands_.Push(std::move(command));
}

void EntityRegistry::AttachStreamLocked(uint32_t id) {
  const auto it = live_.find(id);
  if (it == live_.end()) return;
  const std::shared_ptr<Entity> e = it->second.lock();
  if (e == nullptr || e->stream.load(std::memory_order_acquire) != nullptr) return;
  // Before the plan reaches the tick (same lock, queued after this): the tick sees it set.
  e->stream.store(new EntityStream(*e->rig, id), std::memory_order_release);
}

void EntityRegistry::RestoreNextId(uint32_t next_id) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (next_id > next_id_) next_id_ = next_id;
  next_id_published_.store(next_id_, std::memory_order_relaxed);
}

void EntityRegistry::PublishLocked() const {
  auto c = std::make_shared<Catalog>();
  c->rigs = rigs_;
  // The newest definition of each name only (graphs_ keeps older ones for their event names).
  for (auto g = graphs_.rbegin(); g != graphs_.rend(); ++g) {
    bool newer = false;
    for (const GraphEntry& seen : c->graphs) newer = newer || seen.name == g->name;
    if (!newer) c->graphs.insert(c->graphs.begin(), *g);
  }
  c->entities = entities_;
  catalog_ = std::move(c);
  dirty_ = false;
}

std::shared_ptr<const Catalog> EntityRegistry::catalog() const {
  // Rebuilt on the first read after a change, so creating many entities in a row costs one
  // copy of the list, not one per entity.
  std::lock_guard<std::mutex> lock(mutex_);
  if (dirty_) PublishLocked();
  return catalog_;
}

}  // namespace posecast::daemon
