// One Serialize function per message (PROTOCOL.md §5), compiled for ByteReader, ByteWriter and
// ByteMeasurer. Every integer has its range, every count is checked against its limit and the
// bytes left, and semantic checks (unit quaternions, weight ranges, a finalizable rig codec)
// run on read so a message decodes whole or not at all.
#pragma once

#include <cmath>
#include <cstring>
#include <type_traits>

#include "protocol/messages.h"

namespace posecast::protocol {

namespace detail {

template <class S, class E>
bool Enum(S& s, E& value, uint8_t min, uint8_t max) {
  uint8_t v = static_cast<uint8_t>(value);
  if (!s.template Uint<uint8_t>(v, 0, 255)) return false;
  if (v < min || v > max) return s.Fail(WireError::kUnknownType);
  value = static_cast<E>(v);
  return true;
}

template <class S>
bool FloatIn(S& s, float& v, float lo, float hi, bool hi_open = false) {
  if (!s.Float(v)) return false;
  if (v < lo || v > hi || (hi_open && v == hi)) return s.Fail(WireError::kOutOfRange);
  return true;
}

template <class S>
bool Floats(S& s, float* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!s.Float(v[i])) return false;
  }
  return true;
}

template <class S>
bool UnitQuat(S& s, float* q) {
  if (!Floats(s, q, 4)) return false;
  const float len2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
  if (std::fabs(len2 - 1.0f) > 2e-3f) return s.Fail(WireError::kOutOfRange);
  return true;
}

template <class S>
bool Name(S& s, std::string& v) {
  return s.String(v, kMaxNameBytes);
}

// Array of `max` elements at most, each at least min_bytes long on the wire.
template <class S, class T, class F>
bool Array(S& s, std::vector<T>& v, size_t max, size_t min_bytes, F&& each) {
  size_t n = v.size();
  if (!s.Count(n, max, min_bytes)) return false;
  if constexpr (S::kReading) v.resize(n);
  for (T& e : v) {
    if (!each(e)) return false;
  }
  return true;
}

template <class S>
bool SerializePlacement(S& s, Placement& p) {
  return Floats(s, p.translation, 3) && UnitQuat(s, p.rotation) &&
         FloatIn(s, p.scale, 1e-6f, 1e6f) && (p.scale > 0.0f || s.Fail(WireError::kOutOfRange));
}

template <class S>
bool Id(S& s, uint32_t& v) {
  return s.template Uint<uint32_t>(v, 0, 0xFFFFFFFFu);
}

}  // namespace detail

