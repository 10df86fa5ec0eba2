// The tick side of posecastd: the fixed-tick loop and what each tick does, in passes on the
// worker pool (the tick thread works too, so every core evaluates):
//   evaluate  every entity: advance its graph, model matrix, pose history (pose queries);
//   prepare   every subscriber: acknowledgements, events, which entities it needs this tick;
//   quantise  every entity some subscriber streams compact this tick, once (and no other), in
//             batches of neighbouring entities of one rig (QuantizePoses);
//   encode    every subscriber: its frame through the stream sender into its outbox.
// Control (rigs, graphs, entities, subscription plans) lives in the EntityRegistry; the engine
// only applies what arrives in commands, and never allocates on the tick thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "anim/graph/graph_instance.h"
#include "server/daemon/catalog.h"
#include "server/daemon/clock.h"
#include "server/daemon/commands.h"
#include "server/daemon/config.h"
#include "server/daemon/entity.h"
#include "server/daemon/entity_registry.h"
#include "server/daemon/log.h"
#include "server/daemon/outbox.h"
#include "server/daemon/snapshot_shadows.h"
#include "server/daemon/subscriptions.h"
#include "server/daemon/tick_scheduler.h"
#include "server/daemon/worker_pool.h"

namespace posecast::daemon {

struct EngineOptions {
  int tick_rate_hz = 60;
  int workers = 0;  // besides the tick thread
  Limits limits;
};

// Counters exposed as metrics (monotonic unless noted).
struct EngineCounters {
  std::atomic<uint64_t> ticks{0};
  std::atomic<uint64_t> frames_sent{0};
  std::atomic<uint64_t> frames_dropped{0};  // overwritten in outboxes (slow clients)
  std::atomic<uint64_t> bytes_raw{0}, bytes_compact{0};
  std::atomic<uint64_t> bytes_tcp{0}, bytes_udp{0};
  std::atomic<uint64_t> raw_fallbacks{0};  // compact block not representable: sent raw
  std::atomic<uint64_t> keyframes{0};
  std::atomic<uint64_t> encode_errors{0};
  std::atomic<uint64_t> quantised{0};  // poses quantised for the stream
  std::atomic<uint64_t> block_cache_hits{0}, block_cache_misses{0};  // compact blocks shared / coded
  std::atomic<uint64_t> commands{0};
  std::atomic<uint64_t> events_sent{0};
  std::atomic<uint64_t> events_dropped{0};     // a client's event queue was full
  std::atomic<uint64_t> snapshots_skipped{0};  // the writer still held the previous capture
  std::atomic<int64_t> subscriptions{0};       // gauge
  std::atomic<int64_t> entities{0};            // gauge
};

// Wall time of each pass of the recent ticks.
struct StageDurations {
  SampleWindow::Summary evaluate, quantise, encode;
};

class Engine {
 public:
  Engine(Clock& clock, EngineOptions options, LogRing* log);
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  // Control side (any thread but the tick thread): see EntityRegistry.
  bool AddRig(const RigConfig& rig, std::string* error) { return registry_.AddRig(rig, error); }
  bool AddGraph(const GraphConfig& graph, std::vector<std::string>* problems) {
    return registry_.AddGraph(graph, problems);
  }
  CreateResult Create(const EntityConfig& config, const CreateOptions& options);
  // id 0 picks the next free id. Returns the id, or 0 with *error.
  uint32_t CreateEntity(const EntityConfig& config, uint32_t id, std::string* error);
  bool DestroyEntity(uint32_t id);
  uint32_t FindEntityByName(std::string_view name) const {
    return registry_.FindEntityByName(name);
  }
  // Frees entities and subscribers the tick retired (so the tick thread never frees them).
  void CollectRetired();

  // Runs ticks until stop becomes true or, when duration_ns > 0, that long.
  // Fixes tick 0's time (now) unless already fixed. The server calls it before it answers
  // anyone, so a Pong never carries a tick time from before the clock started.
  void StartClock();
  void Run(const std::atomic<bool>& stop, int64_t duration_ns);
  // One tick (tests): tick index and ticks advanced since the previous one.
  void RunTick(int64_t tick, int advance);

  // Thread safe.
  void Push(Command command);
  std::shared_ptr<const Catalog> catalog() const { return registry_.catalog(); }
  uint32_t current_tick() const { return current_tick_.load(std::memory_order_acquire); }
  // Nominal start of `tick` on the engine clock.
  int64_t TickStartNs(int64_t tick) const;
  int tick_rate_hz() const { return options_.tick_rate_hz; }
  int64_t period_ns() const { return period_ns_; }
  int threads() const { return pool_.workers() + 1; }
  const EngineCounters& counters() const { return counters_; }
  uint64_t overruns() const { return overruns_.load(std::memory_order_relaxed); }
  uint64_t skipped_ticks() const { return skipped_.load(std::memory_order_relaxed); }
  SampleWindow::Summary TickDurations() const { return durations_.Summarize(); }
  SampleWindow::Summary TickJitter() const { return jitter_.Summarize(); }
  StageDurations Stages() const;

