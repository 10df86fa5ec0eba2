#include "server/daemon/subscriptions.h"

#include <algorithm>
#include <cmath>

#include "protocol/frame_sink.h"
#include "protocol/message_serialize.h"

namespace posecast::daemon {

using protocol::Encoding;
using protocol::SentAs;
using protocol::Transport;

size_t BlockBytesBound(const protocol::RigCodec& rig, Encoding encoding) {
  const size_t joints = static_cast<size_t>(rig.num_joints());
  const size_t morphs = static_cast<size_t>(rig.num_morph_weights);
  // Block header (id, flags, ages, length) 24 bytes at most; raw 48 bytes per joint plus the
  // model; a compact joint takes at most 16 bytes (PROTOCOL.md §7.4 bounds every field), and a
  // raw fallback block must fit too, so compact reserves the raw size for one block in eight.
  const size_t raw = 24 + 48 * (joints + 1) + 4 * morphs;
  const size_t compact = 24 + 16 * (joints + 1) + 4 * morphs;
  return encoding == Encoding::kRaw ? raw : compact + raw / 8;
}

size_t EventsBytesBound() {
  // Per event: tick, sub_tick, entity id, kind, name (u16 length + 64 bytes).
  constexpr size_t kEventWireBytes = 4 + 4 + 4 + 1 + 2 + protocol::kMaxNameBytes;
  return protocol::kMessageHeaderBytes + 2 + kEventQueuePerSubscriber * kEventWireBytes;
}

size_t FrameSlotBytes(Transport transport, size_t block_bytes, size_t blocks, bool with_events) {
  const size_t frames = transport == Transport::kUdp
                            ? protocol::DatagramFrameBytesBound(block_bytes, blocks)
                            : protocol::TcpFrameBytesBound(block_bytes, blocks);
  return frames + (with_events ? EventsBytesBound() : 0);
}

Subscriber::Subscriber(uint64_t session_id) : session_id_(session_id) {
  ack_scratch_.resize(1024);
  event_pool_.resize(kEventQueuePerSubscriber);
  for (protocol::Event& e : event_pool_) e.name.reserve(protocol::kMaxNameBytes);
}

bool Subscriber::Wants(uint32_t id) const {
  return all_ || std::binary_search(ids_.begin(), ids_.end(), id);
}

void Subscriber::Apply(SubscriptionPlan& plan, std::span<const std::shared_ptr<Entity>> entities) {
  const bool new_receiver = plan.frames != frames_ || plan.transport != transport_;
  all_ = plan.all;
  ids_.swap(plan.ids);
  encoding_ = plan.encoding;
  transport_ = plan.transport;
  rate_divisor_ = std::max(1, plan.rate_divisor);
  if (plan.frames != frames_) dropped_seen_ = plan.frames ? plan.frames->dropped() : 0;
  frames_.swap(plan.frames);
  events_outbox_.swap(plan.events);
  // Merge the live entities the set names with the senders we had (both sorted by id).
  std::vector<SubscriberStream>& table = plan.table;
  table.clear();
  size_t old = 0;
  block_bytes_ = 0;
  for (const std::shared_ptr<Entity>& e : entities) {
    if (!Wants(e->id)) continue;
    if (table.size() == table.capacity()) break;  // the plan reserved for every live entity
    while (old < streams_.size() && streams_[old].entity_id < e->id) ++old;
    SubscriberStream s;
    if (old < streams_.size() && streams_[old].entity_id == e->id && !new_receiver) {
      s = streams_[old];
    }
    s.entity_id = e->id;
    s.entity = e.get();
    table.push_back(s);
    block_bytes_ += BlockBytesBound(e->rig->codec, encoding_);
  }
  streams_.swap(table);  // the old table leaves with the plan
}

void Subscriber::Grow(std::vector<SubscriberStream>& bigger) {
  bigger.assign(streams_.begin(), streams_.end());  // within its capacity
  streams_.swap(bigger);
}

void Subscriber::OnEntityAdded(Entity& e) {
  if (!Wants(e.id) || streams_.size() == streams_.capacity()) return;
  const auto at =
      std::lower_bound(streams_.begin(), streams_.end(), e.id,
                       [](const SubscriberStream& s, uint32_t v) { return s.entity_id < v; });
  SubscriberStream s;
  s.entity_id = e.id;
  s.entity = &e;
  streams_.insert(at, s);  // within capacity: no allocation
  block_bytes_ += BlockBytesBound(e.rig->codec, encoding_);
}

void Subscriber::OnEntityRemoved(uint32_t id) {
  const auto at =
      std::lower_bound(streams_.begin(), streams_.end(), id,
                       [](const SubscriberStream& s, uint32_t v) { return s.entity_id < v; });
  if (at != streams_.end() && at->entity_id == id) {
    block_bytes_ -= std::min(block_bytes_, BlockBytesBound(at->entity->rig->codec, encoding_));
    streams_.erase(at);
  }
  const auto in_ids = std::lower_bound(ids_.begin(), ids_.end(), id);
  if (in_ids != ids_.end() && *in_ids == id) ids_.erase(in_ids);
  size_t kept = 0;
  for (size_t k = 0; k < num_events_; ++k) {
    if (event_pool_[k].entity_id != id) std::swap(event_pool_[kept++], event_pool_[k]);
  }
  num_events_ = kept;
}

void Subscriber::QueueEvents(const Entity& e, int64_t tick, SendTally& tally) {
  const graph::GraphInstance& inst = *e.instance;
  // Instance ticks differ from engine ticks after a restore: map by distance from "now".
  const int64_t offset = tick - inst.tick();
  auto queue = [&](int64_t at, float sub_tick, protocol::EventKind kind, const std::string* name) {
    if (name == nullptr) return;
    if (num_events_ == event_pool_.size()) {
      ++tally.events_dropped;
      return;
    }
    protocol::Event& ev = event_pool_[num_events_++];
    ev.tick = static_cast<uint32_t>(at);
    // [0, 1) on the wire.
    ev.sub_tick = sub_tick >= 0.0f ? sub_tick : 0.0f;
    if (!(ev.sub_tick < 1.0f)) ev.sub_tick = std::nextafter(1.0f, 0.0f);
    ev.entity_id = e.id;
    ev.kind = kind;
    ev.name.assign(*name, 0, protocol::kMaxNameBytes);  // capacity reserved: no allocation
  };
  for (const graph::GraphEvent& ev : inst.events()) {
    queue(ev.tick + offset, ev.sub_tick, protocol::EventKind::kMarker, ev.name);
  }
  for (const std::string* name : inst.finished())
    queue(tick, 0.0f, protocol::EventKind::kStateExit, name);
  for (const std::string* name : inst.started())
    queue(tick, 0.0f, protocol::EventKind::kStateEnter, name);
}

void Subscriber::Prepare(int64_t tick) {
  const std::span<protocol::FrameAckEntry> ack_scratch(ack_scratch_);
  SendTally& tally = pending_tally_;
  tally = SendTally{};
  if (frames_) {
    const uint64_t dropped = frames_->dropped();
    tally.frames_dropped = dropped - dropped_seen_;
    dropped_seen_ = dropped;
    // Acknowledgements first: they decide the baselines of this frame. Acks come in frame
    // order (sorted ids), so a cursor finds most of them without searching.
    size_t n = 0;
    while ((n = frames_->DrainAcks(ack_scratch)) > 0) {
      size_t cursor = 0;
      for (size_t k = 0; k < n; ++k) {
        const protocol::FrameAckEntry& a = ack_scratch[k];
        if (cursor >= streams_.size() || streams_[cursor].entity_id != a.entity_id) {
          const auto it = std::lower_bound(
              streams_.begin(), streams_.end(), a.entity_id,
              [](const SubscriberStream& s, uint32_t v) { return s.entity_id < v; });
          cursor = static_cast<size_t>(it - streams_.begin());
          if (it == streams_.end() || it->entity_id != a.entity_id) continue;
        }
        streams_[cursor++].sender.OnAck(a.tick);
      }
      if (n < ack_scratch.size()) break;
    }
  }
  for (const SubscriberStream& s : streams_) {
    const graph::GraphInstance& inst = *s.entity->instance;
    if (!inst.events().empty() || !inst.finished().empty() || !inst.started().empty()) {
      QueueEvents(*s.entity, tick, tally);
    }
  }
  sending_ =
      frames_ != nullptr && !streams_.empty() && tick % static_cast<int64_t>(rate_divisor_) == 0;
  if (!sending_ || encoding_ != Encoding::kCompact) return;
  for (const SubscriberStream& s : streams_) {
    // Idempotent and the same value from every subscriber: a relaxed store is enough (the
    // quantise pass reads it after the pool's join).
    s.entity->compact_wanted.store(tick, std::memory_order_relaxed);
  }
}

size_t Subscriber::WriteEvents(std::span<uint8_t> out, SendTally& tally) {
  protocol::EventsView view;
  view.events = std::span<protocol::Event>(event_pool_.data(), num_events_);
  size_t written = 0;
  const protocol::WireError err = protocol::EncodeMessage(view, out, written);
  if (err != protocol::WireError::kNone) {
    tally.events_dropped += num_events_;
    num_events_ = 0;
    return 0;
  }
  tally.events_sent += num_events_;
  num_events_ = 0;
  return written;
}

void Subscriber::Publish(Outbox& outbox, Outbox::Slot* slot, size_t bytes, int64_t tick_begin_ns) {
  if (bytes == 0) {
    outbox.Abandon(slot);
    return;
  }
  slot->tick_start_ns = tick_begin_ns;
  outbox.Publish(slot, bytes);
}

void Subscriber::Encode(uint32_t tick, int64_t tick_begin_ns, SendTally& tally) {
  tally = pending_tally_;
  if (!sending_) return;  // queued events wait for the next frame (bounded)
  // Graph events always travel on the session's TCP connection: with a TCP stream after the
  // frame in the same slot (one write); with a UDP stream in a slot of the TCP outbox.
  const bool events_in_slot = transport_ == Transport::kTcp;
  const size_t bound = FrameSlotBytes(transport_, block_bytes_, streams_.size(), events_in_slot);
  if (Outbox::Slot* slot = frames_->Acquire(bound)) {
    const std::span<uint8_t> out(slot->data.data(), std::min(bound, slot->data.size()));
    const size_t events_room = events_in_slot ? std::min(out.size(), EventsBytesBound()) : 0;
    const std::span<uint8_t> frame_room = out.first(out.size() - events_room);
    protocol::TcpFrameSink tcp(frame_room, tick);
    protocol::DatagramFrameSink udp(frame_room, tick);
    protocol::FrameSink& sink = transport_ == Transport::kUdp
                                    ? static_cast<protocol::FrameSink&>(udp)
                                    : static_cast<protocol::FrameSink&>(tcp);
    for (SubscriberStream& s : streams_) {
      EntityStream* stream = s.entity->stream.load(std::memory_order_acquire);
      if (stream == nullptr) continue;  // attached by the control side before it is needed
      switch (s.sender.Send(stream->source, encoding_, sink)) {
        case SentAs::kNothing:
          ++tally.encode_errors;
          break;
        case SentAs::kKeyframe:
          ++tally.keyframes;
          break;
        case SentAs::kRawFallback:
          ++tally.raw_fallbacks;
          break;
        case SentAs::kCompact:
        case SentAs::kRaw:
          break;
      }
    }
    size_t bytes = sink.Finish();
    (encoding_ == Encoding::kRaw ? tally.bytes_raw : tally.bytes_compact) += bytes;
    (transport_ == Transport::kUdp ? tally.bytes_udp : tally.bytes_tcp) += bytes;
    if (events_in_slot && num_events_ > 0) bytes += WriteEvents(out.subspan(bytes), tally);
    Publish(*frames_, slot, bytes, tick_begin_ns);
    if (bytes > 0) ++tally.frames;
  }
  if (num_events_ == 0) return;
  if (events_in_slot || events_outbox_ == nullptr) {
    tally.events_dropped += num_events_;  // no slot this tick, or no TCP connection to carry them
    num_events_ = 0;
    return;
  }
  if (Outbox::Slot* slot = events_outbox_->Acquire(EventsBytesBound())) {
    const size_t n = WriteEvents(std::span<uint8_t>(slot->data.data(), EventsBytesBound()), tally);
    Publish(*events_outbox_, slot, n, tick_begin_ns);
  }
}

}  // namespace posecast::daemon
