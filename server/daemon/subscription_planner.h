// The control side of subscriptions: what every session asked for (its whole entity set), kept
// so that each Subscribe / Unsubscribe becomes one complete plan for the tick, and so that an
// entity created later finds room in every "all" subscriber's stream table and bytes in its
// outbox slots before the tick adds it. Everything here allocates; the tick only applies.
// Not thread safe: the entity registry calls it under its control lock.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <unordered_map>
#include <vector>

#include "server/daemon/catalog.h"
#include "server/daemon/commands.h"
#include "server/daemon/subscriptions.h"

namespace posecast::daemon {

// The registry's entities (sorted by id) and rigs, as the planner reads them.
struct PlannerView {
  std::span<const CatalogEntity> entities;
  std::span<const std::shared_ptr<const LoadedRig>> rigs;
};

class SubscriptionPlanner {
 public:
  // A Subscribe (adds entity_ids, or every entity when empty) or Unsubscribe (removes them, or
  // ends the stream when empty) from `c.session_id`, against the live entities of `catalog`.
  // Fills c.prepared with the plan (or leaves it empty when the stream ends) and returns the
  // ids of the entities the plan streams, which need their stream state attached.
  std::vector<uint32_t> Plan(Command& c, PlannerView view);
  void SessionClosed(uint64_t session_id) { sessions_.erase(session_id); }

  // Before entity `id` joins (catalog: the entities it will join): commands that give every
  // "all" subscriber room for it, to push ahead of the entity. True when somebody streams it.
  bool EntityComing(uint32_t id, PlannerView view, std::vector<Command>* reserve);
  void EntityGone(uint32_t id);

 private:
  struct Session {
    bool all = false;
    std::vector<uint32_t> ids;  // sorted, when !all
    protocol::Encoding encoding = protocol::Encoding::kCompact;
    protocol::Transport transport = protocol::Transport::kTcp;
    int rate_divisor = 1;
    std::weak_ptr<Outbox> frames, events;
    size_t capacity = 0;  // of the stream table the tick holds
  };
  // Reserves outbox bytes for a stream of `entities` (the catalog's view of them).
  static void ReserveOutboxes(const Session& s, PlannerView view, size_t extra_blocks);

  std::unordered_map<uint64_t, Session> sessions_;
};

}  // namespace posecast::daemon
