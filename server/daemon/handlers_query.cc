// Time sync, pose queries and statistics.
#include <algorithm>
#include <span>
#include <vector>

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
  uint32_t oldest = 0, newest = 0;
  const bool any = e->history->Range(&oldest, &newest);
  answer.tick = q.tick == protocol::kNewestTick && any ? newest : q.tick;
  if (!e->history->Find(answer.tick, answer.joint_world, &answer.model)) {
    ctx.ReplyError(q.request_id, ErrorCode::kTickUnavailable,
                   any ? "tick " + std::to_string(answer.tick) + " not held; history holds " +
                             std::to_string(oldest) + ".." + std::to_string(newest)
                       : "no pose recorded yet");
    return true;
  }
  ctx.Reply(answer);
  return true;
}

// The window a hit query is answered from: the history of the first entity it may hit that
// holds any (every entity records every tick, so they agree but for ones created since).
const WorldHistory* HitWindow(const HandlerContext& ctx, std::span<const uint32_t> only,
                              uint32_t* oldest, uint32_t* newest) {
  if (!only.empty()) {
    for (uint32_t id : only) {
      const CatalogEntity* e = ctx.catalog.FindEntity(id);
      if (e != nullptr && e->history->Range(oldest, newest)) return e->history.get();
    }
    return nullptr;
  }
  for (const CatalogEntity& e : ctx.catalog.entities) {
    if (e.history->Range(oldest, newest)) return e.history.get();
  }
  return nullptr;
}

bool Hit(const MessageView& view, HandlerContext& ctx) {
  protocol::HitQuery q;
  if (!ctx.Decode(view, q)) return false;
  std::vector<uint32_t> only = q.entity_ids;
  std::sort(only.begin(), only.end());
  only.erase(std::unique(only.begin(), only.end()), only.end());
  for (uint32_t id : only) {
    if (ctx.EntityOrReply(q.request_id, id) == nullptr) return true;
  }
  uint32_t oldest = 0, newest = 0;
  const WorldHistory* window = HitWindow(ctx, only, &oldest, &newest);
  const bool any = window != nullptr;
  protocol::HitAnswer answer;
  answer.request_id = q.request_id;
  answer.tick = q.tick == protocol::kNewestTick && any ? newest : q.tick;
  if (!any || newest - answer.tick > newest - oldest ||
      newest - answer.tick >= static_cast<uint32_t>(window->capacity())) {
    ctx.ReplyError(q.request_id, ErrorCode::kTickUnavailable,
                   any ? "tick " + std::to_string(answer.tick) + " not held; history holds " +
                             std::to_string(oldest) + ".." + std::to_string(newest)
                       : "no pose recorded yet");
    return true;
  }
  const Catalog& catalog = ctx.catalog;
  const std::shared_ptr<const PosedScene> scene = catalog.hit_scenes->At(answer.tick, [&] {
    std::vector<HitTarget> targets;
    targets.reserve(catalog.entities.size());
    for (const CatalogEntity& e : catalog.entities) {
      if (e.rig_asset != nullptr) targets.push_back({e.id, e.history.get(), e.rig_asset->capsules});
    }
    return targets;
  });
  HitRay ray;
  ray.origin = glm::vec3(q.origin[0], q.origin[1], q.origin[2]);
  ray.direction = glm::normalize(glm::vec3(q.direction[0], q.direction[1], q.direction[2]));
  ray.max_distance = q.max_distance;
  const HitResult hit = scene->Cast(ray, only);
  if (hit.hit) {
    answer.hit = true;
    answer.entity_id = hit.entity_id;
    answer.joint = static_cast<uint16_t>(hit.joint);
    answer.distance = hit.distance;
    answer.point = {hit.point.x, hit.point.y, hit.point.z};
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
    case MessageType::kHitQuery:
      return Hit(view, ctx);
    default:
      return true;
  }
}

}  // namespace posecast::daemon