template <class S>
bool Serialize(S& s, Hello& m) {
  using namespace detail;
  return s.template Uint<uint16_t>(m.min_version, 1, 0xFFFF) &&
         s.template Uint<uint16_t>(m.max_version, 1, 0xFFFF) &&
         (m.min_version <= m.max_version || s.Fail(WireError::kOutOfRange)) &&
         Enum(s, m.role, 1, 2) && s.String(m.token, kMaxTokenBytes) && Name(s, m.client_name);
}
template <class S>
bool Serialize(S& s, HelloAnswer& m) {
  using namespace detail;
  if (!s.template Uint<uint16_t>(m.version, 1, 0xFFFF) || !Enum(s, m.role, 1, 2) ||
      !s.template Uint<uint64_t>(m.session_id, 0, UINT64_MAX) ||
      !s.template Uint<uint16_t>(m.tick_rate_hz, 1, 1000) || !Id(s, m.current_tick) ||
      !s.template Uint<uint32_t>(m.max_message_bytes, 1024, kMaxMessageBytes) ||
      !Enum(s, m.udp_mode, 0, 2) || !s.String(m.udp_host, kMaxHostBytes) ||
      !s.template Uint<uint16_t>(m.udp_port, 0, 0xFFFF)) {
    return false;
  }
  // An advertised endpoint names both a host and a port; the other modes name neither.
  const bool advertised = m.udp_mode == UdpMode::kAdvertised;
  const bool names_host = !m.udp_host.empty(), names_port = m.udp_port != 0;
  if (names_host != advertised || names_port != advertised) return s.Fail(WireError::kOutOfRange);
  return s.Fixed(m.udp_cookie);
}
template <class S>
bool Serialize(S& s, Error& m) {
  using namespace detail;
  uint16_t code = static_cast<uint16_t>(m.code);
  if (!Id(s, m.request_id) || !s.template Uint<uint16_t>(code, 1, kMaxErrorCode)) return false;
  m.code = static_cast<ErrorCode>(code);
  return s.String(m.text, kMaxErrorTextBytes);
}
template <class S>
bool Serialize(S& s, Ok& m) {
  return detail::Id(s, m.request_id);
}
template <class S>
bool Serialize(S& s, Ping& m) {
  return detail::Id(s, m.ping_id) && s.template Uint<uint64_t>(m.client_time_ns, 0, UINT64_MAX);
}
template <class S>
bool Serialize(S& s, Pong& m) {
  return detail::Id(s, m.ping_id) && s.template Uint<uint64_t>(m.client_time_ns, 0, UINT64_MAX) &&
         s.template Uint<uint64_t>(m.server_time_ns, 0, UINT64_MAX) &&
         detail::Id(s, m.server_tick) && s.template Uint<uint64_t>(m.tick_start_ns, 0, UINT64_MAX);
}
template <class S>
bool Serialize(S& s, RigCatalogueRequest& m) {
  return detail::Id(s, m.request_id);
}
template <class S>
bool Serialize(S& s, RigCatalogue& m) {
  using namespace detail;
  return Id(s, m.request_id) &&
         Array(s, m.rigs, kMaxCatalogueRigs, 2 + 32 + 4 + 2 + 2,
               [&](RigEntry& e) {
                 return Name(s, e.name) && s.Fixed(e.content_hash) &&
                        s.template Uint<uint32_t>(e.asset_bytes, 0, kMaxAssetBytes) &&
                        s.template Uint<uint16_t>(e.joint_count, 0, kMaxJoints) &&
                        s.template Uint<uint16_t>(e.morph_count, 0, kMaxMorphWeights);
               }) &&
         Array(s, m.graphs, kMaxCatalogueRigs, 2, [&](std::string& g) { return Name(s, g); });
}
template <class S>
bool Serialize(S& s, RigInfoRequest& m) {
  return detail::Id(s, m.request_id) && detail::Name(s, m.rig);
}
template <class S>
bool Serialize(S& s, RigInfo& m) {
  using namespace detail;
  RigCodec& c = m.codec;
  size_t n = c.parents.size();
  if (!Id(s, m.request_id) || !Name(s, m.rig) || !s.Fixed(m.content_hash) ||
      !FloatIn(s, m.size_h, 0.0f, 1e9f)) {
    return false;
  }
  if (!(m.size_h > 0.0f)) return s.Fail(WireError::kOutOfRange);
  // Per joint: name, parent, order, inverse bind, 3 steps, bind reference (PROTOCOL.md §5.6).
  constexpr size_t kJointBytes = 2 + 2 + 2 + 48 + 12 + 1 + 36;
  if (!s.Count(n, kMaxJoints, kJointBytes)) return false;
  if (n == 0) return s.Fail(WireError::kOutOfRange);
  uint16_t morphs = static_cast<uint16_t>(c.num_morph_weights);
  if (!s.template Uint<uint16_t>(morphs, 0, kMaxMorphWeights)) return false;
  if constexpr (S::kReading) {
    c = RigCodec{};
    c.num_morph_weights = morphs;
    m.joint_names.resize(n);
    c.parents.resize(n);
    c.order.resize(n);
    c.inverse_binds.resize(n);
    c.rotation_steps.resize(n);
    c.translation_steps.resize(n);
    c.scale_steps.resize(n);
    c.bind_reference.resize(n);
  } else if (m.joint_names.size() != n) {
    return s.Fail(WireError::kOutOfRange);
  }
  const int16_t max_parent = static_cast<int16_t>(n - 1);
  for (size_t j = 0; j < n; ++j) {
    float ib[12];
    for (int col = 0; col < 4; ++col) {
      for (int r = 0; r < 3; ++r) ib[col * 3 + r] = c.inverse_binds[j][col][r];
    }
    QuantizedJoint& q = c.bind_reference[j];
    if (!Name(s, m.joint_names[j]) || !s.template Int<int16_t>(c.parents[j], -1, max_parent) ||
        !s.template Uint<uint16_t>(c.order[j], 0, static_cast<uint16_t>(n - 1)) ||
        !Floats(s, ib, 12) || !s.Float(c.rotation_steps[j]) || !s.Float(c.translation_steps[j]) ||
        !s.Float(c.scale_steps[j]) || !s.template Uint<uint8_t>(q.rotation_index, 0, 3)) {
      return false;
    }
    for (int k = 0; k < 3; ++k) {
      if (!s.template Int<int32_t>(q.rotation[k], -kMaxRotationInt, kMaxRotationInt)) return false;
    }
    for (int k = 0; k < 3; ++k) {
      if (!s.template Int<int32_t>(q.translation[k], -kMaxLinearInt, kMaxLinearInt)) return false;
    }
    for (int k = 0; k < 3; ++k) {
      if (!s.template Int<int32_t>(q.scale[k], -kMaxLinearInt, kMaxLinearInt)) return false;
    }
    if constexpr (S::kReading) {
      glm::mat4 mat(1.0f);
      for (int col = 0; col < 4; ++col) {
        for (int r = 0; r < 3; ++r) mat[col][r] = ib[col * 3 + r];
      }
      c.inverse_binds[j] = mat;
    }
  }
  if constexpr (S::kReading) {
    if (c.Finalize() != WireError::kNone) return s.Fail(WireError::kInvalidRig);
  }
  return true;
}
template <class S>
bool Serialize(S& s, AssetFetch& m) {
  return detail::Id(s, m.request_id) && s.Fixed(m.content_hash) &&
         s.template Uint<uint32_t>(m.offset, 0, kMaxAssetBytes) &&
         s.template Uint<uint32_t>(m.max_bytes, 1, kMaxAssetChunkBytes);
}
template <class S>
bool Serialize(S& s, AssetChunk& m) {
  if (!detail::Id(s, m.request_id) || !s.Fixed(m.content_hash) ||
      !s.template Uint<uint32_t>(m.total_bytes, 0, kMaxAssetBytes) ||
      !s.template Uint<uint32_t>(m.offset, 0, kMaxAssetBytes) ||
      !s.Blob(m.data, kMaxAssetChunkBytes)) {
    return false;
  }
  if (static_cast<uint64_t>(m.offset) + m.data.size() > m.total_bytes) {
    return s.Fail(WireError::kOutOfRange);
  }
  return true;
}
template <class S>
bool Serialize(S& s, EntityListRequest& m) {
  return detail::Id(s, m.request_id) && detail::Id(s, m.after_id);
}
namespace detail {
template <class S>
bool SerializeEntityEntry(S& s, EntityEntry& e) {
  return Id(s, e.entity_id) && Name(s, e.name) && Name(s, e.rig) && Name(s, e.graph) &&
         SerializePlacement(s, e.placement);
}
}  // namespace detail
template <class S>
bool Serialize(S& s, EntityList& m) {
  using namespace detail;
  if (!Id(s, m.request_id) ||
      !Array(s, m.entities, kMaxEntityListPage, 4 + 6 + 32,
             [&](EntityEntry& e) { return SerializeEntityEntry(s, e); }) ||
      !s.Bool(m.complete)) {
    return false;
  }
  for (size_t i = 1; i < m.entities.size(); ++i) {
    if (m.entities[i].entity_id <= m.entities[i - 1].entity_id) return s.Fail(WireError::kOutOfRange);
  }
  return true;
}
template <class S>
bool Serialize(S& s, EntityCreate& m) {
  using namespace detail;
  return Id(s, m.request_id) && Name(s, m.name) && Name(s, m.rig) && Name(s, m.graph) &&
         SerializePlacement(s, m.placement);
}
template <class S>
bool Serialize(S& s, EntityCreated& m) {
  return detail::Id(s, m.request_id) && detail::Id(s, m.entity_id);
}
template <class S>
bool Serialize(S& s, EntityDestroy& m) {
  return detail::Id(s, m.request_id) && detail::Id(s, m.entity_id);
}
template <class S>
bool SerializeParamValue(S& s, ParamValue& v) {
  using namespace detail;
  if (!Enum(s, v.type, 1, 6)) return false;
  switch (v.type) {
    case ParamType::kFloat:
      return s.Float(v.f[0]);
    case ParamType::kInt:
      return s.template Int<int32_t>(v.i, INT32_MIN, INT32_MAX);
    case ParamType::kBool:
      return s.Bool(v.b);
    case ParamType::kEnum:
      return Name(s, v.enum_name);
    case ParamType::kVec2:
      return Floats(s, v.f, 2);
    case ParamType::kVec3:
      return Floats(s, v.f, 3);
  }
  return s.Fail(WireError::kUnknownType);
}
template <class S>
bool Serialize(S& s, SetParameter& m) {
  using namespace detail;
  return Id(s, m.request_id) && Id(s, m.entity_id) && Name(s, m.name) &&
         SerializeParamValue(s, m.value);
}
template <class S>
bool Serialize(S& s, FireTrigger& m) {
  using namespace detail;
  return Id(s, m.request_id) && Id(s, m.entity_id) && Name(s, m.name);
}
template <class S>
bool Serialize(S& s, SetJointOverride& m) {
  using namespace detail;
  return Id(s, m.request_id) && Id(s, m.entity_id) && Name(s, m.joint) && s.Bool(m.enabled) &&
         Enum(s, m.space, 0, 1) && UnitQuat(s, m.rotation) && s.Bool(m.has_translation) &&
         Floats(s, m.translation, 3) && FloatIn(s, m.weight, 0.0f, 1.0f);
}
template <class S>
bool Serialize(S& s, SetIkTarget& m) {
  using namespace detail;
  return Id(s, m.request_id) && Id(s, m.entity_id) && Name(s, m.chain) && s.Bool(m.enabled) &&
         Floats(s, m.target, 3) && FloatIn(s, m.weight, 0.0f, 1.0f);
}
template <class S>
bool Serialize(S& s, Subscribe& m) {
  using namespace detail;
  return Id(s, m.request_id) && s.template Uint<uint8_t>(m.encoding, 0, 1) &&
         s.template Uint<uint8_t>(m.rate_divisor, 1, 60) && Enum(s, m.transport, 0, 1) &&
         Array(s, m.entity_ids, kMaxListIds, 4, [&](uint32_t& id) { return Id(s, id); });
}
template <class S>
bool Serialize(S& s, Unsubscribe& m) {
  using namespace detail;
  return Id(s, m.request_id) &&
         Array(s, m.entity_ids, kMaxListIds, 4, [&](uint32_t& id) { return Id(s, id); });
}
template <class S>
bool Serialize(S& s, FrameAck& m) {
  using namespace detail;
  return Array(s, m.acks, kMaxListIds, 8,
               [&](FrameAckEntry& a) { return Id(s, a.entity_id) && Id(s, a.tick); });
}
namespace detail {
inline constexpr size_t kMinEventBytes = 4 + 4 + 4 + 1 + 2;
template <class S>
bool SerializeEvent(S& s, Event& e) {
  return Id(s, e.tick) && FloatIn(s, e.sub_tick, 0.0f, 1.0f, true) && Id(s, e.entity_id) &&
         Enum(s, e.kind, 0, 3) && Name(s, e.name);
}
}  // namespace detail
template <class S>
bool Serialize(S& s, Events& m) {
  using namespace detail;
  return Array(s, m.events, kMaxEvents, kMinEventBytes, [&](Event& e) { return SerializeEvent(s, e); });
}
// The same bytes as Events, for a sender that keeps a fixed pool of events (names with reserved
// capacity) and sends the first few: writing and measuring only.
template <class S>
bool Serialize(S& s, EventsView& m) {
  static_assert(!S::kReading, "receivers decode Events");
  using namespace detail;
  size_t n = m.events.size();
  if (!s.Count(n, kMaxEvents, kMinEventBytes)) return false;
  for (Event& e : m.events) {
    if (!SerializeEvent(s, e)) return false;
  }
  return true;
}
template <class S>
bool Serialize(S& s, PoseQuery& m) {
  using namespace detail;
  return Id(s, m.request_id) && Id(s, m.entity_id) && Id(s, m.tick);
}
template <class S>
bool Serialize(S& s, PoseAnswer& m) {
  using namespace detail;
  return Id(s, m.request_id) && Id(s, m.entity_id) && Id(s, m.tick) &&
         Floats(s, m.model.data(), 12) && Array(s, m.joint_world, kMaxJoints, 48,
               [&](std::array<float, 12>& a) { return Floats(s, a.data(), 12); });
}
template <class S>
bool Serialize(S& s, HitQuery& m) {
  using namespace detail;
  if (!Id(s, m.request_id) || !Id(s, m.tick) || !Floats(s, m.origin.data(), 3) ||
      !Floats(s, m.direction.data(), 3) || !FloatIn(s, m.max_distance, 0.0f, 1e9f)) {
    return false;
  }
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(m.origin[i]) || !std::isfinite(m.direction[i]))
      return s.Fail(WireError::kOutOfRange);
  }
  const float len2 = m.direction[0] * m.direction[0] + m.direction[1] * m.direction[1] +
                     m.direction[2] * m.direction[2];
  if (!(len2 > 1e-12f) || !std::isfinite(len2) || !(m.max_distance > 0.0f))
    return s.Fail(WireError::kOutOfRange);
  return Array(s, m.entity_ids, kMaxListIds, 4, [&](uint32_t& id) { return Id(s, id); });
}
template <class S>
bool Serialize(S& s, HitAnswer& m) {
  using namespace detail;
  uint8_t hit = m.hit ? 1 : 0;
  if (!Id(s, m.request_id) || !Id(s, m.tick) || !s.template Uint<uint8_t>(hit, 0, 1)) return false;
  m.hit = hit != 0;
  return Id(s, m.entity_id) && s.template Uint<uint16_t>(m.joint, 0, kMaxJoints - 1) &&
         FloatIn(s, m.distance, 0.0f, 1e9f) && Floats(s, m.point.data(), 3);
}
template <class S>
bool Serialize(S& s, StatsRequest& m) {
  return detail::Id(s, m.request_id);
}
template <class S>
bool Serialize(S& s, Stats& m) {
  using namespace detail;
  auto u64 = [&](uint64_t& v) { return s.template Uint<uint64_t>(v, 0, UINT64_MAX); };
  return Id(s, m.request_id) && Id(s, m.server_tick) &&
         s.template Uint<uint16_t>(m.tick_rate_hz, 1, 1000) && Id(s, m.clients) &&
         Id(s, m.entities) && Id(s, m.subscriptions) && FloatIn(s, m.tick_p50_us, 0.0f, 1e9f) &&
         FloatIn(s, m.tick_p99_us, 0.0f, 1e9f) && u64(m.overruns) && u64(m.frames_sent) &&
         u64(m.frames_dropped) && u64(m.decode_errors) && u64(m.bytes_sent_raw) &&
         u64(m.bytes_sent_compact);
}

