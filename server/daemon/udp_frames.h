// The tick thread's side of UDP streaming: packs one subscriber's blocks for a tick into frame
// datagrams (PROTOCOL.md §8) of at most 1200 bytes, splitting an entity whose block does not fit
// into joint-range pieces (§6) coded against the same baselines. The result fills an outbox slot
// as records [u16 length][datagram]; each datagram's 16-byte header is left for the network
// thread, which stamps sequence, ack, ack bits and the checksum when it sends (nothing is retransmitted).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

#include "protocol/datagram.h"
#include "protocol/frame.h"
#include "protocol/palette_codec.h"
#include "server/daemon/block_cache.h"

namespace posecast::daemon {

inline constexpr size_t kUdpRecordHeaderBytes = 2;  // u16 datagram length before each record
// A record whose length has this bit set holds a TCP message for the session (its Events), which
// the network thread hands to the session's TCP connection instead of the UDP socket.
inline constexpr uint16_t kUdpRecordTcpBit = 0x8000;
inline constexpr size_t kMaxUdpTcpRecordBytes = 0x7FFF;

class UdpFramePacker {
 public:
  UdpFramePacker(std::span<uint8_t> out, uint32_t tick,
                 size_t max_datagram = protocol::kMaxDatagramBytes);
  // Adds one entity (whole block when it fits, else pieces). False when it cannot be written
  // (out of space, or a single joint does not fit a datagram); what was added stays valid.
  // With a cache, a whole block comes from (or goes into) it; pieces are always encoded.
  bool AddCompact(const protocol::RigCodec& rig, uint32_t entity_id,
                  const protocol::QuantizedPose& current, protocol::Baselines baselines,
                  BlockCache* cache = nullptr, const BlockKey& key = {});
  bool AddRaw(const protocol::RigCodec& rig, uint32_t entity_id, const protocol::PoseInput& in);
  // Closes the open datagram; returns the bytes of records written into `out`.
  size_t Finish();
  int datagrams() const { return datagrams_; }
  int pieces() const { return pieces_; }

 private:
  template <class WriteFn>
  bool Add(int joints, WriteFn&& write);
  bool Open();
  void Close();

  std::span<uint8_t> out_;
  uint32_t tick_;
  size_t max_datagram_;
  size_t pos_ = 0;          // end of the closed records
  size_t record_start_ = 0;
  std::optional<protocol::FrameBuilder> frame_;
  int datagrams_ = 0, pieces_ = 0;
};

// Marks out[at, at + 2 + bytes) as a TCP-message record (the message at out[at + 2...]).
void MarkUdpTcpRecord(std::span<uint8_t> out, size_t at, size_t bytes);
// Walks the records of a slot written by UdpFramePacker; false at the end or on a bad record.
// TCP-message records are returned with *tcp_message = true (skipped when it is null).
bool NextUdpRecord(std::span<uint8_t> slot, size_t& offset, std::span<uint8_t>& datagram,
                   bool* tcp_message = nullptr);

}  // namespace posecast::daemon
