#include "server/daemon/engine.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <optional>

#include "protocol/wire.h"

#include "anim/graph/default_graph.h"
#include "anim/graph/graph_loader.h"
#include "protocol/frame.h"
#include "server/daemon/block_cache.h"
#include "server/daemon/udp_frames.h"

namespace posecast::daemon {

using protocol::Encoding;
using protocol::WireError;

namespace {
// Wire bytes of one event at most: tick, sub_tick, entity id, kind, name (u16 length + 64).
constexpr size_t kEventWireBytes = 4 + 4 + 4 + 1 + 2 + protocol::kMaxNameBytes;
constexpr size_t kEventsBound =
    protocol::kMessageHeaderBytes + 2 + kEventQueuePerSubscriber * kEventWireBytes;

// Upper bound of one subscriber's slot: raw blocks (the compact fallback) for every entity,
// plus the Events message of a full event queue. The control side reserves it in the outboxes
// before an entity joins; the tick asks for it in Acquire.
size_t EntityFrameBytes(const protocol::RigCodec& codec) {
  return 2 * (32 + 48 * static_cast<size_t>(codec.num_joints() + 1) +
              4 * static_cast<size_t>(codec.num_morph_weights));
}
size_t FrameBytesBound(size_t entity_bytes, size_t entities) {
  return 64 + entity_bytes + 16 * (entities / protocol::kMaxBlocksPerFrame + 1) + kEventsBound;
}
}  // namespace

// Identity and the captured state of an entity for the state writer. The metadata is fixed at
// creation; `instance` and `wander` are overwritten by CaptureShadows (tick thread, under
// shadow_mutex_) and read by CollectSnapshot (writer thread, under the same mutex).
struct Engine::Shadow {
  uint32_t id = 0;
  std::string name, graph_name, rig_name;
  protocol::Placement placement;
  uint64_t seed = 1;
  bool wander = false;
  std::unique_ptr<graph::GraphInstance> instance;
};

struct Engine::Entity {
  uint32_t id = 0;
  std::string name, graph_name;
  std::shared_ptr<const LoadedRig> rig;
  std::shared_ptr<const graph::GraphDef> def;
  protocol::Placement placement;
  glm::mat4 placement_matrix{1.0f};
  std::unique_ptr<graph::GraphInstance> instance;
  std::shared_ptr<Shadow> shadow;
  bool wander = false;
  uint64_t seed = 1;
  int speed_param = -1, wave_param = -1;

  // Per-tick outputs (written by one worker, read by the tick thread after the join).
  glm::mat4 model{1.0f};
  protocol::PoseHistory quantized;
  bool quantized_ok = false;
  mutable BlockCache blocks;  // this tick's compact blocks, shared by subscribers with equal baselines

