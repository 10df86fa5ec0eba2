// The tick side of posecastd: entities (one graph instance each), the fixed-tick loop, parallel
// evaluation, per-subscriber encoding into bounded outboxes. Sockets live in server.h; the
// engine only sees commands (from any thread) and outboxes. Everything per tick runs on buffers
// sized when an entity or subscriber is added: a tick does not allocate.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "anim/graph/graph_instance.h"
#include "protocol/messages.h"
#include "protocol/palette_codec.h"
#include "server/daemon/clock.h"
#include "server/daemon/config.h"
#include "server/daemon/log.h"
#include "server/daemon/outbox.h"
#include "server/daemon/pose_history.h"
#include "server/daemon/rig_asset.h"
#include "server/daemon/tick_scheduler.h"
#include "server/daemon/worker_pool.h"

namespace posecast::daemon {

struct GraphEntry {
  std::string name;
  std::string rig;  // rig name
  std::shared_ptr<const graph::GraphDef> def;
};

// Read-only view for the I/O thread (validation, lists, assets, pose queries); replaced as a
// whole whenever rigs or entities change.
struct CatalogEntity {
  uint32_t id = 0;
  std::string name, rig, graph;
  protocol::Placement placement;
  std::shared_ptr<const graph::GraphDef> def;
  std::shared_ptr<const LoadedRig> rig_asset;
  std::shared_ptr<WorldHistory> history;
};
struct Catalog {
  std::vector<std::shared_ptr<const LoadedRig>> rigs;
  std::vector<GraphEntry> graphs;
  std::vector<CatalogEntity> entities;
  const CatalogEntity* FindEntity(uint32_t id) const;
  const LoadedRig* FindRig(std::string_view name) const;
  const LoadedRig* FindRigByHash(const protocol::ContentHash& hash) const;
};

// Converts a wire value to the graph parameter's type. False with *error on a mismatch.
bool ToGraphValue(const graph::ParamSignature& param, const protocol::ParamValue& in,
                  graph::Value* out, std::string* error);

// Work handed to the tick thread; applied at the start of the next tick.
struct Command {
  enum class Kind : uint8_t { kSetParam, kFire, kSubscribe, kUnsubscribe, kSessionClosed };
  Kind kind = Kind::kSetParam;
  uint64_t session_id = 0;
  uint32_t entity_id = 0;
  int param = -1;
  graph::Value value;
  std::shared_ptr<Outbox> outbox;       // kSubscribe
  protocol::Encoding encoding = protocol::Encoding::kCompact;
  int rate_divisor = 1;
  std::vector<uint32_t> entity_ids;     // kSubscribe / kUnsubscribe; empty = all
};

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
  std::atomic<uint64_t> raw_fallbacks{0};   // compact block not representable: sent raw
  std::atomic<uint64_t> keyframes{0};
  std::atomic<uint64_t> encode_errors{0};
  std::atomic<uint64_t> commands{0};
  std::atomic<int64_t> subscriptions{0};    // gauge
  std::atomic<int64_t> entities{0};         // gauge
};

// What persists across restarts (state directory).
struct EngineSnapshot {
  struct Entity {
    uint32_t id = 0;
    EntityConfig config;  // id = name; params = current values
    std::string rig;
  };
  uint32_t next_id = 1;
  int64_t tick = 0;
  std::vector<Entity> entities;
};

class Engine {
 public:
  Engine(Clock& clock, EngineOptions options, LogRing* log);
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  // Setup and reconfiguration (tick thread, or before Run).
  bool AddRig(const RigConfig& rig, std::string* error);
  bool AddGraph(const GraphConfig& graph, std::vector<std::string>* problems);
  // id 0 picks the next free id. Returns the id, or 0 with *error.
  uint32_t CreateEntity(const EntityConfig& config, uint32_t id, std::string* error);
  bool DestroyEntity(uint32_t id);
  uint32_t FindEntityByName(std::string_view name) const;
  // Applies a reloaded config: rigs/graphs added, entities whose ids are gone destroyed, new
  // ones created, live ones kept as they are. Problems are logged; returns false on any.
  bool Reconfigure(const DaemonConfig& config);

