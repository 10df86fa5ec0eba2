// The answers to a session's requests after Hello, one file per message family:
//   handlers_catalogue.cc  RigCatalogueRequest, RigInfoRequest, AssetFetch, EntityListRequest
//   handlers_control.cc    SetParameter, FireTrigger, EntityCreate/Destroy, SetJointOverride,
//                          SetIkTarget (controllers only)
//   handlers_stream.cc     Subscribe, Unsubscribe, FrameAck
//   handlers_query.cc      Ping, PoseQuery, StatsRequest, HitQuery
// Each decodes its message whole (or fails the session as malformed), checks it against the
// catalogue, and answers through the Peer. They return false when the session ended.
#pragma once

#include <cstdint>
#include <string>

#include "protocol/message_serialize.h"
#include "protocol/messages.h"
#include "server/daemon/catalog.h"
#include "server/daemon/session.h"

namespace posecast::daemon {

struct HandlerContext {
  SessionServices& services;
  Peer& peer;
  const Catalog& catalog;
  uint64_t session_id = 0;
  bool controller = false;
  SessionStreams& streams;

  template <class M>
  void Reply(const M& message) {
    protocol::WireError error = protocol::WireError::kNone;
    std::vector<uint8_t> bytes = protocol::EncodeMessage(message, &error);
    if (error != protocol::WireError::kNone) {
      services.log.Printf("posecastd: error encode_failed session=%llu type=%s error=%s",
                          static_cast<unsigned long long>(session_id), protocol::ToString(M::kType),
                          protocol::ToString(error));
      return;
    }
    peer.Send(std::move(bytes));
  }
  void ReplyError(uint32_t request_id, protocol::ErrorCode code, const std::string& text);
  void ReplyOk(uint32_t request_id);
  // Counts a control request; a viewer is answered not_authorized ("viewers cannot `what`").
  bool MayControl(uint32_t request_id, const char* what);
  // The entity a request names, or null after answering unknown_entity.
  const CatalogEntity* EntityOrReply(uint32_t request_id, uint32_t entity_id);
  // Decodes `view` into `out`; on failure counts it and fails the session (then false).
  template <class M>
  bool Decode(const protocol::MessageView& view, M& out) {
    if (protocol::DecodeMessage(view, out) == protocol::WireError::kNone) return true;
    Malformed(view.type);
    return false;
  }
  void Malformed(protocol::MessageType type);
};

bool HandleCatalogue(const protocol::MessageView& view, HandlerContext& ctx);
bool HandleControl(const protocol::MessageView& view, HandlerContext& ctx);
bool HandleStream(const protocol::MessageView& view, HandlerContext& ctx);
bool HandleQuery(const protocol::MessageView& view, HandlerContext& ctx);

}  // namespace posecast::daemon
