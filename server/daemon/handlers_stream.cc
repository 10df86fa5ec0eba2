// Streams: Subscribe, Unsubscribe and the acknowledgements of a TCP stream.
#include <algorithm>

#include "server/daemon/session_handlers.h"

namespace posecast::daemon {

using protocol::ErrorCode;
using protocol::MessageType;
using protocol::MessageView;

namespace {

bool Subscribe(const MessageView& view, HandlerContext& ctx) {
  protocol::Subscribe sub;
  if (!ctx.Decode(view, sub)) return false;
  // Whole or not at all: an id that names no entity refuses the request and changes nothing.
  for (uint32_t id : sub.entity_ids) {
    if (ctx.EntityOrReply(sub.request_id, id) == nullptr) return true;
  }
  std::shared_ptr<Outbox> target = ctx.streams.tcp;
  if (sub.transport == protocol::Transport::kUdp) {
    UdpTransport* udp = ctx.services.udp;
    if (udp == nullptr) {
      ctx.ReplyError(sub.request_id, ErrorCode::kUnexpectedMessage,
                     "this daemon has no UDP socket (streams over TCP only)");
      return true;
    }
    if (!ctx.streams.udp) {
      ctx.streams.udp = std::make_shared<Outbox>(ctx.services.limits.send_queue_frames, 4096);
      udp->core().SetOutbox(ctx.session_id, ctx.streams.udp);
    }
    target = ctx.streams.udp;
  }
  Command c;
  c.kind = Command::Kind::kSubscribe;
  c.session_id = ctx.session_id;
  c.outbox = target;
  c.events_outbox = ctx.streams.tcp;  // graph events always go over TCP
  c.transport = sub.transport;
  c.encoding = sub.encoding == 0 ? protocol::Encoding::kRaw : protocol::Encoding::kCompact;
  c.rate_divisor = sub.rate_divisor;
  c.entity_ids = std::move(sub.entity_ids);
  ctx.services.engine.Push(std::move(c));
  ctx.streams.subscribed = true;
  ctx.ReplyOk(sub.request_id);
  return true;
}

bool Unsubscribe(const MessageView& view, HandlerContext& ctx) {
  protocol::Unsubscribe unsub;
  if (!ctx.Decode(view, unsub)) return false;
  // Ids that are not streamed (unknown ones included) are simply not there to remove.
  Command c;
  c.kind = Command::Kind::kUnsubscribe;
  c.session_id = ctx.session_id;
  c.entity_ids = std::move(unsub.entity_ids);
  ctx.services.engine.Push(std::move(c));
  ctx.ReplyOk(unsub.request_id);
  return true;
}

bool Ack(const MessageView& view, HandlerContext& ctx) {
  protocol::FrameAck ack;
  if (!ctx.Decode(view, ack)) return false;
  ctx.streams.tcp->PushAcks(ack.acks);
  return true;
}

}  // namespace

bool HandleStream(const MessageView& view, HandlerContext& ctx) {
  switch (view.type) {
    case MessageType::kSubscribe:
      return Subscribe(view, ctx);
    case MessageType::kUnsubscribe:
      return Unsubscribe(view, ctx);
    case MessageType::kFrameAck:
      return Ack(view, ctx);
    default:
      return true;
  }
}

}  // namespace posecast::daemon
