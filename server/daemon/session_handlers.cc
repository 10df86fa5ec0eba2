#include "server/daemon/session_handlers.h"

namespace posecast::daemon {

using protocol::ErrorCode;
using protocol::MessageType;

void HandlerContext::ReplyError(uint32_t request_id, ErrorCode code, const std::string& text) {
  protocol::Error e;
  e.request_id = request_id;
  e.code = code;
  e.text = text.substr(0, protocol::kMaxErrorTextBytes);
  Reply(e);
}

void HandlerContext::ReplyOk(uint32_t request_id) {
  protocol::Ok ok;
  ok.request_id = request_id;
  Reply(ok);
}

bool HandlerContext::MayControl(uint32_t request_id, const char* what) {
  services.counters.control_requests.fetch_add(1);
  if (controller) return true;
  services.counters.refused_control.fetch_add(1);
  ReplyError(request_id, ErrorCode::kNotAuthorized, std::string("viewers cannot ") + what);
  return false;
}

const CatalogEntity* HandlerContext::EntityOrReply(uint32_t request_id, uint32_t entity_id) {
  const CatalogEntity* e = catalog.FindEntity(entity_id);
  if (e == nullptr)
    ReplyError(request_id, ErrorCode::kUnknownEntity, "no entity " + std::to_string(entity_id));
  return e;
}

void HandlerContext::Malformed(MessageType type) {
  services.counters.decode_errors.fetch_add(1);
  peer.Fail(ErrorCode::kMalformed, std::string(protocol::ToString(type)) + " does not decode",
            "malformed_message");
}

}  // namespace posecast::daemon
