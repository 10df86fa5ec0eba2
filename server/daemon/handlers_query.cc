// Time sync, pose queries and statistics.
#include <algorithm>

#include "server/daemon/session_handlers.h"

namespace posecast::daemon {

using protocol::ErrorCode;
using protocol::MessageType;
using protocol::MessageView;

namespace {

bool Ping(const MessageView& view, HandlerContext& ctx) {
  protocol::Ping ping;
  if (!ctx.Decode(view, ping)) return false;
  const Engine& engine = ctx.services.engine;
  protocol::Pong pong;
  pong.ping_id = ping.ping_id;
  pong.client_time_ns = ping.client_time_ns;
  pong.server_time_ns = static_cast<uint64_t>(ctx.services.clock.NowNs());
  pong.server_tick = engine.current_tick();
  pong.tick_start_ns = static_cast<uint64_t>(engine.TickStartNs(pong.server_tick));
  ctx.Reply(pong);
  return true;
}

bool Pose(const MessageView& view, HandlerContext& ctx) {
  protocol::PoseQuery q;
  if (!ctx.Decode(view, q)) return false;
  const CatalogEntity* e = ctx.EntityOrReply(q.request_id, q.entity_id);
  if (e == nullptr) return true;
  protocol::PoseAnswer answer;
  answer.request_id = q.request_id;
  answer.entity_id = q.entity_id;
  answer.tick = q.tick;
  if (!e->history->Find(q.tick, answer.joint_world)) {
    uint32_t oldest = 0, newest = 0;
    const bool any = e->history->Range(&oldest, &newest);
    ctx.ReplyError(q.request_id, ErrorCode::kTickUnavailable,
                   any ? "tick " + std::to_string(q.tick) + " not held; history holds " +
                             std::to_string(oldest) + ".." + std::to_string(newest)
                       : "no pose recorded yet");
    return true;
  }
  ctx.Reply(answer);
  return true;
}

bool Stats(const MessageView& view, HandlerContext& ctx) {
  protocol::StatsRequest req;
  if (!ctx.Decode(view, req)) return false;
  const Engine& engine = ctx.services.engine;
  const SampleWindow::Summary d = engine.TickDurations();
  protocol::Stats s;
  s.request_id = req.request_id;
  s.server_tick = engine.current_tick();
  s.tick_rate_hz = static_cast<uint16_t>(engine.tick_rate_hz());
  s.clients = static_cast<uint32_t>(ctx.services.session_count());
  s.entities = static_cast<uint32_t>(ctx.catalog.entities.size());
  s.subscriptions =
      static_cast<uint32_t>(std::max<int64_t>(0, engine.counters().subscriptions.load()));
  s.tick_p50_us = static_cast<float>(d.p50_us);
  s.tick_p99_us = static_cast<float>(d.p99_us);
  s.overruns = engine.overruns();
  s.frames_sent = engine.counters().frames_sent.load();
  s.frames_dropped = engine.counters().frames_dropped.load();
  s.decode_errors = ctx.services.counters.decode_errors.load();
  s.bytes_sent_raw = engine.counters().bytes_raw.load();
  s.bytes_sent_compact = engine.counters().bytes_compact.load();
  ctx.Reply(s);
  return true;
}

}  // namespace

bool HandleQuery(const MessageView& view, HandlerContext& ctx) {
  switch (view.type) {
    case MessageType::kPing:
      return Ping(view, ctx);
    case MessageType::kPoseQuery:
      return Pose(view, ctx);
    case MessageType::kStatsRequest:
      return Stats(view, ctx);
    default:
      return true;
  }
}

}  // namespace posecast::daemon
