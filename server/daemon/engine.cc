#include "server/daemon/engine.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <optional>

#include "anim/graph/default_graph.h"
#include "anim/graph/graph_loader.h"
#include "protocol/frame.h"

namespace posecast::daemon {

using protocol::Encoding;
using protocol::WireError;

struct Engine::Entity {
  uint32_t id = 0;
  std::string name, graph_name;
  std::shared_ptr<const LoadedRig> rig;
  std::shared_ptr<const graph::GraphDef> def;
  protocol::Placement placement;
  glm::mat4 placement_matrix{1.0f};
  std::unique_ptr<graph::GraphInstance> instance;
  bool wander = false;
  uint64_t seed = 1;
  int speed_param = -1, wave_param = -1;

  // Per-tick outputs (written by one worker, read by the tick thread after the join).
  glm::mat4 model{1.0f};
  protocol::PoseHistory quantized;
  bool quantized_ok = false;
  bool have_previous = false;
  uint32_t current_tick = 0, previous_tick = 0;
  std::vector<glm::mat4> scratch;
  std::vector<float> morphs;
  std::shared_ptr<WorldHistory> history;
};

struct Engine::Subscriber {
  uint64_t session_id = 0;
  std::shared_ptr<Outbox> outbox;
  Encoding encoding = Encoding::kCompact;
  int rate_divisor = 1;
  bool all = true;
  std::vector<uint32_t> ids;  // sorted, when !all
  struct Track {
    uint32_t id = 0;
    bool on = false;
    protocol::BaselineTracker tracker;
  };
  std::vector<Track> tracks;  // aligned with entities_
  uint64_t dropped_seen = 0;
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
  pending_.reserve(1024);
  applying_.reserve(1024);
  PublishCatalog();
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
  for (const auto& r : rigs_) {
    if (r->name == config.name) return true;
  }
  std::shared_ptr<const LoadedRig> rig = LoadRigAsset(config.name, config.path, error);
  if (rig == nullptr) return false;
  rigs_.push_back(std::move(rig));
  PublishCatalog();
  return true;
}

bool Engine::AddGraph(const GraphConfig& config, std::vector<std::string>* problems) {
  for (const GraphEntry& g : graphs_) {
    if (g.name == config.name) return true;
  }
  std::shared_ptr<const LoadedRig> rig;
  for (const auto& r : rigs_) {
    if (r->name == config.rig) rig = r;
  }
  if (rig == nullptr) {
    problems->push_back("graph '" + config.name + "': unknown rig '" + config.rig + "'");
    return false;
  }
  graph::LoadResult result;
  if (config.path == "default") {
    result = graph::LoadGraph(graph::DefaultGraphToml(), "default", rig->rig);
  } else {
    std::string text;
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
  graphs_.push_back({config.name, config.rig, std::move(result.graph)});
  PublishCatalog();
  return true;
}

uint32_t Engine::FindEntityByName(std::string_view name) const {
  for (const auto& e : entities_) {
    if (e->name == name) return e->id;
  }
  return 0;
}

uint32_t Engine::CreateEntity(const EntityConfig& config, uint32_t id, std::string* error) {
  if (FindEntityByName(config.id) != 0) {
    *error = "entity '" + config.id + "' already exists";
    return 0;
  }
  const GraphEntry* graph = nullptr;
  for (const GraphEntry& g : graphs_) {
    if (g.name == config.graph) graph = &g;
  }
  if (graph == nullptr) {
    *error = "entity '" + config.id + "': unknown graph '" + config.graph + "'";
    return 0;
  }
  if (id == 0) id = next_id_;
  for (const auto& e : entities_) {
    if (e->id == id) {
      *error = "entity id " + std::to_string(id) + " already in use";
      return 0;
    }
  }
  auto e = std::make_unique<Entity>();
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
      *error = "entity '" + config.id + "': unknown parameter '" + p.name + "'";
      return 0;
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
      *error = "entity '" + config.id + "': " + why;
      return 0;
    }
    e->instance->SetParam(index, value);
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
  e->scratch.resize(static_cast<size_t>(codec.num_joints()));
  e->morphs = e->rig->rig->skeleton.rest_morph_weights;
  e->history = std::make_shared<WorldHistory>(codec.num_joints(), options_.limits.history_ticks);
  next_id_ = std::max(next_id_, id + 1);
  const auto at = std::lower_bound(entities_.begin(), entities_.end(), id,
                                   [](const std::unique_ptr<Entity>& x, uint32_t v) { return x->id < v; });
  entities_.insert(at, std::move(e));
  // Upper bound of one subscriber's frame: raw blocks (the compact fallback) for every entity.
  size_t bound = 64;
  for (const auto& x : entities_) {
    bound += 2 * (32 + 48 * static_cast<size_t>(x->rig->codec.num_joints() + 1) +
                  4 * static_cast<size_t>(x->rig->codec.num_morph_weights));
  }
  bound += 16 * (entities_.size() / protocol::kMaxBlocksPerFrame + 1);
  frame_bytes_bound_ = bound;
  counters_.entities.store(static_cast<int64_t>(entities_.size()));
  for (auto& sub : subscribers_) SyncSubscriberTrackers(*sub);
  PublishCatalog();
  return id;
}

bool Engine::DestroyEntity(uint32_t id) {
  for (auto it = entities_.begin(); it != entities_.end(); ++it) {
    if ((*it)->id == id) {
      entities_.erase(it);
      counters_.entities.store(static_cast<int64_t>(entities_.size()));
      for (auto& sub : subscribers_) SyncSubscriberTrackers(*sub);
      PublishCatalog();
      return true;
    }
  }
  return false;
}

bool Engine::Reconfigure(const DaemonConfig& config) {
  bool ok = true;
  for (const RigConfig& r : config.rigs) {
    std::string error;
    if (!AddRig(r, &error)) {
      Log("posecastd: error reload_rig rig=%s problem=\"%s\"", r.name.c_str(), error.c_str());
      ok = false;
    }
  }
  for (const GraphConfig& g : config.graphs) {
    std::vector<std::string> problems;
    if (!AddGraph(g, &problems)) {
      for (const std::string& p : problems) Log("posecastd: error reload_graph problem=\"%s\"", p.c_str());
      ok = false;
    }
  }
  std::vector<EntityConfig> wanted = config.entities;
  if (!config.entities_declared) wanted.push_back(DemoEntity());
  std::vector<uint32_t> gone;
  for (const auto& e : entities_) {
    bool keep = false;
    for (const EntityConfig& w : wanted) keep = keep || w.id == e->name;
    if (!keep) gone.push_back(e->id);
  }
  for (uint32_t id : gone) {
    DestroyEntity(id);
    Log("posecastd: info entity_removed id=%u", id);
  }
  for (const EntityConfig& w : wanted) {
    if (FindEntityByName(w.id) != 0) continue;
    std::string error;
    const uint32_t id = CreateEntity(w, 0, &error);
    if (id == 0) {
      Log("posecastd: error entity_create problem=\"%s\"", error.c_str());
      ok = false;
    } else {
      Log("posecastd: info entity_created id=%u name=%s graph=%s", id, w.id.c_str(), w.graph.c_str());
    }
  }
  return ok;
}

void Engine::PublishCatalog() {
  auto c = std::make_shared<Catalog>();
  c->rigs = rigs_;
  c->graphs = graphs_;
  for (const auto& e : entities_) {
    CatalogEntity& ce = c->entities.emplace_back();
    ce.id = e->id;
    ce.name = e->name;
    ce.rig = e->rig->name;
    ce.graph = e->graph_name;
    ce.placement = e->placement;
    ce.def = e->def;
    ce.rig_asset = e->rig;
    ce.history = e->history;
  }
  std::lock_guard<std::mutex> lock(catalog_mutex_);
  catalog_ = std::move(c);
}

std::shared_ptr<const Catalog> Engine::catalog() const {
  std::lock_guard<std::mutex> lock(catalog_mutex_);
  return catalog_;
}

void Engine::Push(Command command) {
  std::lock_guard<std::mutex> lock(command_mutex_);
  pending_.push_back(std::move(command));
}

int64_t Engine::TickStartNs(int64_t tick) const {
  return start_ns_.load(std::memory_order_acquire) + tick * period_ns_;
}

void Engine::SyncSubscriberTrackers(Subscriber& sub) {
  std::vector<Subscriber::Track> tracks(entities_.size());
  for (size_t i = 0; i < entities_.size(); ++i) {
    const uint32_t id = entities_[i]->id;
    tracks[i].id = id;
    tracks[i].on = sub.all || std::binary_search(sub.ids.begin(), sub.ids.end(), id);
    for (const Subscriber::Track& old : sub.tracks) {
      if (old.id == id) tracks[i].tracker = old.tracker;
    }
  }
  sub.tracks = std::move(tracks);
}

void Engine::ApplyCommands() {
  {
    std::lock_guard<std::mutex> lock(command_mutex_);
    applying_.swap(pending_);
  }
  for (Command& c : applying_) {
    counters_.commands.fetch_add(1, std::memory_order_relaxed);
    Entity* entity = nullptr;
    if (c.kind == Command::Kind::kSetParam || c.kind == Command::Kind::kFire) {
      const auto it = std::lower_bound(entities_.begin(), entities_.end(), c.entity_id,
                                       [](const std::unique_ptr<Entity>& x, uint32_t v) { return x->id < v; });
      if (it == entities_.end() || (*it)->id != c.entity_id) continue;  // destroyed meanwhile
      entity = it->get();
      if (c.param < 0 || c.param >= static_cast<int>(entity->def->params.size())) continue;
    }
    switch (c.kind) {
      case Command::Kind::kSetParam:
        if (entity->wander && c.param == entity->speed_param) {
          entity->wander = false;  // a controller takes over: stop the demo wander
          Log("posecastd: info wander_stopped id=%u reason=controller_set", entity->id);
        }
        entity->instance->SetParam(c.param, c.value);
        break;
      case Command::Kind::kFire:
        entity->instance->Fire(c.param);
        break;
      case Command::Kind::kSubscribe: {
        Subscriber* sub = nullptr;
        for (auto& s : subscribers_) {
          if (s->session_id == c.session_id) sub = s.get();
        }
        if (sub == nullptr) {
          subscribers_.push_back(std::make_unique<Subscriber>());
          sub = subscribers_.back().get();
          sub->session_id = c.session_id;
          sub->outbox = c.outbox;
        }
        sub->encoding = c.encoding;
        sub->rate_divisor = std::max(1, c.rate_divisor);
        sub->all = c.entity_ids.empty();
        sub->ids = c.entity_ids;
        std::sort(sub->ids.begin(), sub->ids.end());
        SyncSubscriberTrackers(*sub);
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
              for (const auto& e : entities_) s.ids.push_back(e->id);
            }
            for (uint32_t id : c.entity_ids) s.ids.erase(std::remove(s.ids.begin(), s.ids.end(), id), s.ids.end());
            SyncSubscriberTrackers(s);
          } else {
            subscribers_.erase(it);
          }
          break;
        }
        break;
    }
  }
  applying_.clear();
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
    e.instance->SetFloat(e.speed_param, from + (to - from) * smooth);
  }
  if (e.wave_param >= 0 && (tick + static_cast<int64_t>(e.seed % 1000)) % (7 * rate) == 0) {
    e.instance->Fire(e.wave_param);
  }
}