  protocol::PoseInput RawInput(uint32_t tick) const;  // this tick's pose for a raw block
  bool have_previous = false;
  uint32_t current_tick = 0, previous_tick = 0;
  std::vector<glm::mat4> scratch;
  std::vector<float> morphs;
  std::shared_ptr<WorldHistory> history;
};

// An event waiting for its client's next frame. `name` points into a GraphDef held by graphs_,
// which never shrinks, so it outlives the entity that produced it.
struct Engine::PendingEvent {
  uint32_t tick = 0;
  float sub_tick = 0.0f;
  uint32_t entity_id = 0;
  protocol::EventKind kind = protocol::EventKind::kMarker;
  const std::string* name = nullptr;
};

struct Engine::Subscriber {
  uint64_t session_id = 0;
  std::shared_ptr<Outbox> outbox;
  Encoding encoding = Encoding::kCompact;
  protocol::Transport transport = protocol::Transport::kTcp;
  int rate_divisor = 1;
  bool all = true;
  std::vector<uint32_t> ids;  // sorted, when !all (capacity: max_entities)
  struct Track {
    uint32_t id = 0;
    bool on = false;
    protocol::BaselineTracker tracker;
  };
  std::vector<Track> tracks;  // aligned with entities_ (capacity: max_entities)
  uint64_t dropped_seen = 0;
  std::vector<PendingEvent> events;  // kEventQueuePerSubscriber slots
  size_t num_events = 0;
};

const CatalogEntity* Catalog::FindEntity(uint32_t id) const {
  for (const CatalogEntity& e : entities) {
    if (e.id == id) return &e;
  }
  return nullptr;
}
const LoadedRig* Catalog::FindRig(std::string_view name) const {
  for (const auto& r : rigs) {
    if (r->name == name) return r.get();
  }
  return nullptr;
}
const LoadedRig* Catalog::FindRigByHash(const protocol::ContentHash& hash) const {
  for (const auto& r : rigs) {
    if (r->hash == hash) return r.get();
  }
  return nullptr;
}

bool ToGraphValue(const graph::ParamSignature& param, const protocol::ParamValue& in,
                  graph::Value* out, std::string* error) {
  using graph::ValueType;
  using protocol::ParamType;
  graph::Value v;
  auto finite = [](float f) { return std::isfinite(f); };
  switch (param.type) {
    case ValueType::kFloat:
      if (in.type == ParamType::kFloat && finite(in.f[0])) v.x = in.f[0];
      else if (in.type == ParamType::kInt) v.x = static_cast<float>(in.i);
      else break;
      *out = v;
      return true;
    case ValueType::kInt:
      if (in.type == ParamType::kInt) v.i = in.i;
      else if (in.type == ParamType::kFloat && finite(in.f[0]) && std::nearbyint(in.f[0]) == in.f[0] &&
               std::fabs(in.f[0]) < 2e9f)
        v.i = static_cast<int32_t>(in.f[0]);
      else break;
      *out = v;
      return true;
    case ValueType::kBool:
      if (in.type != ParamType::kBool) break;
      v.i = in.b ? 1 : 0;
      *out = v;
      return true;
    case ValueType::kEnum:
      if (in.type == ParamType::kEnum) {
        for (size_t k = 0; k < param.enum_values.size(); ++k) {
          if (param.enum_values[k] == in.enum_name) {
            v.i = static_cast<int32_t>(k);
            *out = v;
            return true;
          }
        }
        *error = "'" + in.enum_name + "' is not a value of enum parameter '" + param.name + "'";
        return false;
      }
      break;
    case ValueType::kVec2:
      if (in.type != ParamType::kVec2 || !finite(in.f[0]) || !finite(in.f[1])) break;
      v.x = in.f[0];
      v.y = in.f[1];
      *out = v;
      return true;
    case ValueType::kTrigger:
      *error = "'" + param.name + "' is a trigger: fire it instead of setting it";
      return false;
    case ValueType::kVec3:
      if (in.type != ParamType::kVec3 || !finite(in.f[0]) || !finite(in.f[1]) || !finite(in.f[2])) break;
      v.x = in.f[0];
      v.y = in.f[1];
      v.z = in.f[2];
      *out = v;
      return true;
  }
  *error = "value does not fit parameter '" + param.name + "' of type " +
           std::string(graph::ToString(param.type));
  return false;
}

Engine::Engine(Clock& clock, EngineOptions options, LogRing* log)
    : clock_(clock),
      options_(options),
      log_(log),
      period_ns_(1'000'000'000 / std::clamp(options.tick_rate_hz, 1, 1000)),
      pool_(options.workers),
      ack_scratch_(4096) {
  options_.limits.max_entities =
      std::clamp(options_.limits.max_entities, 1, static_cast<int>(protocol::kMaxEntities));
  pending_.reserve(1024);
  applying_.reserve(1024);
  // Tick-side capacities: structural changes then only move pointers.
  const size_t max_entities = static_cast<size_t>(options_.limits.max_entities);
  entities_.reserve(max_entities);
  subscribers_.reserve(static_cast<size_t>(std::max(1, options_.limits.max_clients)) + 16);
  retired_.reserve(2 * max_entities + 1024);
  shadow_list_.reserve(max_entities);
  event_name_.reserve(protocol::kMaxNameBytes);
  std::lock_guard<std::mutex> lock(control_mutex_);
  PublishCatalogLocked({});
}

Engine::~Engine() = default;

void Engine::Log(const char* format, ...) {
  if (log_ == nullptr) return;
  va_list args;
  va_start(args, format);
  log_->VPrintf(format, args);
  va_end(args);
}

bool Engine::AddRig(const RigConfig& config, std::string* error) {
  std::lock_guard<std::mutex> lock(control_mutex_);
  for (const auto& r : rigs_) {
    if (r->name == config.name) return true;
  }
  std::shared_ptr<const LoadedRig> rig = LoadRigAsset(config.name, config.path, error);
  if (rig == nullptr) return false;
  rigs_.push_back(std::move(rig));
  PublishCatalogLocked(catalog()->entities);
  return true;
}

bool Engine::AddGraph(const GraphConfig& config, std::vector<std::string>* problems) {
  std::lock_guard<std::mutex> lock(control_mutex_);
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
  PublishCatalogLocked(catalog()->entities);
  return true;
}

uint32_t Engine::FindEntityByName(std::string_view name) const {
  const std::shared_ptr<const Catalog> c = catalog();
  for (const CatalogEntity& e : c->entities) {
    if (e.name == name) return e.id;
  }
  return 0;
}

uint32_t Engine::CreateEntity(const EntityConfig& config, uint32_t id, std::string* error) {
  CreateOptions options;
  options.id = id;
  CreateResult r = Create(config, options);
  if (r.id == 0) *error = std::move(r.error);
  return r.id;
}

CreateResult Engine::Create(const EntityConfig& config, const CreateOptions& options) {
  CollectRetired();
  CreateResult result;
  auto refuse = [&](protocol::ErrorCode code, std::string text) {
    result.code = code;
    result.error = std::move(text);
    return result;
  };
  std::lock_guard<std::mutex> lock(control_mutex_);
  const std::shared_ptr<const Catalog> current = catalog();
  if (config.id.empty() || config.id.size() > protocol::kMaxNameBytes) {
    return refuse(protocol::ErrorCode::kBadValue, "entity name must be 1 to 64 bytes");
  }
  for (const CatalogEntity& e : current->entities) {
    if (e.name == config.id) {
      return refuse(protocol::ErrorCode::kDuplicateName, "entity '" + config.id + "' already exists");
    }
  }
  if (current->entities.size() >= static_cast<size_t>(options_.limits.max_entities)) {
    return refuse(protocol::ErrorCode::kLimitExceeded,
                  "entity limit reached (" + std::to_string(options_.limits.max_entities) + ")");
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
      return refuse(protocol::ErrorCode::kUnknownRig, "no rig named '" + std::string(options.rig) + "'");
    }
    if (graph->rig != options.rig) {
      return refuse(protocol::ErrorCode::kBadValue, "graph '" + graph->name + "' drives rig '" +
                                                        graph->rig + "', not '" +
                                                        std::string(options.rig) + "'");
    }
  }
  const uint32_t id = options.id == 0 ? next_id_ : options.id;
  if (current->FindEntity(id) != nullptr) {
    return refuse(protocol::ErrorCode::kInternal, "entity id " + std::to_string(id) + " already in use");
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
  e->wander = config.wander;
  e->seed = config.seed;
  e->speed_param = e->def->FindParam("speed");
  e->wave_param = e->def->FindParam("wave");
  if (e->speed_param >= 0 &&
      e->def->params[static_cast<size_t>(e->speed_param)].signature.type != graph::ValueType::kFloat) {
    e->speed_param = -1;
  }
  if (e->wave_param >= 0 &&
      e->def->params[static_cast<size_t>(e->wave_param)].signature.type != graph::ValueType::kTrigger) {
    e->wave_param = -1;
  }
  const protocol::RigCodec& codec = e->rig->codec;
  e->quantized = protocol::PoseHistory(codec, 64);
  // Compact blocks run ~2-10 bytes per joint; a larger one is simply encoded each time.
  e->blocks = BlockCache(8, 64 + 16 * static_cast<size_t>(codec.num_joints() + 1) +
                                4 * static_cast<size_t>(codec.num_morph_weights));
  e->scratch.resize(static_cast<size_t>(codec.num_joints()));
  e->morphs = e->rig->rig->skeleton.rest_morph_weights;
  e->history = std::make_shared<WorldHistory>(codec.num_joints(), options_.limits.history_ticks);
  auto shadow = std::make_shared<Shadow>();
  shadow->id = id;
  shadow->name = e->name;
  shadow->graph_name = e->graph_name;
  shadow->rig_name = e->rig->name;
  shadow->placement = e->placement;
  shadow->seed = e->seed;
  shadow->wander = e->wander;
  shadow->instance = std::make_unique<graph::GraphInstance>(*e->instance);
  e->shadow = std::move(shadow);
  next_id_ = std::max(next_id_, id + 1);
  next_id_published_.store(next_id_, std::memory_order_relaxed);

  std::vector<CatalogEntity> entities = current->entities;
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
  const auto at = std::lower_bound(entities.begin(), entities.end(), id,
                                   [](const CatalogEntity& x, uint32_t v) { return x.id < v; });
  entities.insert(at, std::move(ce));
  ReserveOutboxesLocked(entities);
  PublishCatalogLocked(std::move(entities));
  // Same queue as the session's later commands for this id: they apply after the entity.
  Command c;
  c.kind = Command::Kind::kAddEntity;
  c.entity_id = id;
  c.prepared = std::move(e);
  {
    std::lock_guard<std::mutex> queue(command_mutex_);
    pending_.push_back(std::move(c));
  }
  result.id = id;
  return result;
}

bool Engine::DestroyEntity(uint32_t id) {
  CollectRetired();
  std::lock_guard<std::mutex> lock(control_mutex_);
  const std::shared_ptr<const Catalog> current = catalog();
  if (current->FindEntity(id) == nullptr) return false;
  std::vector<CatalogEntity> entities;
  entities.reserve(current->entities.size());
  for (const CatalogEntity& e : current->entities) {
    if (e.id != id) entities.push_back(e);
  }
  PublishCatalogLocked(std::move(entities));
  Command c;
  c.kind = Command::Kind::kRemoveEntity;
  c.entity_id = id;
  std::lock_guard<std::mutex> queue(command_mutex_);
  pending_.push_back(std::move(c));
  return true;
}

void Engine::ReserveOutboxesLocked(const std::vector<CatalogEntity>& entities) {
  size_t bytes = 0;
  for (const CatalogEntity& e : entities) {
    if (e.rig_asset) bytes += EntityFrameBytes(e.rig_asset->codec);
  }
  const size_t bound = FrameBytesBound(bytes, entities.size());
  std::erase_if(outboxes_, [](const std::weak_ptr<Outbox>& o) { return o.expired(); });
  for (const std::weak_ptr<Outbox>& weak : outboxes_) {
    if (const std::shared_ptr<Outbox> o = weak.lock()) o->Reserve(bound);
  }
}

void Engine::PublishCatalogLocked(std::vector<CatalogEntity> entities) {
  auto c = std::make_shared<Catalog>();
  c->rigs = rigs_;
  // The newest definition of each name only (graphs_ keeps older ones for their event names).
  for (auto g = graphs_.rbegin(); g != graphs_.rend(); ++g) {
    bool newer = false;
    for (const GraphEntry& seen : c->graphs) newer = newer || seen.name == g->name;
    if (!newer) c->graphs.insert(c->graphs.begin(), *g);
  }
  c->entities = std::move(entities);
  std::lock_guard<std::mutex> lock(catalog_mutex_);
  catalog_ = std::move(c);
}

std::shared_ptr<const Catalog> Engine::catalog() const {
  std::lock_guard<std::mutex> lock(catalog_mutex_);
  return catalog_;
}

std::shared_ptr<Engine::Subscriber> Engine::PrepareSubscriber(Command& c) {
  auto sub = std::make_shared<Subscriber>();
  const size_t max_entities = static_cast<size_t>(options_.limits.max_entities);
  sub->session_id = c.session_id;
  sub->outbox = c.outbox;
  sub->encoding = c.encoding;
  sub->transport = c.transport;
  sub->rate_divisor = std::max(1, c.rate_divisor);
  sub->all = c.entity_ids.empty();
  sub->ids = std::move(c.entity_ids);
  std::sort(sub->ids.begin(), sub->ids.end());
  sub->ids.reserve(std::max(max_entities, sub->ids.size()));
  sub->tracks.reserve(max_entities);
  sub->events.resize(kEventQueuePerSubscriber);
  if (sub->outbox) sub->dropped_seen = sub->outbox->dropped();
  return sub;
}

void Engine::Push(Command command) {
  CollectRetired();
  if (command.kind == Command::Kind::kSubscribe) {
    command.prepared = PrepareSubscriber(command);
    if (command.outbox) {
      std::lock_guard<std::mutex> lock(control_mutex_);
      const bool known = std::any_of(outboxes_.begin(), outboxes_.end(), [&](const auto& o) {
        return o.lock() == command.outbox;
      });
      if (!known) outboxes_.push_back(command.outbox);
      ReserveOutboxesLocked(catalog()->entities);
    }
  }
  std::lock_guard<std::mutex> lock(command_mutex_);
  pending_.push_back(std::move(command));
}

void Engine::Retire(std::shared_ptr<void> object) {
  std::lock_guard<std::mutex> lock(retired_mutex_);
  if (retired_.size() < retired_.capacity()) retired_.push_back(std::move(object));
  // else the reference drops here (a free on the tick thread; only after thousands of
  // structural changes with no control activity in between).
}

void Engine::CollectRetired() {
  std::vector<std::shared_ptr<void>> dead;
  {
    std::lock_guard<std::mutex> lock(retired_mutex_);
    if (retired_.empty()) return;
    dead.reserve(retired_.size());
    for (auto& p : retired_) dead.push_back(std::move(p));
    retired_.clear();  // keeps its capacity
  }
}

int64_t Engine::TickStartNs(int64_t tick) const {
  return start_ns_.load(std::memory_order_acquire) + tick * period_ns_;
}

void Engine::SyncSubscriberTrackers(Subscriber& sub) {
  // In place: tracks stay aligned with entities_ (insert/erase keep them so); only `on` and
  // trackers of new ids change. Capacity was reserved when the subscriber was prepared.
  if (sub.tracks.size() != entities_.size()) sub.tracks.resize(entities_.size());
  for (size_t i = 0; i < entities_.size(); ++i) {
    Subscriber::Track& t = sub.tracks[i];
    const uint32_t id = entities_[i]->id;
    if (t.id != id) t = Subscriber::Track{id, false, protocol::BaselineTracker{}};
    t.on = sub.all || std::binary_search(sub.ids.begin(), sub.ids.end(), id);
  }
}

Engine::Entity* Engine::FindLive(uint32_t id) {
  const auto it = std::lower_bound(entities_.begin(), entities_.end(), id,
                                   [](const std::shared_ptr<Entity>& x, uint32_t v) { return x->id < v; });
  return it == entities_.end() || (*it)->id != id ? nullptr : it->get();
}

graph::GraphInstance* Engine::mutable_instance(uint32_t id) {
  Entity* e = FindLive(id);
  return e == nullptr ? nullptr : e->instance.get();
}

void Engine::AddEntityNow(std::shared_ptr<Entity> e) {
  const uint32_t id = e->id;
  if (FindLive(id) != nullptr || entities_.size() == entities_.capacity()) {
    Retire(std::move(e));  // cannot happen through Create (ids unique, limit checked)
    return;
  }
  const auto at = std::lower_bound(entities_.begin(), entities_.end(), id,
                                   [](const std::shared_ptr<Entity>& x, uint32_t v) { return x->id < v; });
  const size_t index = static_cast<size_t>(at - entities_.begin());
  entities_.insert(at, std::move(e));
  for (auto& sub : subscribers_) {
    Subscriber::Track t;
    t.id = id;
    // Ids are never reused, so an explicit id list cannot name an entity created after it.
    t.on = sub->all || std::binary_search(sub->ids.begin(), sub->ids.end(), id);
    sub->tracks.insert(sub->tracks.begin() + static_cast<long>(index), t);
  }
}

void Engine::RemoveEntityNow(uint32_t id) {
  const auto it = std::lower_bound(entities_.begin(), entities_.end(), id,
                                   [](const std::shared_ptr<Entity>& x, uint32_t v) { return x->id < v; });
  if (it == entities_.end() || (*it)->id != id) return;
  const size_t index = static_cast<size_t>(it - entities_.begin());
  Retire(std::move(*it));
  entities_.erase(it);
  for (auto& sub : subscribers_) {
    sub->tracks.erase(sub->tracks.begin() + static_cast<long>(index));
    size_t kept = 0;
    for (size_t k = 0; k < sub->num_events; ++k) {
      if (sub->events[k].entity_id != id) sub->events[kept++] = sub->events[k];
    }
    sub->num_events = kept;
  }
}

void Engine::ApplyCommands() {
  {
    std::lock_guard<std::mutex> lock(command_mutex_);
    applying_.swap(pending_);
  }
  bool entities_changed = false;
  for (Command& c : applying_) {
    counters_.commands.fetch_add(1, std::memory_order_relaxed);
    Entity* entity = nullptr;
    switch (c.kind) {
      case Command::Kind::kSetParam:
      case Command::Kind::kFire:
      case Command::Kind::kSetJointOverride:
      case Command::Kind::kClearJointOverride:
      case Command::Kind::kSetTarget:
      case Command::Kind::kClearTarget:
        entity = FindLive(c.entity_id);
        if (entity == nullptr) continue;  // destroyed meanwhile
        break;
      default: break;
    }
    switch (c.kind) {
      case Command::Kind::kSetParam:
        if (c.param < 0 || c.param >= static_cast<int>(entity->def->params.size())) break;
        if (entity->wander && c.param == entity->speed_param) {
          entity->wander = false;  // a controller takes over: stop the demo wander
          Log("posecastd: info wander_stopped id=%u reason=controller_set", entity->id);
        }
        entity->instance->SetParam(c.param, c.value);
        if (input_observer_) input_observer_(tick_, c);
        break;
      case Command::Kind::kFire:
        if (c.param < 0 || c.param >= static_cast<int>(entity->def->params.size())) break;
        entity->instance->Fire(c.param);
        if (input_observer_) input_observer_(tick_, c);
        break;
      case Command::Kind::kSetJointOverride: {
        graph::JointOverride o;
        o.rotation = c.rotation;
        o.translation = c.translation;
        o.has_translation = c.has_translation;
        o.model_space = c.model_space;
        o.weight = c.weight;
        entity->instance->SetJointOverride(c.param, o);
        if (input_observer_) input_observer_(tick_, c);
        break;
      }
      case Command::Kind::kClearJointOverride:
        if (c.param < 0) {
          entity->instance->ClearJointOverrides();
        } else {
          entity->instance->ClearJointOverride(c.param);
        }
        if (input_observer_) input_observer_(tick_, c);
        break;
      case Command::Kind::kSetTarget:
      case Command::Kind::kClearTarget:
        ApplyTargetCommand(*entity, c);
        if (input_observer_) input_observer_(tick_, c);
        break;
      case Command::Kind::kAddEntity:
        AddEntityNow(std::static_pointer_cast<Entity>(std::move(c.prepared)));
        entities_changed = true;
        break;
      case Command::Kind::kRemoveEntity:
        RemoveEntityNow(c.entity_id);
        entities_changed = true;
        break;
      case Command::Kind::kSubscribe: {
        auto prepared = std::static_pointer_cast<Subscriber>(std::move(c.prepared));
        if (prepared == nullptr) break;
        Subscriber* sub = nullptr;
        for (auto& s : subscribers_) {
          if (s->session_id == c.session_id) sub = s.get();
        }
        if (sub == nullptr) {
          if (subscribers_.size() == subscribers_.capacity()) {
            Retire(std::move(prepared));  // over the client limit: sessions are refused before
            break;
          }
          SyncSubscriberTrackers(*prepared);
          subscribers_.push_back(std::move(prepared));
          break;
        }
        sub->encoding = prepared->encoding;
        sub->rate_divisor = prepared->rate_divisor;
        sub->all = prepared->all;
        std::swap(sub->ids, prepared->ids);
        if (prepared->outbox != sub->outbox || prepared->transport != sub->transport) {
          // Another stream (e.g. TCP -> UDP): its receiver holds none of our baselines.
          std::swap(sub->outbox, prepared->outbox);
          sub->transport = prepared->transport;
          sub->dropped_seen = sub->outbox ? sub->outbox->dropped() : 0;
          for (auto& t : sub->tracks) t.tracker = protocol::BaselineTracker{};
        }
        SyncSubscriberTrackers(*sub);
        Retire(std::move(prepared));
        break;
      }
      case Command::Kind::kUnsubscribe:
      case Command::Kind::kSessionClosed:
        for (auto it = subscribers_.begin(); it != subscribers_.end(); ++it) {
          Subscriber& s = **it;
          if (s.session_id != c.session_id) continue;
          if (c.kind == Command::Kind::kUnsubscribe && !c.entity_ids.empty()) {
            if (s.all) {
              s.all = false;
              s.ids.clear();
              for (const auto& e : entities_) s.ids.push_back(e->id);  // within reserved capacity
            }
            for (uint32_t id : c.entity_ids) s.ids.erase(std::remove(s.ids.begin(), s.ids.end(), id), s.ids.end());
            SyncSubscriberTrackers(s);
          } else {
            Retire(std::move(*it));
            subscribers_.erase(it);
          }
          break;
        }
        break;
    }
  }
  applying_.clear();
  if (entities_changed) {
    size_t bytes = 0;
    for (const auto& x : entities_) bytes += EntityFrameBytes(x->rig->codec);
    frame_bytes_bound_ = FrameBytesBound(bytes, entities_.size());
    counters_.entities.store(static_cast<int64_t>(entities_.size()));
  }
  int64_t subs = 0;
  for (const auto& s : subscribers_) {
    for (const auto& t : s->tracks) subs += t.on ? 1 : 0;
  }
  counters_.subscriptions.store(subs, std::memory_order_relaxed);
}

namespace {
uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
}  // namespace

void Engine::Wander(Entity& e, int64_t tick) {
  const int64_t rate = options_.tick_rate_hz;
  if (e.speed_param >= 0) {
    // Every 3 s a new target speed: idle every fourth segment, else uniform over [0.5, max].
    const graph::ParamDef& def = e.def->params[static_cast<size_t>(e.speed_param)];
    const float lo = def.has_range ? def.min : 0.0f;
    const float hi = def.has_range ? def.max : 8.0f;
    const int64_t segment = 3 * rate;
    auto target = [&](int64_t s) -> float {
      if (s % 4 == 0) return lo;
      const double u = static_cast<double>(SplitMix64(e.seed * 1000003u + static_cast<uint64_t>(s)) >> 11) *
                       (1.0 / 9007199254740992.0);
      return static_cast<float>(std::min<double>(hi, lo + 0.5 + u * (hi - lo - 0.5)));
    };
    const int64_t s = tick / segment;
    const float from = s > 0 ? target(s - 1) : lo;
    const float to = target(s);
    const float ramp = std::min(1.0f, static_cast<float>(tick % segment) / static_cast<float>(rate));
    const float smooth = ramp * ramp * (3.0f - 2.0f * ramp);
    const float speed = from + (to - from) * smooth;
    e.instance->SetFloat(e.speed_param, speed);
    if (input_observer_) {
      Command c;  // on the stack, no allocation: the observer sees what the wander applied
      c.kind = Command::Kind::kSetParam;
      c.entity_id = e.id;
      c.param = e.speed_param;
      c.value.x = speed;
      input_observer_(tick_, c);
    }
  }
  if (e.wave_param >= 0 && (tick + static_cast<int64_t>(e.seed % 1000)) % (7 * rate) == 0) {
    e.instance->Fire(e.wave_param);
    if (input_observer_) {
      Command c;
      c.kind = Command::Kind::kFire;
      c.entity_id = e.id;
      c.param = e.wave_param;
      input_observer_(tick_, c);
    }
  }
}

void Engine::EvaluateOne(void* self_ptr, int index) {
  Engine& self = *static_cast<Engine*>(self_ptr);
  Entity& e = *self.entities_[static_cast<size_t>(index)];
  e.instance->Advance(self.advance_);
  const uint32_t tick = static_cast<uint32_t>(self.tick_);
  e.model = e.placement_matrix * MeshWorld(e.rig->rig->skeleton, e.instance->local_pose());
  const protocol::PoseInput in = e.RawInput(tick);
  const protocol::QuantizedPose* previous =
      e.have_previous ? e.quantized.Find(e.previous_tick) : nullptr;
  protocol::QuantizedPose* slot = e.quantized.Insert(tick);
  e.quantized_ok = slot != nullptr &&
                   protocol::QuantizePose(e.rig->codec, in, previous, e.scratch, *slot) ==
                       WireError::kNone;
  e.current_tick = tick;
  if (e.quantized_ok) {
    e.previous_tick = tick;
    e.have_previous = true;
  }
  e.history->Record(tick, e.model, in.palette, e.rig->codec.binds);
}

namespace {
// What a subscriber's compact block of this tick is coded against: its newest acknowledged
// poses still in the entity's history (none: a keyframe), and the block's cache key.
protocol::Baselines AckedBaselines(const protocol::PoseHistory& history,
                                   const protocol::BaselineTracker& tracker, uint32_t tick,
                                   BlockKey& key) {
  protocol::Baselines base;
  uint32_t a = 0, b = 0;
  bool has_b = false;
  if (tracker.Newest(a, has_b, b)) {
    base.a = history.Find(a);
    base.b = has_b && base.a != nullptr ? history.Find(b) : nullptr;
  }
  key = BlockKey{};
  key.tick = tick;
  key.has_a = base.a != nullptr;
  key.has_b = base.b != nullptr;
  key.a = key.has_a ? a : 0;
  key.b = key.has_b ? b : 0;
  return base;
}
}  // namespace

protocol::PoseInput Engine::Entity::RawInput(uint32_t tick) const {
  protocol::PoseInput in;
  in.tick = tick;
  in.palette = instance->palette();
  in.model = model;
  in.morph_weights = morphs;
  return in;
}

void Engine::PublishFrame(Subscriber& sub, Outbox::Slot* slot, size_t bytes) {
  if (bytes == 0) {
    sub.outbox->Abandon(slot);
    return;
  }
  slot->tick_start_ns = tick_begin_ns_;
  sub.outbox->Publish(slot, bytes);
  counters_.frames_sent.fetch_add(1, std::memory_order_relaxed);
  (sub.encoding == Encoding::kRaw ? counters_.bytes_raw : counters_.bytes_compact)
      .fetch_add(bytes, std::memory_order_relaxed);
}

void Engine::Encode(Subscriber& sub, uint32_t tick) {
  const uint64_t dropped = sub.outbox->dropped();
  counters_.frames_dropped.fetch_add(dropped - sub.dropped_seen, std::memory_order_relaxed);
  sub.dropped_seen = dropped;
  // Acknowledgements first: they decide the baselines of this frame.
  size_t n = 0;
  while ((n = sub.outbox->DrainAcks(ack_scratch_)) > 0) {
    for (size_t k = 0; k < n; ++k) {
      const protocol::FrameAckEntry& a = ack_scratch_[k];
      const auto it = std::lower_bound(sub.tracks.begin(), sub.tracks.end(), a.entity_id,
                                       [](const Subscriber::Track& t, uint32_t v) { return t.id < v; });
      if (it != sub.tracks.end() && it->id == a.entity_id) it->tracker.OnAck(a.tick);
    }
    if (n < ack_scratch_.size()) break;
  }
  if (tick % static_cast<uint32_t>(sub.rate_divisor) != 0) return;
  bool any = sub.num_events > 0;
  for (const auto& t : sub.tracks) any = any || t.on;
  if (!any) return;
  Outbox::Slot* slot = sub.outbox->Acquire(frame_bytes_bound_);
  if (slot == nullptr) return;
  const std::span<uint8_t> out(slot->data.data(), frame_bytes_bound_);
  if (sub.transport == protocol::Transport::kUdp) {
    size_t bytes = EncodeUdp(sub, tick, out);
    // Events are TCP messages: they ride after the datagrams as a TCP record, which the network
    // thread hands to the session's TCP connection (UdpCore::forward_tcp).
    if (sub.num_events > 0) {
      const size_t body_at = bytes + kUdpRecordHeaderBytes;
      size_t n = 0;
      if (body_at < out.size()) {
        n = WriteEvents(sub, out.subspan(body_at, std::min(out.size() - body_at, kMaxUdpTcpRecordBytes)));
      }
      if (n > 0) {
        MarkUdpTcpRecord(out, bytes, n);
        bytes = body_at + n;
      } else {
        counters_.events_dropped.fetch_add(sub.num_events, std::memory_order_relaxed);
        sub.num_events = 0;
      }
    }
    PublishFrame(sub, slot, bytes);
    return;
  }
  size_t pos = 0, message_start = 0;
  std::optional<protocol::FrameBuilder> frame;
  auto close = [&] {
    const size_t body = frame->Finish();
    if (body == 0) {
      pos = message_start;
    } else {
      protocol::WriteMessageHeader(protocol::MessageType::kPaletteFrame, body,
                                   out.subspan(message_start));
      pos = message_start + protocol::kMessageHeaderBytes + body;
    }
    frame.reset();
  };
  for (size_t i = 0; i < entities_.size(); ++i) {
    Subscriber::Track& track = sub.tracks[i];
    if (!track.on) continue;
    const Entity& e = *entities_[i];
    if (!frame || frame->block_count() == protocol::kMaxBlocksPerFrame) {
      if (frame) close();
      message_start = pos;
      frame.emplace(out.subspan(pos + protocol::kMessageHeaderBytes), tick);
    }
    size_t written = 0;
    WireError err = WireError::kNotRepresentable;
    if (sub.encoding == Encoding::kCompact && e.quantized_ok) {
      BlockKey key;
      const protocol::Baselines base = AckedBaselines(e.quantized, track.tracker, tick, key);
      const protocol::QuantizedPose* current = e.quantized.Find(tick);
      if (current != nullptr) {
        err = e.blocks.Write(e.rig->codec, e.id, *current, base, key, frame->remaining(), written);
      }
      if (err == WireError::kNone) {
        track.tracker.OnSent(tick);
        if (base.a == nullptr) counters_.keyframes.fetch_add(1, std::memory_order_relaxed);
      }
    }
    if (err != WireError::kNone) {
      if (sub.encoding == Encoding::kCompact) {
        counters_.raw_fallbacks.fetch_add(1, std::memory_order_relaxed);
      }
      err = protocol::WriteRawBlock(e.rig->codec, e.id, e.RawInput(tick), {}, frame->remaining(),
                                    written);
    }
    if (err == WireError::kNone && frame->Commit(written)) continue;
    counters_.encode_errors.fetch_add(1, std::memory_order_relaxed);
  }
  if (frame) close();
  // Events ride in the same slot, after the frame: the stream stays one message sequence, and
  // a slow client loses old events with old frames (bounded, never waited on).
  if (sub.num_events > 0) pos += WriteEvents(sub, out.subspan(pos));
  PublishFrame(sub, slot, pos);
}

size_t Engine::WriteEvents(Subscriber& sub, std::span<uint8_t> out) {
  const size_t n = sub.num_events;
  sub.num_events = 0;
  if (out.size() < protocol::kMessageHeaderBytes) return 0;
  protocol::ByteWriter w(out.subspan(protocol::kMessageHeaderBytes));
  size_t count = n;
  bool ok = w.Count(count, protocol::kMaxEvents, 15);
  for (size_t k = 0; ok && k < n; ++k) {
    PendingEvent& ev = sub.events[k];
    uint8_t kind = static_cast<uint8_t>(ev.kind);
    // [0, 1) on the wire; names are bounded by the protocol's name length.
    float sub_tick = ev.sub_tick >= 0.0f ? ev.sub_tick : 0.0f;
    if (!(sub_tick < 1.0f)) sub_tick = std::nextafter(1.0f, 0.0f);
    event_name_.assign(*ev.name, 0, protocol::kMaxNameBytes);  // capacity reserved: no allocation
    ok = w.Uint<uint32_t>(ev.tick, 0, 0xFFFFFFFFu) && w.Float(sub_tick) &&
         w.Uint<uint32_t>(ev.entity_id, 0, 0xFFFFFFFFu) && w.Uint<uint8_t>(kind, 0, 3) &&
         w.String(event_name_, protocol::kMaxNameBytes);
  }
  if (!ok) {
    counters_.encode_errors.fetch_add(1, std::memory_order_relaxed);
    return 0;
  }
  counters_.events_sent.fetch_add(n, std::memory_order_relaxed);
  return protocol::WriteMessageHeader(protocol::MessageType::kEvents, w.size(), out);
}

void Engine::QueueEvents() {
  if (subscribers_.empty()) return;
  const uint32_t tick = static_cast<uint32_t>(tick_);
  for (size_t i = 0; i < entities_.size(); ++i) {
    const Entity& e = *entities_[i];
    const graph::GraphInstance& inst = *e.instance;
    // Instance ticks differ from engine ticks after a restore: map by distance from "now".
    const int64_t offset = tick_ - inst.tick();
    auto queue = [&](uint32_t at, float sub_tick, protocol::EventKind kind, const std::string* name) {
      if (name == nullptr) return;
      for (auto& sub : subscribers_) {
        if (!sub->tracks[i].on) continue;
        if (sub->num_events == sub->events.size()) {
          counters_.events_dropped.fetch_add(1, std::memory_order_relaxed);
          continue;
        }
        sub->events[sub->num_events++] = PendingEvent{at, sub_tick, e.id, kind, name};
      }
    };
    for (const graph::GraphEvent& ev : inst.events()) {
      queue(static_cast<uint32_t>(ev.tick + offset), ev.sub_tick, protocol::EventKind::kMarker, ev.name);
    }
    for (const std::string* name : inst.finished()) queue(tick, 0.0f, protocol::EventKind::kStateExit, name);
    for (const std::string* name : inst.started()) queue(tick, 0.0f, protocol::EventKind::kStateEnter, name);
  }
}

// UDP: the same choices as Encode (acknowledged baselines, raw fallback), packed into
// datagram records by UdpFramePacker (pieces when a block does not fit one datagram).
size_t Engine::EncodeUdp(Subscriber& sub, uint32_t tick, std::span<uint8_t> out) {
  UdpFramePacker packer(out, tick);
  for (size_t i = 0; i < entities_.size(); ++i) {
    Subscriber::Track& track = sub.tracks[i];
    if (!track.on) continue;
    const Entity& e = *entities_[i];
    bool ok = false;
    const protocol::QuantizedPose* current = e.quantized_ok ? e.quantized.Find(tick) : nullptr;
    if (sub.encoding == Encoding::kCompact && current != nullptr) {
      BlockKey key;
      const protocol::Baselines base = AckedBaselines(e.quantized, track.tracker, tick, key);
      ok = packer.AddCompact(e.rig->codec, e.id, *current, base, &e.blocks, key);
      if (ok) {
        track.tracker.OnSent(tick);
        if (base.a == nullptr) counters_.keyframes.fetch_add(1, std::memory_order_relaxed);
      }
    }
    if (!ok) {
      if (sub.encoding == Encoding::kCompact) {
        counters_.raw_fallbacks.fetch_add(1, std::memory_order_relaxed);
      }
      ok = packer.AddRaw(e.rig->codec, e.id, e.RawInput(tick));
    }
    if (!ok) counters_.encode_errors.fetch_add(1, std::memory_order_relaxed);
  }
  return packer.Finish();
}

void Engine::RunTick(int64_t tick, int advance) {
  tick_ = tick;
  tick_begin_ns_ = clock_.NowNs();
  advance_ = std::max(1, advance);
  ApplyCommands();
  for (auto& e : entities_) {
    if (e->wander) Wander(*e, tick);
  }
  if (input_hook_) input_hook_(tick, advance_);
  pool_.Run(static_cast<int>(entities_.size()), &Engine::EvaluateOne, this);
  if (evaluated_hook_) evaluated_hook_(tick, advance_);
  QueueEvents();
  for (auto& sub : subscribers_) Encode(*sub, static_cast<uint32_t>(tick));
  current_tick_.store(static_cast<uint32_t>(tick), std::memory_order_release);
  counters_.ticks.fetch_add(1, std::memory_order_relaxed);
  if (on_frames_ && !subscribers_.empty()) on_frames_();
}

void Engine::Run(const std::atomic<bool>& stop, int64_t duration_ns) {
  struct NoWaitLogging {
    NoWaitLogging() { LogRing::SetThisThreadNoWait(true); }
    ~NoWaitLogging() { LogRing::SetThisThreadNoWait(false); }
  } no_wait_logging;
  const int64_t start = clock_.NowNs();
  start_ns_.store(start, std::memory_order_release);
  TickScheduler scheduler(start, period_ns_);
  const int64_t end = duration_ns > 0 ? start + duration_ns : 0;
  next_snapshot_ns_ = start + snapshot_interval_ns_;
  int64_t advance = 1;
  while (!stop.load(std::memory_order_acquire)) {
    const int64_t deadline = scheduler.Deadline(scheduler.tick());
    if (end != 0 && deadline >= end) break;
    clock_.SleepUntilNs(deadline);
    if (tick_hook_) tick_hook_();
    const int64_t begin = clock_.NowNs();
    jitter_.Add(begin - deadline);
    RunTick(scheduler.tick(), static_cast<int>(std::min<int64_t>(advance, 1 << 20)));
    const int64_t finished = clock_.NowNs();
    durations_.Add(finished - begin);
    advance = scheduler.Finish(finished);
    overruns_.store(scheduler.overruns(), std::memory_order_relaxed);
    skipped_.store(scheduler.skipped_ticks(), std::memory_order_relaxed);
    if (snapshot_ready_ && snapshot_interval_ns_ > 0 && finished >= next_snapshot_ns_) {
      next_snapshot_ns_ = finished + snapshot_interval_ns_;
      if (CaptureShadows()) snapshot_ready_();
    }
  }
}

namespace {
EngineSnapshot::Entity SnapshotEntity(uint32_t id, const std::string& name, const std::string& graph,
                                      const std::string& rig, const protocol::Placement& placement,
                                      bool wander, uint64_t seed, const graph::GraphInstance& inst) {
  EngineSnapshot::Entity out;
  out.id = id;
  out.rig = rig;
  EntityConfig& c = out.config;
  c.id = name;
  c.graph = graph;
  std::copy(placement.translation, placement.translation + 3, c.position);
  std::copy(placement.rotation, placement.rotation + 4, c.rotation);
  c.scale = placement.scale;
  c.wander = wander;
  c.seed = seed;
  const graph::GraphDef& def = inst.graph();
  for (size_t p = 0; p < def.params.size(); ++p) {
    const graph::ParamSignature& sig = def.params[p].signature;
    const graph::Value& v = inst.param_value(static_cast<int>(p));
    EntityConfig::Param param;
    param.name = sig.name;
    switch (sig.type) {
      case graph::ValueType::kFloat: param.number = v.x; break;
      case graph::ValueType::kInt: param.number = v.i; break;
      case graph::ValueType::kBool:
        param.kind = EntityConfig::Param::Kind::kBool;
        param.boolean = v.i != 0;
        break;
      case graph::ValueType::kEnum:
        param.kind = EntityConfig::Param::Kind::kString;
        if (v.i >= 0 && v.i < static_cast<int>(sig.enum_values.size())) {
          param.text = sig.enum_values[static_cast<size_t>(v.i)];
        }
        break;
      case graph::ValueType::kVec2:
        param.kind = EntityConfig::Param::Kind::kVec2;
        param.vec[0] = v.x;
        param.vec[1] = v.y;
        break;
      default: continue;  // triggers (and types the state file cannot hold) are not kept
    }
    c.params.push_back(std::move(param));
  }
  // The graph state restores everything the parameters say and more (machine stacks, phases).
  out.graph_state = inst.Snapshot();
  return out;
}
}  // namespace

bool Engine::CaptureShadows() {
  std::unique_lock<std::mutex> lock(shadow_mutex_, std::try_to_lock);
  // The writer is reading, or has not collected the previous capture: skip this interval
  // rather than wait (and rather than drop shadow references here, which could free).
  if (!lock.owns_lock() || shadow_ready_) {
    counters_.snapshots_skipped.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  shadow_list_.clear();  // already empty: CollectSnapshot clears it
  for (const auto& e : entities_) {
    Shadow& shadow = *e->shadow;
    *shadow.instance = *e->instance;  // same graph, same buffer sizes: copies, no allocation
    shadow.wander = e->wander;
    shadow_list_.push_back(e->shadow);
  }
  shadow_tick_ = tick_;
  shadow_next_id_ = next_id_published_.load(std::memory_order_relaxed);
  shadow_ready_ = true;
  return true;
}

std::optional<EngineSnapshot> Engine::CollectSnapshot() {
  std::lock_guard<std::mutex> lock(shadow_mutex_);
  if (!shadow_ready_) return std::nullopt;
  EngineSnapshot snap;
  snap.next_id = shadow_next_id_;
  snap.tick = shadow_tick_;
  for (const auto& s : shadow_list_) {
    snap.entities.push_back(SnapshotEntity(s->id, s->name, s->graph_name, s->rig_name,
                                           s->placement, s->wander, s->seed, *s->instance));
  }
  shadow_list_.clear();
  shadow_ready_ = false;
  return snap;
}

EngineSnapshot Engine::Snapshot() {
  ApplyCommands();  // no tick runs: apply what the control side queued (e.g. late creations)
  EngineSnapshot snap;
  snap.next_id = next_id_published_.load(std::memory_order_relaxed);
  snap.tick = tick_;
  for (const auto& e : entities_) {
    snap.entities.push_back(SnapshotEntity(e->id, e->name, e->graph_name, e->rig->name,
                                           e->placement, e->wander, e->seed, *e->instance));
  }
  return snap;
}

int FindTargetSlot(const graph::GraphDef& def, std::string_view name) {
  // Same lookup as GraphInstance::FindTarget, on the shared definition (the I/O thread has no
  // instance to ask).
  for (size_t i = 0; i < def.target_slots.size(); ++i) {
    if (def.target_slots[i] == name) return static_cast<int>(i);
  }
  return -1;
}

void Engine::ApplyTargetCommand(Entity& e, const Command& c) {
  if (c.kind == Command::Kind::kSetTarget) {
    e.instance->SetTarget(c.param, c.target, c.weight);
  } else {
    e.instance->ClearTarget(c.param);
  }
}

const graph::GraphInstance* Engine::instance(uint32_t id) const {
  for (const auto& e : entities_) {
    if (e->id == id) return e->instance.get();
  }
  return nullptr;
}

std::span<const glm::mat4> Engine::palette(uint32_t id) const {
  for (const auto& e : entities_) {
    if (e->id == id) return e->instance->palette();
  }
  return {};
}

glm::mat4 Engine::model(uint32_t id) const {
  for (const auto& e : entities_) {
    if (e->id == id) return e->model;
  }
  return glm::mat4(1.0f);
}

}  // namespace posecast::daemon
