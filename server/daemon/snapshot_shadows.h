// What persists across restarts (the state directory), and how the tick captures it without
// allocating: every entity owns a preallocated shadow instance; at an interval the tick copies
// each live instance into its shadow (same graph, same buffer sizes: plain copies) under a
// try-lock, and the state writer's thread builds the EngineSnapshot (strings, graph bytes) from
// the shadows on its own time.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "anim/graph/graph_instance.h"
#include "protocol/messages.h"
#include "server/daemon/config.h"

namespace posecast::daemon {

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

// Identity and the captured state of one entity. The metadata is fixed at creation; `instance`
// and `wander` are overwritten by ShadowStore::Capture (tick thread) and read by Collect (writer
// thread), both under the store's mutex.
struct Shadow {
  uint32_t id = 0;
  std::string name, graph_name, rig_name;
  protocol::Placement placement;
  uint64_t seed = 1;
  bool wander = false;
  std::unique_ptr<graph::GraphInstance> instance;
};

// The persisted form of one entity (parameters by name, the whole graph state).
EngineSnapshot::Entity SnapshotEntity(const Shadow& identity, bool wander,
                                      const graph::GraphInstance& instance);

class ShadowStore {
 public:
  explicit ShadowStore(size_t max_entities) { list_.reserve(max_entities); }
  // Tick thread, between ticks: copies the live state of every (shadow, instance, wander)
  // into the shadows. False when the writer holds the store or has not collected the previous
  // capture (nothing copied, nothing waits).
  struct Live {
    const std::shared_ptr<Shadow>* shadow;
    const graph::GraphInstance* instance;
    bool wander;
  };
  template <class Entities, class ToLive>
  bool Capture(const Entities& entities, ToLive&& to_live, int64_t tick, uint32_t next_id);
  // Any thread: the newest capture not collected yet.
  std::optional<EngineSnapshot> Collect();

 private:
  std::mutex mutex_;
  std::vector<std::shared_ptr<Shadow>> list_;
  bool ready_ = false;
  uint32_t next_id_ = 1;
  int64_t tick_ = 0;
};

template <class Entities, class ToLive>
bool ShadowStore::Capture(const Entities& entities, ToLive&& to_live, int64_t tick,
                          uint32_t next_id) {
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  // The writer is reading, or has not collected the previous capture: skip this interval
  // rather than wait (and rather than drop shadow references here, which could free).
  if (!lock.owns_lock() || ready_) return false;
  list_.clear();  // already empty: Collect clears it
  for (const auto& e : entities) {
    const Live live = to_live(*e);
    Shadow& shadow = **live.shadow;
    *shadow.instance = *live.instance;  // same graph, same buffer sizes: no allocation
    shadow.wander = live.wander;
    list_.push_back(*live.shadow);
  }
  tick_ = tick;
  next_id_ = next_id;
  ready_ = true;
  return true;
}

}  // namespace posecast::daemon
