// Rigs, assets and the entity list.
#include <algorithm>

#include "server/daemon/session_handlers.h"

namespace posecast::daemon {

using protocol::ErrorCode;
using protocol::MessageType;
using protocol::MessageView;

namespace {

bool RigCatalogue(const MessageView& view, HandlerContext& ctx) {
  protocol::RigCatalogueRequest req;
  if (!ctx.Decode(view, req)) return false;
  protocol::RigCatalogue out;
  out.request_id = req.request_id;
  for (const auto& r : ctx.catalog.rigs) {
    protocol::RigEntry entry;
    entry.name = r->name;
    entry.content_hash = r->hash;
    entry.asset_bytes = static_cast<uint32_t>(r->bytes.size());
    entry.joint_count = static_cast<uint16_t>(r->codec.num_joints());
    entry.morph_count = static_cast<uint16_t>(r->codec.num_morph_weights);
    out.rigs.push_back(std::move(entry));
  }
  for (const GraphEntry& g : ctx.catalog.graphs) out.graphs.push_back(g.name);
  ctx.Reply(out);
  return true;
}

bool RigInfo(const MessageView& view, HandlerContext& ctx) {
  protocol::RigInfoRequest req;
  if (!ctx.Decode(view, req)) return false;
  const LoadedRig* rig = ctx.catalog.FindRig(req.rig);
  if (rig == nullptr) {
    ctx.ReplyError(req.request_id, ErrorCode::kUnknownRig, "no rig named '" + req.rig + "'");
    return true;
  }
  protocol::RigInfo info;
  info.request_id = req.request_id;
  info.rig = rig->name;
  info.content_hash = rig->hash;
  info.joint_names = rig->joint_names;
  info.codec = rig->codec;
  info.size_h = rig->size_h;
  ctx.Reply(info);
  return true;
}

bool AssetFetch(const MessageView& view, HandlerContext& ctx) {
  protocol::AssetFetch req;
  if (!ctx.Decode(view, req)) return false;
  const LoadedRig* rig = ctx.catalog.FindRigByHash(req.content_hash);
  if (rig == nullptr) {
    ctx.ReplyError(req.request_id, ErrorCode::kUnknownAsset, "no asset with that content hash");
    return true;
  }
  if (req.offset > rig->bytes.size()) {
    ctx.ReplyError(req.request_id, ErrorCode::kBadValue, "offset past the end of the asset");
    return true;
  }
  protocol::AssetChunk chunk;
  chunk.request_id = req.request_id;
  chunk.content_hash = rig->hash;
  chunk.total_bytes = static_cast<uint32_t>(rig->bytes.size());
  chunk.offset = req.offset;
  const size_t n = std::min<size_t>(req.max_bytes, rig->bytes.size() - req.offset);
  chunk.data.assign(rig->bytes.begin() + req.offset,
                    rig->bytes.begin() + req.offset + static_cast<long>(n));
  ctx.Reply(chunk);
  return true;
}

bool EntityList(const MessageView& view, HandlerContext& ctx) {
  protocol::EntityListRequest req;
  if (!ctx.Decode(view, req)) return false;
  protocol::EntityList list;
  list.request_id = req.request_id;
  // Pages in id order from the first id after `after_id`, bounded by count and message size.
  const auto& entities = ctx.catalog.entities;
  auto it = std::upper_bound(entities.begin(), entities.end(), req.after_id,
                             [](uint32_t v, const CatalogEntity& e) { return v < e.id; });
  size_t bytes = protocol::kMessageHeaderBytes + 4 + 2 + 1;
  for (; it != entities.end() && list.entities.size() < protocol::kMaxEntityListPage; ++it) {
    protocol::EntityEntry entry;
    entry.entity_id = it->id;
    entry.name = it->name;
    entry.rig = it->rig;
    entry.graph = it->graph;
    entry.placement = it->placement;
    const size_t entry_bytes = protocol::EntityEntryBytes(entry);
    if (bytes + entry_bytes > protocol::kMaxMessageBytes) break;
    bytes += entry_bytes;
    list.entities.push_back(std::move(entry));
  }
  list.complete = it == entities.end();
  ctx.Reply(list);
  return true;
}

}  // namespace

bool HandleCatalogue(const MessageView& view, HandlerContext& ctx) {
  switch (view.type) {
    case MessageType::kRigCatalogueRequest:
      return RigCatalogue(view, ctx);
    case MessageType::kRigInfoRequest:
      return RigInfo(view, ctx);
    case MessageType::kAssetFetch:
      return AssetFetch(view, ctx);
    case MessageType::kEntityListRequest:
      return EntityList(view, ctx);
    default:
      return true;
  }
}

}  // namespace posecast::daemon
