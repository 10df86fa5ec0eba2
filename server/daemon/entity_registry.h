// The control side of posecastd's entities: rigs and graphs loaded, entities created and
// destroyed (built whole here, then handed to the tick as commands), the catalogue the I/O
// thread reads, and subscriptions planned against it. Any thread but the tick thread; calls are
// serialised by one control lock, which is also what keeps the catalogue and the command queue
// in the same order.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "server/daemon/catalog.h"
#include "server/daemon/commands.h"
#include "server/daemon/config.h"
#include "server/daemon/entity.h"
#include "server/daemon/log.h"
#include "server/daemon/subscription_planner.h"

namespace posecast::daemon {

// Entity creation options.
struct CreateOptions {
  uint32_t id = 0;               // 0: the next free id
  std::string_view rig;          // non-empty: the graph must drive this rig
  std::string_view graph_state;  // GraphInstance::Snapshot() bytes to restore, may be empty
};
struct CreateResult {
  uint32_t id = 0;  // 0 on refusal
  protocol::ErrorCode code = protocol::ErrorCode::kInternal;
  std::string error;    // on refusal
  std::string warning;  // e.g. graph state refused: started fresh
  bool graph_state_restored = false;
};

// The most live entities a daemon may be configured for ([limits] max_entities).
inline constexpr size_t kMaxLiveEntities = 65536;

struct RegistryOptions {
  int tick_rate_hz = 60;
  int max_entities = 1024;
  int history_ticks = 120;
};

class EntityRegistry {
 public:
  EntityRegistry(RegistryOptions options, CommandQueue& commands, LogRing* log);

  bool AddRig(const RigConfig& rig, std::string* error);
  // A graph name already loaded keeps its graph while the file's text is unchanged; changed text
  // (a reload after an edit) is loaded as the name's newest definition, which every lookup by
  // name (and the catalogue) then uses. Entities keep the definition they were created with.
  bool AddGraph(const GraphConfig& graph, std::vector<std::string>* problems);
  CreateResult Create(const EntityConfig& config, const CreateOptions& options);
  bool Destroy(uint32_t id);
  uint32_t FindEntityByName(std::string_view name) const;

  // A Subscribe, Unsubscribe or SessionClosed command: planned against the catalogue and
  // queued for the tick in the same step.
  void Subscription(Command command);

  std::shared_ptr<const Catalog> catalog() const;
  uint32_t next_id() const { return next_id_published_.load(std::memory_order_relaxed); }
  void RestoreNextId(uint32_t next_id);

 private:
  void PublishLocked() const;
  // Gives `id` its stream state if it has none (the tick reads it from then on).
  void AttachStreamLocked(uint32_t id);
  void Log(const char* format, ...) __attribute__((format(printf, 2, 3)));

  RegistryOptions options_;
  CommandQueue& commands_;
  LogRing* log_;
  mutable std::mutex mutex_;  // the control lock
  std::vector<std::shared_ptr<const LoadedRig>> rigs_;
  std::vector<GraphEntry> graphs_;  // never shrinks: event names point into these graphs
  uint32_t next_id_ = 1;
  std::atomic<uint32_t> next_id_published_{1};
  std::vector<CatalogEntity> entities_;  // sorted by id
  std::unordered_map<std::string, uint32_t> names_;
  // The entities as built here (the tick holds them too), for attaching stream state.
  std::unordered_map<uint32_t, std::weak_ptr<Entity>> live_;
  SubscriptionPlanner planner_;
  mutable std::shared_ptr<const Catalog> catalog_;
  mutable bool dirty_ = false;  // entities_, rigs_ or graphs_ changed since catalog_
};

}  // namespace posecast::daemon
