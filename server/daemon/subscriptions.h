// The stream half of the tick: one Subscriber per session that subscribed, holding a
// StreamSender per subscribed entity (protocol/stream_sender.h). Every tick, each subscriber
// (on the worker pool, subscribers in parallel):
//   Prepare  takes its acknowledgements into its senders, queues its entities' graph events,
//            decides whether it sends this tick (rate divisor) and marks the entities it needs
//            quantised (Entity::compact_wanted);
//   Encode   writes one frame through its transport's FrameSink into an outbox slot, and its
//            queued events as one Events message on its TCP connection.
// Structural changes come prepared from the control side (SubscriptionPlan, stream tables with
// capacity reserved) and only move pointers here: the tick never allocates.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "protocol/messages.h"
#include "protocol/palette_codec.h"
#include "protocol/stream_sender.h"
#include "server/daemon/entity.h"
#include "server/daemon/outbox.h"

namespace posecast::daemon {

inline constexpr size_t kEventQueuePerSubscriber = 128;  // pending events per client (bounded)

struct SubscriberStream {
  uint32_t entity_id = 0;
  Entity* entity = nullptr;
  protocol::StreamSender sender;
};

class Subscriber;

// A session's desired subscription, built whole by the control side: the complete entity set,
// the stream settings, and an empty stream table with room for every entity it will hold.
struct SubscriptionPlan {
  uint64_t session_id = 0;
  bool all = true;
  std::vector<uint32_t> ids;  // sorted, when !all
  protocol::Encoding encoding = protocol::Encoding::kCompact;
  protocol::Transport transport = protocol::Transport::kTcp;
  int rate_divisor = 1;
  std::shared_ptr<Outbox> frames;  // the session's TCP outbox, or its UDP one
  std::shared_ptr<Outbox> events;  // the session's TCP outbox (graph events always go over TCP)
  std::vector<SubscriberStream> table;     // empty; capacity >= the entities it will hold
  std::shared_ptr<Subscriber> subscriber;  // for a session that has none yet
};

// What one subscriber's tick produced, summed into the engine's counters.
struct SendTally {
  uint64_t frames = 0, frames_dropped = 0, bytes_raw = 0, bytes_compact = 0;
  uint64_t keyframes = 0, raw_fallbacks = 0, encode_errors = 0;
  uint64_t events_sent = 0, events_dropped = 0;
  uint64_t bytes_tcp = 0, bytes_udp = 0;
};

class Subscriber {
 public:
  // Control side (allocates its buffers); the tick applies plans to it.
  explicit Subscriber(uint64_t session_id);

  uint64_t session_id() const { return session_id_; }
  protocol::Transport transport() const { return transport_; }
  size_t stream_count() const { return streams_.size(); }
  size_t stream_capacity() const { return streams_.capacity(); }
  const std::shared_ptr<Outbox>& frames_outbox() const { return frames_; }

  // Tick thread. Takes over `plan` (settings, entity set, and its table, which must have room
  // for every live entity the set names); the old table goes back through plan.table to be
  // freed by the control side. Senders of entities in both keep their baselines unless the
  // stream moved to another outbox or transport (a new receiver).
  void Apply(SubscriptionPlan& plan, std::span<const std::shared_ptr<Entity>> entities);
  // Moves the streams into `bigger` (empty, larger capacity); the old table is left in it.
  void Grow(std::vector<SubscriberStream>& bigger);
  // A new live entity: streamed when the set names it and the table has room.
  void OnEntityAdded(Entity& e);
  void OnEntityRemoved(uint32_t id);

  // Per tick (workers; one subscriber on one thread at a time).
  void Prepare(int64_t tick);
  void Encode(uint32_t tick, int64_t tick_begin_ns, SendTally& tally);

 private:
  bool Wants(uint32_t id) const;
  void QueueEvents(const Entity& e, int64_t tick, SendTally& tally);
  size_t WriteEvents(std::span<uint8_t> out, SendTally& tally);
  void Publish(Outbox& outbox, Outbox::Slot* slot, size_t bytes, int64_t tick_begin_ns);

  uint64_t session_id_;
  bool all_ = true;
  std::vector<uint32_t> ids_;
  protocol::Encoding encoding_ = protocol::Encoding::kCompact;
  protocol::Transport transport_ = protocol::Transport::kTcp;
  int rate_divisor_ = 1;
  std::shared_ptr<Outbox> frames_, events_outbox_;  // events_outbox_: the TCP one
  std::vector<SubscriberStream> streams_;           // sorted by entity id
  size_t block_bytes_ = 0;                          // bound of one frame's blocks (streams_)
  uint64_t dropped_seen_ = 0;
  bool sending_ = false;                     // this tick
  std::vector<protocol::Event> event_pool_;  // kEventQueuePerSubscriber, names with capacity
  size_t num_events_ = 0;
  SendTally pending_tally_;  // from Prepare, added in Encode
  std::vector<protocol::FrameAckEntry> ack_scratch_;
};

// Bytes of one entity's block at most for an encoding (what outbox slots reserve).
size_t BlockBytesBound(const protocol::RigCodec& rig, protocol::Encoding encoding);
// Bytes of the Events message of a full event queue.
size_t EventsBytesBound();
// Bytes an outbox slot needs for frames of `blocks` blocks of `block_bytes` in all (plus events
// when they share the slot).
size_t FrameSlotBytes(protocol::Transport transport, size_t block_bytes, size_t blocks,
                      bool with_events);

}  // namespace posecast::daemon
