// UDP datagrams (PROTOCOL.md §8): a 16-byte header (magic, version, type, checksum, sequence,
// ack, ack bits) and a typed payload, never more than 1200 bytes in all. Frame datagrams carry a
// frame body (frame.h) whose blocks each decode on their own.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "protocol/messages.h"
#include "protocol/wire.h"

namespace posecast::protocol {

inline constexpr size_t kMaxDatagramBytes = 1200;
inline constexpr size_t kDatagramHeaderBytes = 16;
inline constexpr uint8_t kDatagramMagic0 = 'P';
inline constexpr uint8_t kDatagramMagic1 = 'C';
// Version 1 had no checksum; a version-2 receiver drops it (unsupported_version).
inline constexpr uint8_t kDatagramVersion = 2;
inline constexpr size_t kDatagramChecksumOffset = 4;
// Keys the checksum: datagrams of another protocol that happen to share the header shape fail
// it (the netcode/Gaffer "protocol id" idea; not authentication, which the tokens provide).
inline constexpr std::array<uint8_t, 8> kDatagramProtocolId = {'p', 'o', 's', 'e', 'c', 'a', 's', 't'};
inline constexpr size_t kMinBindBytes = 64;  // a bind request is padded to this size

enum class DatagramType : uint8_t {
  kBind = 1,      // client -> server: session id + cookie from HelloAnswer (padded)
  kBindAck = 2,   // server -> client: session id + address token; smaller than the bind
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
  // Keyed by the daemon to this session and the source address the bind came from. The client
  // puts it in its frame_ack datagrams: only a client that receives at that address knows it,
  // which is how the daemon learns the address is the client's (no streaming to spoofed ones).
  UdpCookie address_token{};
};
struct DatagramFrameAck {
  UdpCookie cookie{};  // the address token from the bind_ack
  std::vector<FrameAckEntry> acks;  // at most 64
};
inline constexpr size_t kMaxDatagramAcks = 64;

// CRC-32 (IEEE 802.3, zlib's crc32) of kDatagramProtocolId followed by every byte of the
// datagram except the 4 checksum bytes. Catches what UDP's 16-bit sum lets through (swapped
// words, several flipped bits, stale bytes from a broken middlebox) before any field is trusted.
uint32_t DatagramChecksum(std::span<const uint8_t> datagram);
// Writes the header into datagram[0..16) and the checksum over all of `datagram`, which must be
// the whole datagram with its payload already in place (16..1200 bytes; false otherwise).
bool SealDatagram(const DatagramHeader& header, std::span<uint8_t> datagram);
// Rewrites only the checksum field from the datagram's current bytes (16..1200; false
// otherwise): what SealDatagram ends with, and how tests and the fuzzer make a changed header
// pass the checksum.
bool StampDatagramChecksum(std::span<uint8_t> datagram);
// Checks size (16..1200), magic, version, checksum and type; payload borrows the rest.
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

// Sequences received from the peer (both ends): replay protection and the header's ack and
// ack_bits. Accept() is true for a sequence not seen before that is newer than the newest or
// among the 64 before it; duplicates and older ones are refused. A jump of more than
// kMaxSequenceJump ahead is refused once and taken only when the next datagram confirms it
// (within 8 of it), so one forged far-ahead sequence cannot make the real ones look old.
class SequenceWindow {
 public:
  static constexpr int kMaxSequenceJump = 1024;
  // Read-only check (decode the datagram first, then Accept).
  bool IsNew(uint16_t sequence) const;
  bool Accept(uint16_t sequence);
  bool any() const { return any_; }
  uint16_t newest() const { return newest_; }
  uint32_t ack_bits() const { return static_cast<uint32_t>(mask_); }
  void Reset() { *this = SequenceWindow(); }

 private:
  bool any_ = false;
  uint16_t newest_ = 0;
  uint64_t mask_ = 0;  // bit i: newest - 1 - i received
  bool far_pending_ = false;
  uint16_t far_candidate_ = 0;
};

}  // namespace posecast::protocol