void Engine::EvaluateOne(void* self_ptr, int index) {
  Engine& self = *static_cast<Engine*>(self_ptr);
  Entity& e = *self.entities_[static_cast<size_t>(index)];
  e.instance->Advance(self.advance_);
  const uint32_t tick = static_cast<uint32_t>(self.tick_);
  e.model = e.placement_matrix * MeshWorld(e.rig->rig->skeleton, e.instance->local_pose());
  protocol::PoseInput in;
  in.tick = tick;
  in.palette = e.instance->palette();
  in.model = e.model;
  in.morph_weights = e.morphs;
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
  bool any = false;
  for (const auto& t : sub.tracks) any = any || t.on;
  if (!any) return;
  Outbox::Slot* slot = sub.outbox->Acquire(frame_bytes_bound_);
  if (slot == nullptr) return;
  const std::span<uint8_t> out(slot->data.data(), frame_bytes_bound_);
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
      protocol::Baselines base;
      uint32_t a = 0, b = 0;
      bool has_b = false;
      if (track.tracker.Newest(a, has_b, b)) {
        base.a = e.quantized.Find(a);
        base.b = has_b && base.a != nullptr ? e.quantized.Find(b) : nullptr;
      }
      const protocol::QuantizedPose* current = e.quantized.Find(tick);
      if (current != nullptr) {
        err = protocol::WriteCompactBlock(e.rig->codec, e.id, *current, base, {},
                                          frame->remaining(), written);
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
      protocol::PoseInput in;
      in.tick = tick;
      in.palette = e.instance->palette();
      in.model = e.model;
      in.morph_weights = e.morphs;
      err = protocol::WriteRawBlock(e.rig->codec, e.id, in, {}, frame->remaining(), written);
    }
    if (err == WireError::kNone && frame->Commit(written)) continue;
    counters_.encode_errors.fetch_add(1, std::memory_order_relaxed);
  }
  if (frame) close();
  if (pos == 0) {
    sub.outbox->Abandon(slot);
    return;
  }
  sub.outbox->Publish(slot, pos);
  counters_.frames_sent.fetch_add(1, std::memory_order_relaxed);
  (sub.encoding == Encoding::kRaw ? counters_.bytes_raw : counters_.bytes_compact)
      .fetch_add(pos, std::memory_order_relaxed);
}