  // Called on the tick thread before every tick (tests: simulated costs).
  void set_tick_hook(std::function<void()> fn) { tick_hook_ = std::move(fn); }
  // Tick thread, every tick after the commands and the demo wander, before evaluation; and
  // after evaluation (pool joined), before the stream passes. Must not allocate or block.
  void set_input_hook(std::function<void(int64_t tick, int advance)> fn) {
    input_hook_ = std::move(fn);
  }
  void set_evaluated_hook(std::function<void(int64_t tick, int advance)> fn) {
    evaluated_hook_ = std::move(fn);
  }
  // Tick thread: every entity input as applied (commands, and the wander's sets/fires as
  // stack Commands), in application order. Must not allocate or block.
  void set_input_observer(std::function<void(int64_t tick, const Command& applied)> fn) {
    input_observer_ = std::move(fn);
  }
  // Tick thread only (inside the hooks): the live instance, or null.
  graph::GraphInstance* mutable_instance(uint32_t id);
  // Tick thread only (inside the hooks): the entity's morph weights as streamed (empty when the
  // entity is not live or its rig has no morph targets).
  std::span<float> mutable_morphs(uint32_t id);
  // Called on the tick thread after frames were queued (wakes the writers).
  void set_on_frames(std::function<void()> fn) { on_frames_ = std::move(fn); }
  // Every interval the tick copies each entity's state into its preallocated shadow and calls
  // `ready` (must not allocate or block: it wakes the state writer), whose thread then calls
  // CollectSnapshot().
  void set_snapshot_ready(int64_t interval_ns, std::function<void()> ready) {
    snapshot_interval_ns_ = interval_ns;
    snapshot_ready_ = std::move(ready);
  }
  // Copies the live state into the shadows now (tick thread, between ticks). False when the
  // writer still holds the previous capture (nothing copied, nothing blocks).
  bool CaptureShadows();
  // Any thread: the state of the newest capture not collected yet.
  std::optional<EngineSnapshot> CollectSnapshot() { return shadows_.Collect(); }
  // The live state, built directly (allocates): only while no tick runs (before/after Run).
  EngineSnapshot Snapshot();
  void RestoreNextId(uint32_t next_id) { registry_.RestoreNextId(next_id); }

  // Tests: the entity's current palette, model matrix and instance (tick thread only).
  std::span<const glm::mat4> palette(uint32_t id) const;
  glm::mat4 model(uint32_t id) const;
  const graph::GraphInstance* instance(uint32_t id) const;

 private:
  void ApplyCommands();
  void AddEntityNow(std::shared_ptr<Entity> e);
  void RemoveEntityNow(uint32_t id);
  void ApplySubscription(Command& c);
  void Retire(std::shared_ptr<void> object);
  Entity* FindLive(uint32_t id) const;
  Subscriber* FindSubscriber(uint64_t session_id);
  void WanderAll(int64_t tick);
  // Adds what the entities' block caches did this tick to the metrics (after the encode pass).
  void CountBlockCache();
  static void EvaluateOne(void* self, int index);
  static void PrepareOne(void* self, int index);
  static constexpr int kQuantiseBatch = 16;
  static void QuantiseBatch(void* self, int batch);
  static void EncodeOne(void* self, int index);

  Clock& clock_;
  EngineOptions options_;
  LogRing* log_;
  int64_t period_ns_;
  WorkerPool pool_;
  CommandQueue commands_;
  EntityRegistry registry_;

  // Tick side (capacities reserved up front).
  std::vector<std::shared_ptr<Entity>> entities_;  // sorted by id
  std::vector<std::shared_ptr<Subscriber>> subscribers_;
  std::vector<SendTally> tallies_;  // one per subscriber, this tick
  int64_t tick_ = -1;
  int64_t tick_begin_ns_ = 0;
  int advance_ = 1;

  std::mutex retired_mutex_;
  std::vector<std::shared_ptr<void>> retired_;  // freed by CollectRetired (control side)

  ShadowStore shadows_;

  std::atomic<uint32_t> current_tick_{0};
  std::atomic<int64_t> start_ns_{0};
  std::atomic<uint64_t> overruns_{0}, skipped_{0};
  SampleWindow durations_{4096}, jitter_{4096};
  SampleWindow evaluate_{4096}, quantise_{4096}, encode_{4096};
  EngineCounters counters_;
  std::function<void()> on_frames_;
  std::function<void()> tick_hook_;
  std::function<void(int64_t, int)> input_hook_, evaluated_hook_;
  std::function<void(int64_t, const Command&)> input_observer_;
  int64_t snapshot_interval_ns_ = 0;
  int64_t next_snapshot_ns_ = 0;
  std::function<void()> snapshot_ready_;
};

}  // namespace posecast::daemon
