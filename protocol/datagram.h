// UDP datagrams (PROTOCOL.md §8): a 12-byte header (protocol id, version, type, sequence, ack,
// ack bits) and a typed payload, never more than 1200 bytes in all. Frame datagrams carry a
// frame body (frame.h) whose blocks each decode on their own.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "protocol/messages.h"
#include "protocol/wire.h"

namespace posecast::protocol {

inline constexpr size_t kMaxDatagramBytes = 1200;
inline constexpr size_t kDatagramHeaderBytes = 12;
inline constexpr uint8_t kDatagramMagic0 = 'P';
inline constexpr uint8_t kDatagramMagic1 = 'C';
inline constexpr uint8_t kDatagramVersion = 1;
inline constexpr size_t kMinBindBytes = 64;  // a bind request is padded to this size

enum class DatagramType : uint8_t {
  kBind = 1,      // client -> server: session id + cookie from HelloAnswer (padded)
  kBindAck = 2,   // server -> client: never larger than the bind it answers
  kFrame = 3,     // server -> client: a frame body
  kFrameAck = 4,  // client -> server: cookie + frame acks (also the keep-alive)
};

struct DatagramHeader {
  DatagramType type = DatagramType::kFrame;
  uint16_t sequence = 0;  // sender's datagram sequence, wraps
  uint16_t ack = 0;       // newest sequence received from the peer
  uint32_t ack_bits = 0;  // bit i set: ack - 1 - i also received
};

struct DatagramBind {
  uint64_t session_id = 0;
  UdpCookie cookie{};
};
struct DatagramBindAck {
  uint64_t session_id = 0;
};
struct DatagramFrameAck {
  UdpCookie cookie{};
  std::vector<FrameAckEntry> acks;  // at most 64
};
inline constexpr size_t kMaxDatagramAcks = 64;

// Writes the header into out[0..12); false when out is shorter.
bool WriteDatagramHeader(const DatagramHeader& header, std::span<uint8_t> out);
// Checks size (12..1200), protocol id, version and type; payload borrows the rest.
WireError ReadDatagram(std::span<const uint8_t> datagram, DatagramHeader& header,
                       std::span<const uint8_t>& payload);

// Payload codecs for the non-frame datagram types; decoders require exact length.
size_t WriteBind(const DatagramBind& bind,
                 std::span<uint8_t> payload);  // pads to kMinBindBytes - 12
WireError ReadBind(std::span<const uint8_t> payload, DatagramBind& bind);
size_t WriteBindAck(const DatagramBindAck& ack, std::span<uint8_t> payload);
WireError ReadBindAck(std::span<const uint8_t> payload, DatagramBindAck& ack);
size_t WriteFrameAck(const DatagramFrameAck& ack, std::span<uint8_t> payload);
WireError ReadFrameAck(std::span<const uint8_t> payload, DatagramFrameAck& ack);

}  // namespace posecast::protocol