  // Runs ticks until stop becomes true or, when duration_ns > 0, that long.
  void Run(const std::atomic<bool>& stop, int64_t duration_ns);
  // One tick (tests): tick index and ticks advanced since the previous one.
  void RunTick(int64_t tick, int advance);

  // Thread safe.
  void Push(Command command);
  std::shared_ptr<const Catalog> catalog() const;
  uint32_t current_tick() const { return current_tick_.load(std::memory_order_acquire); }
  // Nominal start of `tick` on the engine clock.
  int64_t TickStartNs(int64_t tick) const;
  int tick_rate_hz() const { return options_.tick_rate_hz; }
  int64_t period_ns() const { return period_ns_; }
  const EngineCounters& counters() const { return counters_; }
  uint64_t overruns() const { return overruns_.load(std::memory_order_relaxed); }
  uint64_t skipped_ticks() const { return skipped_.load(std::memory_order_relaxed); }
  SampleWindow::Summary TickDurations() const { return durations_.Summarize(); }
  SampleWindow::Summary TickJitter() const { return jitter_.Summarize(); }

  // Called on the tick thread before every tick (reloads, shutdown requests).
  void set_tick_hook(std::function<void()> fn) { tick_hook_ = std::move(fn); }
  // Called on the tick thread after frames were queued (wakes the writers).
  void set_on_frames(std::function<void()> fn) { on_frames_ = std::move(fn); }
  // Called on the tick thread every interval with the state to persist.
  void set_snapshot_sink(int64_t interval_ns, std::function<void(EngineSnapshot)> fn) {
    snapshot_interval_ns_ = interval_ns;
    snapshot_sink_ = std::move(fn);
  }
  EngineSnapshot Snapshot() const;
  void RestoreNextId(uint32_t next_id) {
    if (next_id > next_id_) next_id_ = next_id;
  }

  // Tests: the entity's current palette and model matrix (tick thread only).
  std::span<const glm::mat4> palette(uint32_t id) const;
  glm::mat4 model(uint32_t id) const;

 private:
  struct Entity;
  struct Subscriber;
  void ApplyCommands();
  void Wander(Entity& e, int64_t tick);
  static void EvaluateOne(void* self, int index);
  void Encode(Subscriber& sub, uint32_t tick);
  void SyncSubscriberTrackers(Subscriber& sub);
  void PublishCatalog();
  void Log(const char* format, ...) __attribute__((format(printf, 2, 3)));

  Clock& clock_;
  EngineOptions options_;
  LogRing* log_;
  int64_t period_ns_;
  WorkerPool pool_;
  std::vector<std::shared_ptr<const LoadedRig>> rigs_;
  std::vector<GraphEntry> graphs_;
  std::vector<std::unique_ptr<Entity>> entities_;
  std::vector<std::unique_ptr<Subscriber>> subscribers_;
  uint32_t next_id_ = 1;
  int64_t tick_ = -1;
  int advance_ = 1;
  size_t frame_bytes_bound_ = 64;

  mutable std::mutex command_mutex_;
  std::vector<Command> pending_, applying_;

  mutable std::mutex catalog_mutex_;
  std::shared_ptr<const Catalog> catalog_;

  std::vector<protocol::FrameAckEntry> ack_scratch_;
  std::atomic<uint32_t> current_tick_{0};
  std::atomic<int64_t> start_ns_{0};
  std::atomic<uint64_t> overruns_{0}, skipped_{0};
  SampleWindow durations_{4096}, jitter_{4096};
  EngineCounters counters_;
  std::function<void()> on_frames_;
  std::function<void()> tick_hook_;
  int64_t snapshot_interval_ns_ = 0;
  int64_t next_snapshot_ns_ = 0;
  std::function<void(EngineSnapshot)> snapshot_sink_;
};

}  // namespace posecast::daemon
