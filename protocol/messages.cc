#include "protocol/messages.h"

#include "protocol/message_serialize.h"

namespace posecast::protocol {

bool IsKnownMessageType(uint8_t t) {
  return (t >= 1 && t <= 6) || (t >= 10 && t <= 15) || (t >= 20 && t <= 24) ||
         (t >= 30 && t <= 33) || (t >= 40 && t <= 44) || (t >= 50 && t <= 55);
}

const char* ToString(MessageType type) {
  switch (type) {
    case MessageType::kHello:
      return "hello";
    case MessageType::kHelloAnswer:
      return "hello_answer";
    case MessageType::kError:
      return "error";
    case MessageType::kOk:
      return "ok";
    case MessageType::kPing:
      return "ping";
    case MessageType::kPong:
      return "pong";
    case MessageType::kRigCatalogueRequest:
      return "rig_catalogue_request";
    case MessageType::kRigCatalogue:
      return "rig_catalogue";
    case MessageType::kRigInfoRequest:
      return "rig_info_request";
    case MessageType::kRigInfo:
      return "rig_info";
    case MessageType::kAssetFetch:
      return "asset_fetch";
    case MessageType::kAssetChunk:
      return "asset_chunk";
    case MessageType::kEntityListRequest:
      return "entity_list_request";
    case MessageType::kEntityList:
      return "entity_list";
    case MessageType::kEntityCreate:
      return "entity_create";
    case MessageType::kEntityCreated:
      return "entity_created";
    case MessageType::kEntityDestroy:
      return "entity_destroy";
    case MessageType::kSetParameter:
      return "set_parameter";
    case MessageType::kFireTrigger:
      return "fire_trigger";
    case MessageType::kSetJointOverride:
      return "set_joint_override";
    case MessageType::kSetIkTarget:
      return "set_ik_target";
    case MessageType::kSubscribe:
      return "subscribe";
    case MessageType::kUnsubscribe:
      return "unsubscribe";
    case MessageType::kPaletteFrame:
      return "palette_frame";
    case MessageType::kFrameAck:
      return "frame_ack";
    case MessageType::kEvents:
      return "events";
    case MessageType::kPoseQuery:
      return "pose_query";
    case MessageType::kPoseAnswer:
      return "pose_answer";
    case MessageType::kStatsRequest:
      return "stats_request";
    case MessageType::kStats:
      return "stats";
    case MessageType::kHitQuery:
      return "hit_query";
    case MessageType::kHitAnswer:
      return "hit_answer";
  }
  return "unknown_message";
}

const char* ToString(ErrorCode code) {
  switch (code) {
    case ErrorCode::kUnsupportedVersion:
      return "unsupported_version";
    case ErrorCode::kMalformed:
      return "malformed";
    case ErrorCode::kNotAuthorized:
      return "not_authorized";
    case ErrorCode::kUnknownRig:
      return "unknown_rig";
    case ErrorCode::kUnknownEntity:
      return "unknown_entity";
    case ErrorCode::kUnknownParameter:
      return "unknown_parameter";
    case ErrorCode::kBadValue:
      return "bad_value";
    case ErrorCode::kUnknownAsset:
      return "unknown_asset";
    case ErrorCode::kLimitExceeded:
      return "limit_exceeded";
    case ErrorCode::kUnknownJoint:
      return "unknown_joint";
    case ErrorCode::kUnknownTrigger:
      return "unknown_trigger";
    case ErrorCode::kTickUnavailable:
      return "tick_unavailable";
    case ErrorCode::kServerFull:
      return "server_full";
    case ErrorCode::kHandshakeTimeout:
      return "handshake_timeout";
    case ErrorCode::kInternal:
      return "internal";
    case ErrorCode::kUnexpectedMessage:
      return "unexpected_message";
    case ErrorCode::kDuplicateName:
      return "duplicate_name";
    case ErrorCode::kUnknownGraph:
      return "unknown_graph";
  }
  return "unknown_error_code";
}

size_t WriteMessageHeader(MessageType type, size_t payload_bytes, std::span<uint8_t> out) {
  const uint32_t length = static_cast<uint32_t>(payload_bytes + 1);
  for (int i = 0; i < 4; ++i) out[i] = static_cast<uint8_t>(length >> (8 * i));
  out[4] = static_cast<uint8_t>(type);
  return kMessageHeaderBytes + payload_bytes;
}

ParseStatus ParseStreamMessage(std::span<const uint8_t> buffered, size_t max_message_bytes,
                               MessageView& view, size_t& consumed, WireError& error) {
  if (buffered.size() < 4) return ParseStatus::kNeedMore;
  const uint32_t length =
      static_cast<uint32_t>(buffered[0]) | (static_cast<uint32_t>(buffered[1]) << 8) |
      (static_cast<uint32_t>(buffered[2]) << 16) | (static_cast<uint32_t>(buffered[3]) << 24);
  if (length == 0 || length > max_message_bytes || length > kMaxMessageBytes) {
    error = WireError::kTooLarge;
    return ParseStatus::kMalformed;
  }
  if (buffered.size() < 5) return ParseStatus::kNeedMore;
  if (!IsKnownMessageType(buffered[4])) {
    error = WireError::kUnknownType;
    return ParseStatus::kMalformed;
  }
  if (buffered.size() - 4 < length) return ParseStatus::kNeedMore;
  view.type = static_cast<MessageType>(buffered[4]);
  view.payload = buffered.subspan(5, length - 1);
  consumed = 4 + static_cast<size_t>(length);
  return ParseStatus::kComplete;
}

WireError ReadMessage(std::span<const uint8_t> bytes, MessageView& view) {
  size_t consumed = 0;
  WireError error = WireError::kNone;
  switch (ParseStreamMessage(bytes, kMaxMessageBytes, view, consumed, error)) {
    case ParseStatus::kComplete:
      return consumed == bytes.size() ? WireError::kNone : WireError::kTrailingBytes;
    case ParseStatus::kNeedMore:
      return WireError::kTruncated;
    case ParseStatus::kMalformed:
      return error;
  }
  return WireError::kTruncated;
}

size_t EntityEntryBytes(const EntityEntry& entry) {
  ByteMeasurer measurer;
  detail::SerializeEntityEntry(measurer, const_cast<EntityEntry&>(entry));
  return measurer.size();
}

}  // namespace posecast::protocol
