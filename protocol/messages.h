// Every control-channel message (PROTOCOL.md §5) as a plain struct with a stable type id.
// Serialize functions live in message_serialize.h; EncodeMessage / DecodeMessage below frame
// them for a byte stream: u32 length (type byte + payload), u8 type, payload.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "protocol/rig_codec.h"
#include "protocol/wire.h"

namespace posecast::protocol {

inline constexpr uint16_t kProtocolVersion = 3;
inline constexpr size_t kMaxMessageBytes = 1u << 20;  // type byte + payload, hard limit
inline constexpr size_t kMessageHeaderBytes = 5;      // u32 length + u8 type
inline constexpr size_t kMaxNameBytes = 64;
inline constexpr size_t kMaxTokenBytes = 128;
inline constexpr size_t kMaxErrorTextBytes = 256;
inline constexpr size_t kMaxCatalogueRigs = 256;
inline constexpr size_t kMaxEntityListPage = 4096;  // entries in one EntityList
inline constexpr size_t kMaxHostBytes = 255;
inline constexpr size_t kMaxListIds = 1024;
inline constexpr size_t kMaxEvents = 1024;
inline constexpr uint32_t kMaxAssetChunkBytes = 65536;
inline constexpr uint32_t kMaxAssetBytes = 64u << 20;

enum class MessageType : uint8_t {
  kHello = 1,
  kHelloAnswer = 2,
  kError = 3,
  kOk = 4,
  kPing = 5,
  kPong = 6,
  kRigCatalogueRequest = 10,
  kRigCatalogue = 11,
  kRigInfoRequest = 12,
  kRigInfo = 13,
  kAssetFetch = 14,
  kAssetChunk = 15,
  kEntityListRequest = 20,
  kEntityList = 21,
  kEntityCreate = 22,
  kEntityCreated = 23,
  kEntityDestroy = 24,
  kSetParameter = 30,
  kFireTrigger = 31,
  kSetJointOverride = 32,
  kSetIkTarget = 33,
  kSubscribe = 40,
  kUnsubscribe = 41,
  kPaletteFrame = 42,
  kFrameAck = 43,
  kEvents = 44,
  kPoseQuery = 50,
  kPoseAnswer = 51,
  kStatsRequest = 52,
  kStats = 53,
  kHitQuery = 54,
  kHitAnswer = 55,
};
bool IsKnownMessageType(uint8_t type);
const char* ToString(MessageType type);

// Codes carried by Error messages (PROTOCOL.md §5.3).
enum class ErrorCode : uint16_t {
  kUnsupportedVersion = 1,
  kMalformed = 2,
  kNotAuthorized = 3,
  kUnknownRig = 4,
  kUnknownEntity = 5,
  kUnknownParameter = 6,
  kBadValue = 7,
  kUnknownAsset = 8,
  kLimitExceeded = 9,
  kUnknownJoint = 10,
  kUnknownTrigger = 11,
  kTickUnavailable = 12,
  kServerFull = 13,
  kHandshakeTimeout = 14,
  kInternal = 15,
  kUnexpectedMessage = 16,
  kDuplicateName = 17,
  kUnknownGraph = 18,
};
inline constexpr uint16_t kMaxErrorCode = 18;
const char* ToString(ErrorCode code);

enum class Role : uint8_t { kViewer = 1, kController = 2 };
enum class Transport : uint8_t { kTcp = 0, kUdp = 1 };
// Where a client sends its datagrams (HelloAnswer): nowhere (no UDP stream), to the host and port
// it reached over TCP (UDP shares the TCP port; works through port maps and proxies that forward
// both protocols), or to an endpoint the server advertises.
enum class UdpMode : uint8_t { kNone = 0, kSameAsTcp = 1, kAdvertised = 2 };
using ContentHash = std::array<uint8_t, 32>;  // SHA-256 of the asset bytes
using UdpCookie = std::array<uint8_t, 16>;

struct Hello {
  static constexpr MessageType kType = MessageType::kHello;
  uint16_t min_version = kProtocolVersion;
  uint16_t max_version = kProtocolVersion;
  Role role = Role::kViewer;
  std::string token;
  std::string client_name;
};
struct HelloAnswer {
  static constexpr MessageType kType = MessageType::kHelloAnswer;
  uint16_t version = kProtocolVersion;
  Role role = Role::kViewer;
  uint64_t session_id = 0;
  uint16_t tick_rate_hz = 60;
  uint32_t current_tick = 0;
  uint32_t max_message_bytes = kMaxMessageBytes;
  UdpMode udp_mode = UdpMode::kNone;
  std::string udp_host;   // kAdvertised only (a name or an address literal)
  uint16_t udp_port = 0;  // kAdvertised only
  UdpCookie udp_cookie{};
};
struct Error {
  static constexpr MessageType kType = MessageType::kError;
  uint32_t request_id = 0;  // 0: not an answer to a request
  ErrorCode code = ErrorCode::kMalformed;
  std::string text;
};
struct Ok {
  static constexpr MessageType kType = MessageType::kOk;
  uint32_t request_id = 0;
};
struct Ping {
  static constexpr MessageType kType = MessageType::kPing;
  uint32_t ping_id = 0;
  uint64_t client_time_ns = 0;
};
struct Pong {
  static constexpr MessageType kType = MessageType::kPong;
  uint32_t ping_id = 0;
  uint64_t client_time_ns = 0;  // echoed
  uint64_t server_time_ns = 0;  // server clock when answering
  uint32_t server_tick = 0;     // tick in progress
  uint64_t tick_start_ns = 0;   // server clock at the start of server_tick
};

struct RigCatalogueRequest {
  static constexpr MessageType kType = MessageType::kRigCatalogueRequest;
  uint32_t request_id = 0;
};
struct RigEntry {
  std::string name;
  ContentHash content_hash{};
  uint32_t asset_bytes = 0;
  uint16_t joint_count = 0;
  uint16_t morph_count = 0;
};
struct RigCatalogue {
  static constexpr MessageType kType = MessageType::kRigCatalogue;
  uint32_t request_id = 0;
  std::vector<RigEntry> rigs;
  std::vector<std::string> graphs;
};
struct RigInfoRequest {
  static constexpr MessageType kType = MessageType::kRigInfoRequest;
  uint32_t request_id = 0;
  std::string rig;
};
struct RigInfo {
  static constexpr MessageType kType = MessageType::kRigInfo;
  uint32_t request_id = 0;
  std::string rig;
  ContentHash content_hash{};
  float size_h = 1.0f;                   // H: world bbox diagonal of the rest-pose skinned mesh
  std::vector<std::string> joint_names;  // palette order
  RigCodec codec;                        // finalized on decode (kInvalidRig otherwise)
};
struct AssetFetch {
  static constexpr MessageType kType = MessageType::kAssetFetch;
  uint32_t request_id = 0;
  ContentHash content_hash{};
  uint32_t offset = 0;
  uint32_t max_bytes = kMaxAssetChunkBytes;
};
struct AssetChunk {
  static constexpr MessageType kType = MessageType::kAssetChunk;
  uint32_t request_id = 0;
  ContentHash content_hash{};
  uint32_t total_bytes = 0;
  uint32_t offset = 0;
  std::vector<uint8_t> data;
};

struct Placement {
  float translation[3] = {0, 0, 0};
  float rotation[4] = {0, 0, 0, 1};  // x, y, z, w; unit within 1e-3
  float scale = 1.0f;                // uniform, in (0, 1e6]
};
struct EntityListRequest {
  static constexpr MessageType kType = MessageType::kEntityListRequest;
  uint32_t request_id = 0;
  uint32_t after_id = 0;  // entries with ids above this one (0: from the start)
};
struct EntityEntry {
  uint32_t entity_id = 0;
  std::string name, rig, graph;
  Placement placement;
};
struct EntityList {
  static constexpr MessageType kType = MessageType::kEntityList;
  uint32_t request_id = 0;
  std::vector<EntityEntry> entities;  // ascending ids
  bool complete = true;               // false: ask again after the last id listed
};
// Bytes of one EntityList entry on the wire.
size_t EntityEntryBytes(const EntityEntry& entry);
struct EntityCreate {
  static constexpr MessageType kType = MessageType::kEntityCreate;
  uint32_t request_id = 0;
  std::string name, rig, graph;
  Placement placement;
};
struct EntityCreated {
  static constexpr MessageType kType = MessageType::kEntityCreated;
  uint32_t request_id = 0;
  uint32_t entity_id = 0;
};
struct EntityDestroy {
  static constexpr MessageType kType = MessageType::kEntityDestroy;
  uint32_t request_id = 0;
  uint32_t entity_id = 0;
};

enum class ParamType : uint8_t { kFloat = 1, kInt = 2, kBool = 3, kEnum = 4, kVec2 = 5, kVec3 = 6 };
struct ParamValue {
  ParamType type = ParamType::kFloat;
  float f[3] = {0, 0, 0};  // float: f[0]; vec2: f[0..1]; vec3: f[0..2]
  int32_t i = 0;
  bool b = false;
  std::string enum_name;
};
struct SetParameter {
  static constexpr MessageType kType = MessageType::kSetParameter;
  uint32_t request_id = 0;
  uint32_t entity_id = 0;
  std::string name;
  ParamValue value;
};
struct FireTrigger {
  static constexpr MessageType kType = MessageType::kFireTrigger;
  uint32_t request_id = 0;
  uint32_t entity_id = 0;
  std::string name;
};
enum class OverrideSpace : uint8_t { kLocal = 0, kModel = 1 };
struct SetJointOverride {
  static constexpr MessageType kType = MessageType::kSetJointOverride;
  uint32_t request_id = 0;
  uint32_t entity_id = 0;
  std::string joint;
  bool enabled = true;  // false clears the override (other fields ignored but still valid)
  OverrideSpace space = OverrideSpace::kLocal;
  float rotation[4] = {0, 0, 0, 1};  // x, y, z, w unit
  bool has_translation = false;
  float translation[3] = {0, 0, 0};
  float weight = 1.0f;  // [0, 1]
};
struct SetIkTarget {
  static constexpr MessageType kType = MessageType::kSetIkTarget;
  uint32_t request_id = 0;
  uint32_t entity_id = 0;
  std::string chain;
  bool enabled = true;
  float target[3] = {0, 0, 0};  // world space
  float weight = 1.0f;          // [0, 1]
};

struct Subscribe {
  static constexpr MessageType kType = MessageType::kSubscribe;
  uint32_t request_id = 0;
  uint8_t encoding = 1;      // 0 raw, 1 compact (protocol::Encoding)
  uint8_t rate_divisor = 1;  // [1, 60]: a frame every rate_divisor ticks
  Transport transport = Transport::kTcp;
  std::vector<uint32_t> entity_ids;  // empty: every entity, present and future
};
struct Unsubscribe {
  static constexpr MessageType kType = MessageType::kUnsubscribe;
  uint32_t request_id = 0;
  std::vector<uint32_t> entity_ids;  // empty: all
};
struct FrameAckEntry {
  uint32_t entity_id = 0;
  uint32_t tick = 0;
};
struct FrameAck {
  static constexpr MessageType kType = MessageType::kFrameAck;
  std::vector<FrameAckEntry> acks;
};
enum class EventKind : uint8_t { kMarker = 0, kStateEnter = 1, kStateExit = 2, kTrigger = 3 };
struct Event {
  uint32_t tick = 0;
  float sub_tick = 0.0f;  // [0, 1): fraction of the tick interval
  uint32_t entity_id = 0;
  EventKind kind = EventKind::kMarker;
  std::string name;
};
struct Events {
  static constexpr MessageType kType = MessageType::kEvents;
  std::vector<Event> events;
};
// Writes as Events (message_serialize.h): the first events of a sender's fixed pool.
struct EventsView {
  static constexpr MessageType kType = MessageType::kEvents;
  std::span<Event> events;
};
// PoseQuery.tick that asks for the newest tick held.
inline constexpr uint32_t kNewestTick = 0xFFFFFFFFu;
struct PoseQuery {
  static constexpr MessageType kType = MessageType::kPoseQuery;
  uint32_t request_id = 0;
  uint32_t entity_id = 0;
  uint32_t tick = 0;  // kNewestTick: the newest
};
struct PoseAnswer {
  static constexpr MessageType kType = MessageType::kPoseAnswer;
  uint32_t request_id = 0;
  uint32_t entity_id = 0;
  uint32_t tick = 0;                                        // the tick answered
  std::array<float, 12> model = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};  // 3x4 column-major
  std::vector<std::array<float, 12>> joint_world;  // 3x4 column-major, palette order
};
// A ray against the entities' hit capsules posed at a past tick (lag compensation): the nearest
// hit within max_distance, among entity_ids (empty: every entity).
struct HitQuery {
  static constexpr MessageType kType = MessageType::kHitQuery;
  uint32_t request_id = 0;
  uint32_t tick = 0;  // kNewestTick: the newest
  std::array<float, 3> origin = {0, 0, 0};     // world coordinates, metres
  std::array<float, 3> direction = {0, 0, 1};  // not zero; any length
  float max_distance = 1000.0f;                // (0, 1e9]
  std::vector<uint32_t> entity_ids;            // at most kMaxListIds
};
struct HitAnswer {
  static constexpr MessageType kType = MessageType::kHitAnswer;
  uint32_t request_id = 0;
  uint32_t tick = 0;  // the tick answered
  bool hit = false;
  // With hit only (zero otherwise): the entity, its joint (palette order), the distance along
  // the ray's unit direction and the point hit, in world coordinates.
  uint32_t entity_id = 0;
  uint16_t joint = 0;
  float distance = 0.0f;
  std::array<float, 3> point = {0, 0, 0};
};
struct StatsRequest {
  static constexpr MessageType kType = MessageType::kStatsRequest;
  uint32_t request_id = 0;
};
struct Stats {
  static constexpr MessageType kType = MessageType::kStats;
  uint32_t request_id = 0;
  uint32_t server_tick = 0;
  uint16_t tick_rate_hz = 60;
  uint32_t clients = 0, entities = 0, subscriptions = 0;
  float tick_p50_us = 0.0f, tick_p99_us = 0.0f;
  uint64_t overruns = 0, frames_sent = 0, frames_dropped = 0, decode_errors = 0;
  uint64_t bytes_sent_raw = 0, bytes_sent_compact = 0;
};

// A framed message borrowed from a buffer: type and payload (after the 5-byte header).
struct MessageView {
  MessageType type = MessageType::kHello;
  std::span<const uint8_t> payload;
};

// Writes the 5-byte header for a payload already placed at out[5..]; returns 5 + payload.
size_t WriteMessageHeader(MessageType type, size_t payload_bytes, std::span<uint8_t> out);

// Stream parsing result for ParseStreamMessage.
enum class ParseStatus : uint8_t { kComplete, kNeedMore, kMalformed };
// Looks at the start of a TCP receive buffer: kComplete fills `view` and `consumed`; kNeedMore
// means wait for more bytes (never more than max_message_bytes + 5 are needed); kMalformed
// sets `error` (kTooLarge for a declared length above max_message_bytes or zero, kUnknownType).
ParseStatus ParseStreamMessage(std::span<const uint8_t> buffered, size_t max_message_bytes,
                               MessageView& view, size_t& consumed, WireError& error);
// Parses exactly one whole framed message (the bytes must be exactly one message).
WireError ReadMessage(std::span<const uint8_t> bytes, MessageView& view);

}  // namespace posecast::protocol
