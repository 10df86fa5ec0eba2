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
#include <optional>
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
  std::string source;  // the graph file's text ("" for the embedded default graph)
};

// Read-only view for the I/O thread (validation, lists, assets, pose queries); replaced as a
// whole whenever rigs or entities change.
struct CatalogEntity {
  uint32_t id = 0;
  std::string name, rig, graph;
  protocol::Placement placement;
  glm::mat4 placement_matrix{1.0f};  // model -> world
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

// The IK target slot a graph declares under `name` (GraphInstance::FindTarget), or -1.
int FindTargetSlot(const graph::GraphDef& def, std::string_view name);

// Work handed to the tick thread; applied at the start of the next tick. Structural changes
// (entities, subscribers) arrive fully built in `prepared` (allocated by the pushing thread), so
// applying one only moves pointers within reserved capacity: the tick thread never allocates.
struct Command {
  enum class Kind : uint8_t {
    kSetParam, kFire, kSubscribe, kUnsubscribe, kSessionClosed,
    kAddEntity, kRemoveEntity,       // pushed by Engine::CreateEntity / DestroyEntity only
    kSetJointOverride, kClearJointOverride, kSetTarget, kClearTarget,
  };
  Kind kind = Kind::kSetParam;
  uint64_t session_id = 0;
  uint32_t entity_id = 0;
  int param = -1;                       // parameter, joint (overrides) or target slot
  graph::Value value;
  // kSetJointOverride (graph::JointOverride fields) / kSetTarget (model-space target).
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};
  glm::vec3 translation{0.0f};
  bool has_translation = false;
  bool model_space = false;
  glm::vec3 target{0.0f};
  float weight = 1.0f;
  std::shared_ptr<Outbox> outbox;       // kSubscribe
  protocol::Encoding encoding = protocol::Encoding::kCompact;
  int rate_divisor = 1;
  protocol::Transport transport = protocol::Transport::kTcp;  // kSubscribe: UDP packs datagrams
  std::vector<uint32_t> entity_ids;     // kSubscribe / kUnsubscribe; empty = all
  std::shared_ptr<void> prepared;       // internal: the built entity or subscriber
};

// Entity creation (control side: any thread, serialised by the engine).
struct CreateOptions {
  uint32_t id = 0;                // 0: the next free id
  std::string_view rig;           // non-empty: the graph must drive this rig
  std::string_view graph_state;   // GraphInstance::Snapshot() bytes to restore, may be empty
};
struct CreateResult {
  uint32_t id = 0;                // 0 on refusal
  protocol::ErrorCode code = protocol::ErrorCode::kInternal;
  std::string error;              // on refusal
  std::string warning;            // e.g. graph state refused: started fresh
  bool graph_state_restored = false;
};

struct EngineOptions {
  int tick_rate_hz = 60;
  int workers = 0;  // besides the tick thread
  Limits limits;
};

inline constexpr size_t kEventQueuePerSubscriber = 128;  // pending events per client (bounded)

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
  std::atomic<uint64_t> events_sent{0};
  std::atomic<uint64_t> events_dropped{0};   // a client's event queue was full
  std::atomic<uint64_t> snapshots_skipped{0};  // the writer still held the previous capture
  std::atomic<int64_t> subscriptions{0};    // gauge
  std::atomic<int64_t> entities{0};         // gauge
};

// What persists across restarts (state directory).
struct EngineSnapshot {
  struct Entity {
    uint32_t id = 0;
    EntityConfig config;  // id = name; params = current values
    std::string rig;
    std::string graph_state;  // GraphInstance::Snapshot() bytes (may be empty)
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

  // Control side: setup and reconfiguration from any thread except the tick thread (the I/O
  // thread, or the main thread before Run), serialised by control_mutex_. Everything that
  // allocates (loading, building instances, catalogs) happens here; the catalog reflects the
  // change at once, the tick applies it at its next start.
  bool AddRig(const RigConfig& rig, std::string* error);
  // A graph name already loaded keeps its graph while the file's text is unchanged; changed text
  // (a reload after an edit) is loaded as the name's newest definition, which every lookup by
  // name (and the catalog) then uses. Entities keep the definition they were created with.
  bool AddGraph(const GraphConfig& graph, std::vector<std::string>* problems);
  CreateResult Create(const EntityConfig& config, const CreateOptions& options);
  // id 0 picks the next free id. Returns the id, or 0 with *error.
  uint32_t CreateEntity(const EntityConfig& config, uint32_t id, std::string* error);
  bool DestroyEntity(uint32_t id);
  uint32_t FindEntityByName(std::string_view name) const;
  // Frees entities and subscribers the tick retired (so the tick thread never frees them).
  void CollectRetired();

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

