#include "server/daemon/engine.h"

#include <algorithm>
#include <array>
#include <cstdarg>

namespace posecast::daemon {

namespace {
RegistryOptions ToRegistryOptions(const EngineOptions& o) {
  RegistryOptions r;
  r.tick_rate_hz = o.tick_rate_hz;
  r.max_entities = o.limits.max_entities;
  r.history_ticks = o.limits.history_ticks;
  return r;
}
}  // namespace

Engine::Engine(Clock& clock, EngineOptions options, LogRing* log)
    : clock_(clock),
      options_(options),
      log_(log),
      period_ns_(1'000'000'000 / std::clamp(options.tick_rate_hz, 1, 1000)),
      pool_(options.workers),
      registry_(ToRegistryOptions(options), commands_, log),
      shadows_(static_cast<size_t>(
          std::clamp(options.limits.max_entities, 1, static_cast<int>(kMaxLiveEntities)))) {
  options_.limits.max_entities =
      std::clamp(options_.limits.max_entities, 1, static_cast<int>(kMaxLiveEntities));
  // Tick-side capacities: structural changes then only move pointers.
  const size_t max_entities = static_cast<size_t>(options_.limits.max_entities);
  const size_t max_subscribers = static_cast<size_t>(std::max(1, options_.limits.max_clients)) + 16;
  entities_.reserve(max_entities);
  subscribers_.reserve(max_subscribers);
  tallies_.resize(max_subscribers);
  retired_.reserve(2 * max_entities + 1024);
}

Engine::~Engine() = default;

CreateResult Engine::Create(const EntityConfig& config, const CreateOptions& options) {
  CollectRetired();
  return registry_.Create(config, options);
}

uint32_t Engine::CreateEntity(const EntityConfig& config, uint32_t id, std::string* error) {
  CreateOptions options;
  options.id = id;
  CreateResult r = Create(config, options);
  if (r.id == 0) *error = std::move(r.error);
  return r.id;
}

bool Engine::DestroyEntity(uint32_t id) {
  CollectRetired();
  return registry_.Destroy(id);
}

void Engine::Push(Command command) {
  CollectRetired();
  switch (command.kind) {
    case Command::Kind::kSubscribe:
    case Command::Kind::kUnsubscribe:
    case Command::Kind::kSessionClosed:
      registry_.Subscription(std::move(command));  // planned against the entity set
      return;
    default:
      commands_.Push(std::move(command));
  }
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

StageDurations Engine::Stages() const {
  return {evaluate_.Summarize(), quantise_.Summarize(), encode_.Summarize()};
}

Entity* Engine::FindLive(uint32_t id) const {
  const auto it =
      std::lower_bound(entities_.begin(), entities_.end(), id,
                       [](const std::shared_ptr<Entity>& x, uint32_t v) { return x->id < v; });
  return it == entities_.end() || (*it)->id != id ? nullptr : it->get();
}

Subscriber* Engine::FindSubscriber(uint64_t session_id) {
  for (auto& s : subscribers_) {
    if (s->session_id() == session_id) return s.get();
  }
  return nullptr;
}

graph::GraphInstance* Engine::mutable_instance(uint32_t id) {
  Entity* e = FindLive(id);
  return e == nullptr ? nullptr : e->instance.get();
}

std::span<float> Engine::mutable_morphs(uint32_t id) {
  Entity* e = FindLive(id);
  return e == nullptr ? std::span<float>() : std::span<float>(e->morphs);
}

void Engine::AddEntityNow(std::shared_ptr<Entity> e) {
  if (FindLive(e->id) != nullptr || entities_.size() == entities_.capacity()) {
    Retire(std::move(e));  // cannot happen through the registry (ids unique, limit checked)
    return;
  }
  const auto at =
      std::lower_bound(entities_.begin(), entities_.end(), e->id,
                       [](const std::shared_ptr<Entity>& x, uint32_t v) { return x->id < v; });
  Entity& added = **entities_.insert(at, std::move(e));
  for (auto& sub : subscribers_) sub->OnEntityAdded(added);
}

void Engine::RemoveEntityNow(uint32_t id) {
  const auto it =
      std::lower_bound(entities_.begin(), entities_.end(), id,
                       [](const std::shared_ptr<Entity>& x, uint32_t v) { return x->id < v; });
  if (it == entities_.end() || (*it)->id != id) return;
  for (auto& sub : subscribers_) sub->OnEntityRemoved(id);
  Retire(std::move(*it));
  entities_.erase(it);
}

void Engine::ApplySubscription(Command& c) {
  auto& slot = subscribers_;
  const auto it = std::find_if(slot.begin(), slot.end(),
                               [&](const auto& s) { return s->session_id() == c.session_id; });
  auto plan = std::static_pointer_cast<SubscriptionPlan>(std::move(c.prepared));
  if (plan == nullptr) {  // the stream ends (Unsubscribe of all, or the session closed)
    if (it != slot.end()) {
      Retire(std::move(*it));
      slot.erase(it);
    }
    return;
  }
  if (it == slot.end()) {
    if (slot.size() == slot.capacity()) {
      Retire(std::move(plan));  // over the client limit: sessions are refused before
      return;
    }
    std::shared_ptr<Subscriber> sub = std::move(plan->subscriber);  // built on the control side
    if (sub == nullptr) {
      Retire(std::move(plan));
      return;
    }
    sub->Apply(*plan, entities_);
    slot.push_back(std::move(sub));
  } else {
    (*it)->Apply(*plan, entities_);
  }
  Retire(std::move(plan));  // with the old stream table in it
}

void Engine::ApplyCommands() {
  for (Command& c : commands_.Take()) {
    counters_.commands.fetch_add(1, std::memory_order_relaxed);
    if (IsEntityInput(c.kind)) {
      Entity* entity = FindLive(c.entity_id);
      if (entity == nullptr) continue;  // destroyed meanwhile
      const bool is_param = c.kind == Command::Kind::kSetParam || c.kind == Command::Kind::kFire;
      if (is_param && (c.param < 0 || c.param >= static_cast<int>(entity->def->params.size())))
        continue;
      if (c.kind == Command::Kind::kSetParam && entity->wander.on &&
          c.param == entity->wander.speed_param) {
        entity->wander.on = false;  // a controller takes over: stop the demo wander
        if (log_ != nullptr) {
          log_->Printf("posecastd: info wander_stopped id=%u reason=controller_set", entity->id);
        }
      }
      ApplyEntityInput(*entity->instance, c);
      if (input_observer_) input_observer_(tick_, c);
      continue;
    }
    switch (c.kind) {
      case Command::Kind::kAddEntity:
        AddEntityNow(std::static_pointer_cast<Entity>(std::move(c.prepared)));
        counters_.entities.store(static_cast<int64_t>(entities_.size()), std::memory_order_relaxed);
        break;
      case Command::Kind::kRemoveEntity:
        RemoveEntityNow(c.entity_id);
        counters_.entities.store(static_cast<int64_t>(entities_.size()), std::memory_order_relaxed);
        break;
      case Command::Kind::kSubscribe:
      case Command::Kind::kUnsubscribe:
      case Command::Kind::kSessionClosed:
        ApplySubscription(c);
        break;
      case Command::Kind::kReserveStreams:
        if (Subscriber* sub = FindSubscriber(c.session_id)) {
          auto table = std::static_pointer_cast<std::vector<SubscriberStream>>(c.prepared);
          if (table != nullptr && table->capacity() > sub->stream_capacity()) sub->Grow(*table);
        }
        Retire(std::move(c.prepared));
        break;
      default:
        break;
    }
  }
  int64_t subs = 0;
  for (const auto& s : subscribers_) subs += static_cast<int64_t>(s->stream_count());
  counters_.subscriptions.store(subs, std::memory_order_relaxed);
}

void Engine::WanderAll(int64_t tick) {
  for (auto& e : entities_) {
    if (!e->wander.on) continue;
    const WanderStep step = WanderAt(e->wander, *e->def, tick, options_.tick_rate_hz);
    if (e->def->root_motion.source != graph::RootMotionDef::Source::kNone) {
      e->instance->SetPlacement(WanderSteer(e->instance->placement(),
                                            static_cast<double>(advance_) / options_.tick_rate_hz));
    }
    if (step.set_speed) {
      e->instance->SetFloat(e->wander.speed_param, step.speed);
      if (input_observer_) {
        Command c;  // on the stack, no allocation: the observer sees what the wander applied
        c.kind = Command::Kind::kSetParam;
        c.entity_id = e->id;
        c.param = e->wander.speed_param;
        c.value.x = step.speed;
        input_observer_(tick_, c);
      }
    }
    if (step.fire_wave) {
      e->instance->Fire(e->wander.wave_param);
      if (input_observer_) {
        Command c;
        c.kind = Command::Kind::kFire;
        c.entity_id = e->id;
        c.param = e->wander.wave_param;
        input_observer_(tick_, c);
      }
    }
  }
}

void Engine::EvaluateOne(void* self_ptr, int index) {
  Engine& self = *static_cast<Engine*>(self_ptr);
  Entity& e = *self.entities_[static_cast<size_t>(index)];
  e.instance->Advance(self.advance_);
  const uint32_t tick = static_cast<uint32_t>(self.tick_);
  // The configured placement, then the root motion the graph has accumulated (the character
  // travels), then the mesh node.
  e.model = e.placement_matrix * anim::ToMatrix(e.instance->placement()) *
            MeshWorld(e.rig->rig->skeleton, e.instance->local_pose());
  e.history->Record(tick, e.model, e.instance->palette());
}

void Engine::PrepareOne(void* self_ptr, int index) {
  Engine& self = *static_cast<Engine*>(self_ptr);
  self.subscribers_[static_cast<size_t>(index)]->Prepare(self.tick_);
}

void Engine::QuantiseBatch(void* self_ptr, int batch) {
  Engine& self = *static_cast<Engine*>(self_ptr);
  const uint32_t tick = static_cast<uint32_t>(self.tick_);
  const size_t begin = static_cast<size_t>(batch) * kQuantiseBatch;
  const size_t end = std::min(self.entities_.size(), begin + kQuantiseBatch);
  std::array<protocol::PoseJob, kQuantiseBatch> jobs;
  std::array<EntityStream*, kQuantiseBatch> streams{};
  const protocol::RigCodec* rig = nullptr;
  size_t pending = 0;
  auto flush = [&] {
    if (pending == 0) return;
    protocol::QuantizePoses(*rig, std::span(jobs).first(pending));
    uint64_t done = 0;
    for (size_t j = 0; j < pending; ++j) done += streams[j]->source.FinishQuantize(jobs[j]) ? 1 : 0;
    if (done != 0) self.counters_.quantised.fetch_add(done, std::memory_order_relaxed);
    pending = 0;
  };
  for (size_t i = begin; i < end; ++i) {
    Entity& e = *self.entities_[i];
    EntityStream* stream = e.stream.load(std::memory_order_acquire);
    if (stream == nullptr) continue;  // nobody ever subscribed
    stream->source.Begin(e.RawInput(tick));
    if (e.compact_wanted.load(std::memory_order_relaxed) != self.tick_) continue;
    // Entities of one rig share a QuantizePoses call; a different rig starts another.
    if (&stream->source.rig() != rig) flush();
    rig = &stream->source.rig();
    if (stream->source.PrepareQuantize(stream->scratch, jobs[pending])) streams[pending++] = stream;
  }
  flush();
}

void Engine::EncodeOne(void* self_ptr, int index) {
  Engine& self = *static_cast<Engine*>(self_ptr);
  const size_t i = static_cast<size_t>(index);
  self.subscribers_[i]->Encode(static_cast<uint32_t>(self.tick_), self.tick_begin_ns_,
                               self.tallies_[i]);
}

void Engine::RunTick(int64_t tick, int advance) {
  tick_ = tick;
  tick_begin_ns_ = clock_.NowNs();
  advance_ = std::max(1, advance);
  ApplyCommands();
  WanderAll(tick);
  if (input_hook_) input_hook_(tick, advance_);
  const int n_entities = static_cast<int>(entities_.size());
  const int n_subscribers = static_cast<int>(subscribers_.size());
  pool_.Run(n_entities, &Engine::EvaluateOne, this);
  const int64_t evaluated = clock_.NowNs();
  evaluate_.Add(evaluated - tick_begin_ns_);
  if (evaluated_hook_) evaluated_hook_(tick, advance_);
  const int64_t streams_begin = clock_.NowNs();
  if (n_subscribers > 0) {
    pool_.Run(n_subscribers, &Engine::PrepareOne, this);
    pool_.Run((n_entities + kQuantiseBatch - 1) / kQuantiseBatch, &Engine::QuantiseBatch, this);
  }
  const int64_t quantised = clock_.NowNs();
  quantise_.Add(quantised - streams_begin);
  if (n_subscribers > 0) pool_.Run(n_subscribers, &Engine::EncodeOne, this);
  encode_.Add(clock_.NowNs() - quantised);
  if (n_subscribers > 0) CountBlockCache();
  SendTally sum;
  for (int i = 0; i < n_subscribers; ++i) {
    const SendTally& t = tallies_[static_cast<size_t>(i)];
    sum.frames += t.frames;
    sum.frames_dropped += t.frames_dropped;
    sum.bytes_raw += t.bytes_raw;
    sum.bytes_compact += t.bytes_compact;
    sum.bytes_tcp += t.bytes_tcp;
    sum.bytes_udp += t.bytes_udp;
    sum.keyframes += t.keyframes;
    sum.raw_fallbacks += t.raw_fallbacks;
    sum.encode_errors += t.encode_errors;
    sum.events_sent += t.events_sent;
    sum.events_dropped += t.events_dropped;
  }
  auto add = [](std::atomic<uint64_t>& counter, uint64_t v) {
    if (v != 0) counter.fetch_add(v, std::memory_order_relaxed);
  };
  add(counters_.frames_sent, sum.frames);
  add(counters_.frames_dropped, sum.frames_dropped);
  add(counters_.bytes_raw, sum.bytes_raw);
  add(counters_.bytes_compact, sum.bytes_compact);
  add(counters_.bytes_tcp, sum.bytes_tcp);
  add(counters_.bytes_udp, sum.bytes_udp);
  add(counters_.keyframes, sum.keyframes);
  add(counters_.raw_fallbacks, sum.raw_fallbacks);
  add(counters_.encode_errors, sum.encode_errors);
  add(counters_.events_sent, sum.events_sent);
  add(counters_.events_dropped, sum.events_dropped);
  current_tick_.store(static_cast<uint32_t>(tick), std::memory_order_release);
  counters_.ticks.fetch_add(1, std::memory_order_relaxed);
  if (on_frames_ && n_subscribers > 0) on_frames_();
}

void Engine::CountBlockCache() {
  uint64_t hits = 0, misses = 0;
  for (const auto& e : entities_) {
    EntityStream* stream = e->stream.load(std::memory_order_acquire);
    if (stream == nullptr) continue;
    const protocol::BlockCache& cache = stream->source.cache();
    hits += cache.hits() - stream->hits_counted;
    misses += cache.misses() - stream->misses_counted;
    stream->hits_counted = cache.hits();
    stream->misses_counted = cache.misses();
  }
  if (hits != 0) counters_.block_cache_hits.fetch_add(hits, std::memory_order_relaxed);
  if (misses != 0) counters_.block_cache_misses.fetch_add(misses, std::memory_order_relaxed);
}

void Engine::StartClock() {
  int64_t unset = 0;
  start_ns_.compare_exchange_strong(unset, clock_.NowNs(), std::memory_order_acq_rel);
}

void Engine::Run(const std::atomic<bool>& stop, int64_t duration_ns) {
  struct NoWaitLogging {
    NoWaitLogging() { LogRing::SetThisThreadNoWait(true); }
    ~NoWaitLogging() { LogRing::SetThisThreadNoWait(false); }
  } no_wait_logging;
  StartClock();
  const int64_t start = start_ns_.load(std::memory_order_acquire);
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

bool Engine::CaptureShadows() {
  const bool captured = shadows_.Capture(
      entities_,
      [](const Entity& e) {
        return ShadowStore::Live{&e.shadow, e.instance.get(), e.wander.on};
      },
      tick_, registry_.next_id());
  if (!captured) counters_.snapshots_skipped.fetch_add(1, std::memory_order_relaxed);
  return captured;
}

EngineSnapshot Engine::Snapshot() {
  ApplyCommands();  // no tick runs: apply what the control side queued (e.g. late creations)
  EngineSnapshot snap;
  snap.next_id = registry_.next_id();
  snap.tick = tick_;
  for (const auto& e : entities_) {
    snap.entities.push_back(SnapshotEntity(*e->shadow, e->wander.on, *e->instance));
  }
  return snap;
}

const graph::GraphInstance* Engine::instance(uint32_t id) const {
  const Entity* e = FindLive(id);
  return e == nullptr ? nullptr : e->instance.get();
}

std::span<const glm::mat4> Engine::palette(uint32_t id) const {
  const Entity* e = FindLive(id);
  return e == nullptr ? std::span<const glm::mat4>{} : e->instance->palette();
}

glm::mat4 Engine::model(uint32_t id) const {
  const Entity* e = FindLive(id);
  return e == nullptr ? glm::mat4(1.0f) : e->model;
}

}  // namespace posecast::daemon
