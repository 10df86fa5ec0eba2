#include "server/daemon/subscription_planner.h"

#include <algorithm>

namespace posecast::daemon {

namespace {

// Stream tables of "all" subscribers grow ahead of the entity set by this factor, so creating
// entities one by one costs a reserve command only now and then.
constexpr size_t kGrowth = 2;
constexpr size_t kMinCapacity = 16;

bool Streams(bool all, const std::vector<uint32_t>& ids, uint32_t id) {
  return all || std::binary_search(ids.begin(), ids.end(), id);
}

}  // namespace

void SubscriptionPlanner::ReserveOutboxes(const Session& s, PlannerView view, size_t extra_blocks) {
  size_t bytes = 0, blocks = extra_blocks;
  for (const CatalogEntity& e : view.entities) {
    if (!Streams(s.all, s.ids, e.id) || !e.rig_asset) continue;
    bytes += BlockBytesBound(e.rig_asset->codec, s.encoding);
    ++blocks;
  }
  // A new entity may be the largest rig served: leave room for one more of any.
  size_t largest = 0;
  for (const auto& r : view.rigs)
    largest = std::max(largest, BlockBytesBound(r->codec, s.encoding));
  bytes += extra_blocks * largest;
  const bool events_in_slot = s.transport == protocol::Transport::kTcp;
  if (const std::shared_ptr<Outbox> frames = s.frames.lock()) {
    frames->Reserve(FrameSlotBytes(s.transport, bytes, blocks, events_in_slot));
  }
  if (!events_in_slot) {
    if (const std::shared_ptr<Outbox> events = s.events.lock()) events->Reserve(EventsBytesBound());
  }
}

std::vector<uint32_t> SubscriptionPlanner::Plan(Command& c, PlannerView view) {
  std::vector<uint32_t> streamed;
  const bool subscribe = c.kind == Command::Kind::kSubscribe;
  auto it = sessions_.find(c.session_id);
  if (!subscribe) {
    if (it == sessions_.end()) return streamed;  // nothing to stop
    if (c.entity_ids.empty()) {
      sessions_.erase(it);  // the tick drops the subscriber
      return streamed;
    }
  }
  const bool fresh = it == sessions_.end();
  Session& s = fresh ? sessions_[c.session_id] : it->second;
  std::sort(c.entity_ids.begin(), c.entity_ids.end());
  c.entity_ids.erase(std::unique(c.entity_ids.begin(), c.entity_ids.end()), c.entity_ids.end());
  if (subscribe) {
    if (c.entity_ids.empty()) {
      s.all = true;
      s.ids.clear();
    } else if (!s.all) {
      std::vector<uint32_t> merged;
      std::set_union(s.ids.begin(), s.ids.end(), c.entity_ids.begin(), c.entity_ids.end(),
                     std::back_inserter(merged));
      s.ids = std::move(merged);
    }
    s.encoding = c.encoding;
    s.transport = c.transport;
    s.rate_divisor = std::max(1, c.rate_divisor);
    s.frames = c.outbox;
    s.events = c.events_outbox ? c.events_outbox
                               : (c.transport == protocol::Transport::kTcp ? c.outbox : nullptr);
  } else {
    if (s.all) {  // every live entity but these
      s.all = false;
      s.ids.clear();
      for (const CatalogEntity& e : view.entities) s.ids.push_back(e.id);
    }
    std::vector<uint32_t> kept;
    std::set_difference(s.ids.begin(), s.ids.end(), c.entity_ids.begin(), c.entity_ids.end(),
                        std::back_inserter(kept));
    s.ids = std::move(kept);
  }
  auto plan = std::make_shared<SubscriptionPlan>();
  plan->session_id = c.session_id;
  if (fresh) plan->subscriber = std::make_shared<Subscriber>(c.session_id);
  plan->all = s.all;
  plan->ids = s.ids;
  plan->encoding = s.encoding;
  plan->transport = s.transport;
  plan->rate_divisor = s.rate_divisor;
  plan->frames = s.frames.lock();
  plan->events = s.events.lock();
  for (const CatalogEntity& e : view.entities) {
    if (Streams(s.all, s.ids, e.id)) streamed.push_back(e.id);
  }
  // Explicit sets only lose entities (ids are never reused); "all" grows with the entity set.
  s.capacity = s.all ? std::max(kMinCapacity, kGrowth * streamed.size()) : s.ids.size();
  plan->table.reserve(s.capacity);
  plan->ids.reserve(plan->ids.size());
  ReserveOutboxes(s, view, s.all ? s.capacity - streamed.size() : 0);
  c.prepared = std::move(plan);
  return streamed;
}

bool SubscriptionPlanner::EntityComing(uint32_t id, PlannerView view,
                                       std::vector<Command>* reserve) {
  bool streamed = false;
  for (auto& [session_id, s] : sessions_) {
    if (!Streams(s.all, s.ids, id)) continue;
    streamed = true;
    if (!s.all) continue;  // an explicit set never gains an entity created after it
    const size_t live = view.entities.size();  // including the new one
    if (live > s.capacity) {
      s.capacity = std::max(kMinCapacity, kGrowth * live);
      Command c;
      c.kind = Command::Kind::kReserveStreams;
      c.session_id = session_id;
      auto table = std::make_shared<std::vector<SubscriberStream>>();
      table->reserve(s.capacity);
      c.prepared = std::move(table);
      reserve->push_back(std::move(c));
    }
    ReserveOutboxes(s, view, 1);
  }
  return streamed;
}

void SubscriptionPlanner::EntityGone(uint32_t id) {
  for (auto& [session_id, s] : sessions_) {
    const auto at = std::lower_bound(s.ids.begin(), s.ids.end(), id);
    if (at != s.ids.end() && *at == id) s.ids.erase(at);
  }
}

}  // namespace posecast::daemon