  // Called on the tick thread before every tick (tests: simulated costs).
  void set_tick_hook(std::function<void()> fn) { tick_hook_ = std::move(fn); }
  // Tick thread, every tick after ApplyCommands and the demo wander, before evaluation; and
  // after evaluation (pool joined), before encoding. Must not allocate or block.
  void set_input_hook(std::function<void(int64_t tick, int advance)> fn) { input_hook_ = std::move(fn); }
  void set_evaluated_hook(std::function<void(int64_t tick, int advance)> fn) { evaluated_hook_ = std::move(fn); }
  // Tick thread: every entity input as applied (commands, and the wander's sets/fires as
  // stack Commands), in application order. Must not allocate or block.
  void set_input_observer(std::function<void(int64_t tick, const Command& applied)> fn) {
    input_observer_ = std::move(fn);
  }
  // Tick thread only (inside the hooks): the live instance, or null.
  graph::GraphInstance* mutable_instance(uint32_t id);
  // Called on the tick thread after frames were queued (wakes the writers).
  void set_on_frames(std::function<void()> fn) { on_frames_ = std::move(fn); }
  // Every interval the tick thread copies each entity's state into its preallocated shadow
  // (plain copies into buffers of the same size: no allocation) and calls `ready`, which must
  // not allocate or block (it wakes the state writer). The writer then calls CollectSnapshot()
  // on its own thread, which builds the EngineSnapshot (strings, graph bytes) from the shadows.
  void set_snapshot_ready(int64_t interval_ns, std::function<void()> ready) {
    snapshot_interval_ns_ = interval_ns;
    snapshot_ready_ = std::move(ready);
  }
  // Copies the live state into the shadows now (tick thread, between ticks). False when the
  // writer still holds the previous capture (nothing copied, nothing blocks).
  bool CaptureShadows();
  // Any thread: the state of the newest capture not collected yet.
  std::optional<EngineSnapshot> CollectSnapshot();
  // The live state, built directly (allocates): only while no tick runs (before/after Run).
  EngineSnapshot Snapshot();
  void RestoreNextId(uint32_t next_id) {
    if (next_id > next_id_) next_id_ = next_id;
  }

  // Tests: the entity's current palette, model matrix and instance (tick thread only).
  std::span<const glm::mat4> palette(uint32_t id) const;
  glm::mat4 model(uint32_t id) const;
  const graph::GraphInstance* instance(uint32_t id) const;

 private:
  struct Entity;
  struct Subscriber;
  struct Shadow;
  struct PendingEvent;
  void ApplyCommands();
  void AddEntityNow(std::shared_ptr<Entity> e);
  void RemoveEntityNow(uint32_t id);
  void Retire(std::shared_ptr<void> object);
  void QueueEvents();
  size_t WriteEvents(Subscriber& sub, std::span<uint8_t> out);
  Entity* FindLive(uint32_t id);
  void ApplyTargetCommand(Entity& e, const Command& c);
  std::shared_ptr<Subscriber> PrepareSubscriber(Command& c);
  void Wander(Entity& e, int64_t tick);
  static void EvaluateOne(void* self, int index);
  void Encode(Subscriber& sub, uint32_t tick);
  size_t EncodeUdp(Subscriber& sub, uint32_t tick, std::span<uint8_t> out);  // udp_frames.h
  // Publishes `bytes` of the slot (abandons it when empty) and counts the frame.
  void PublishFrame(Subscriber& sub, Outbox::Slot* slot, size_t bytes);
  void SyncSubscriberTrackers(Subscriber& sub);
  void PublishCatalogLocked(std::vector<CatalogEntity> entities);
  // Grows every subscriber's frame slots to the bound of `entities` before the tick needs it.
  void ReserveOutboxesLocked(const std::vector<CatalogEntity>& entities);
  void Log(const char* format, ...) __attribute__((format(printf, 2, 3)));

  Clock& clock_;
  EngineOptions options_;
  LogRing* log_;
  int64_t period_ns_;
  WorkerPool pool_;
  // Control side (control_mutex_).
  mutable std::mutex control_mutex_;
  std::vector<std::shared_ptr<const LoadedRig>> rigs_;
  std::vector<GraphEntry> graphs_;  // never shrinks: event names point into these graphs
  uint32_t next_id_ = 1;
  std::vector<std::weak_ptr<Outbox>> outboxes_;  // of subscribe commands, for ReserveOutboxesLocked
  // Tick side (capacities reserved up front).
  std::vector<std::shared_ptr<Entity>> entities_;
  std::vector<std::shared_ptr<Subscriber>> subscribers_;
  int64_t tick_ = -1;
  int64_t tick_begin_ns_ = 0;
  int advance_ = 1;
  size_t frame_bytes_bound_ = 64;

  mutable std::mutex command_mutex_;
  std::vector<Command> pending_, applying_;

  mutable std::mutex catalog_mutex_;
  std::shared_ptr<const Catalog> catalog_;

  std::mutex retired_mutex_;
  std::vector<std::shared_ptr<void>> retired_;  // freed by CollectRetired (control side)

  // State capture: the tick copies into shadows under try_lock; CollectSnapshot reads them.
  std::mutex shadow_mutex_;
  std::vector<std::shared_ptr<Shadow>> shadow_list_;
  bool shadow_ready_ = false;
  uint32_t shadow_next_id_ = 1;
  int64_t shadow_tick_ = 0;
  std::atomic<uint32_t> next_id_published_{1};
  std::string event_name_;  // scratch, capacity reserved

  std::vector<protocol::FrameAckEntry> ack_scratch_;
  std::atomic<uint32_t> current_tick_{0};
  std::atomic<int64_t> start_ns_{0};
  std::atomic<uint64_t> overruns_{0}, skipped_{0};
  SampleWindow durations_{4096}, jitter_{4096};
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