void Engine::RunTick(int64_t tick, int advance) {
  tick_ = tick;
  advance_ = std::max(1, advance);
  ApplyCommands();
  for (auto& e : entities_) {
    if (e->wander) Wander(*e, tick);
  }
  pool_.Run(static_cast<int>(entities_.size()), &Engine::EvaluateOne, this);
  for (auto& sub : subscribers_) Encode(*sub, static_cast<uint32_t>(tick));
  current_tick_.store(static_cast<uint32_t>(tick), std::memory_order_release);
  counters_.ticks.fetch_add(1, std::memory_order_relaxed);
  if (on_frames_ && !subscribers_.empty()) on_frames_();
}

void Engine::Run(const std::atomic<bool>& stop, int64_t duration_ns) {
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
    if (snapshot_sink_ && snapshot_interval_ns_ > 0 && finished >= next_snapshot_ns_) {
      next_snapshot_ns_ = finished + snapshot_interval_ns_;
      snapshot_sink_(Snapshot());
    }
  }
}

EngineSnapshot Engine::Snapshot() const {
  EngineSnapshot snap;
  snap.next_id = next_id_;
  snap.tick = tick_;
  for (const auto& e : entities_) {
    EngineSnapshot::Entity out;
    out.id = e->id;
    out.rig = e->rig->name;
    EntityConfig& c = out.config;
    c.id = e->name;
    c.graph = e->graph_name;
    std::copy(e->placement.translation, e->placement.translation + 3, c.position);
    std::copy(e->placement.rotation, e->placement.rotation + 4, c.rotation);
    c.scale = e->placement.scale;
    c.wander = e->wander;
    c.seed = e->seed;
    for (size_t p = 0; p < e->def->params.size(); ++p) {
      const graph::ParamSignature& sig = e->def->params[p].signature;
      const graph::Value& v = e->instance->param_value(static_cast<int>(p));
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
        case graph::ValueType::kTrigger: continue;
      }
      c.params.push_back(std::move(param));
    }
    snap.entities.push_back(std::move(out));
  }
  return snap;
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