// Bytes of the framed message (5-byte header included); 0 when a field is out of range.
template <class M>
size_t MeasureMessage(const M& m) {
  ByteMeasurer measurer;
  if (!Serialize(measurer, const_cast<M&>(m))) return 0;
  return kMessageHeaderBytes + measurer.size();
}

// Writes the framed message into `out`; `written` gets its size. kBufferFull when short.
template <class M>
WireError EncodeMessage(const M& m, std::span<uint8_t> out, size_t& written) {
  if (out.size() < kMessageHeaderBytes) return WireError::kBufferFull;
  ByteWriter w(out.subspan(kMessageHeaderBytes));
  if (!Serialize(w, const_cast<M&>(m))) return w.error();
  if (w.size() + 1 > kMaxMessageBytes) return WireError::kTooLarge;
  written = WriteMessageHeader(M::kType, w.size(), out);
  return WireError::kNone;
}

template <class M>
std::vector<uint8_t> EncodeMessage(const M& m, WireError* error = nullptr) {
  std::vector<uint8_t> out(MeasureMessage(m));
  size_t written = 0;
  const WireError e = out.empty() ? WireError::kOutOfRange : EncodeMessage(m, out, written);
  if (error != nullptr) *error = e;
  if (e != WireError::kNone) out.clear();
  return out;
}

// Decodes a message of type M from a parsed view: the payload must be consumed exactly.
// `out` is assigned only when everything parsed and checked.
template <class M>
WireError DecodeMessage(const MessageView& view, M& out) {
  if (view.type != M::kType) return WireError::kUnknownType;
  ByteReader r(view.payload);
  M staging;
  if (!Serialize(r, staging)) return r.error();
  if (r.remaining() != 0) return WireError::kTrailingBytes;
  out = std::move(staging);
  return WireError::kNone;
}

}  // namespace posecast::protocol
