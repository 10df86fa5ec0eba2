#include "protocol/datagram.h"

#include <zlib.h>

#include <algorithm>

namespace posecast::protocol {

uint32_t DatagramChecksum(std::span<const uint8_t> d) {
  static const uLong id_crc = crc32_z(0, kDatagramProtocolId.data(), kDatagramProtocolId.size());
  uLong crc = id_crc;
  const size_t skip_end = kDatagramChecksumOffset + 4;
  crc = crc32_z(crc, d.data(), std::min(d.size(), kDatagramChecksumOffset));
  if (d.size() > skip_end) crc = crc32_z(crc, d.data() + skip_end, d.size() - skip_end);
  return static_cast<uint32_t>(crc);
}

bool SealDatagram(const DatagramHeader& h, std::span<uint8_t> datagram) {
  if (datagram.size() < kDatagramHeaderBytes || datagram.size() > kMaxDatagramBytes) return false;
  ByteWriter w(datagram.first(kDatagramHeaderBytes));
  uint8_t magic0 = kDatagramMagic0, magic1 = kDatagramMagic1, version = kDatagramVersion;
  uint8_t type = static_cast<uint8_t>(h.type);
  uint32_t checksum_placeholder = 0;
  uint16_t seq = h.sequence, ack = h.ack;
  uint32_t bits = h.ack_bits;
  if (!(w.Uint<uint8_t>(magic0, 0, 255) && w.Uint<uint8_t>(magic1, 0, 255) &&
        w.Uint<uint8_t>(version, 0, 255) && w.Uint<uint8_t>(type, 1, 4) &&
        w.Uint<uint32_t>(checksum_placeholder, 0, 0) && w.Uint<uint16_t>(seq, 0, 0xFFFF) &&
        w.Uint<uint16_t>(ack, 0, 0xFFFF) && w.Uint<uint32_t>(bits, 0, 0xFFFFFFFFu))) {
    return false;
  }
  return StampDatagramChecksum(datagram);
}

bool StampDatagramChecksum(std::span<uint8_t> datagram) {
  if (datagram.size() < kDatagramHeaderBytes || datagram.size() > kMaxDatagramBytes) return false;
  uint32_t checksum = DatagramChecksum(datagram);
  ByteWriter w(datagram.subspan(kDatagramChecksumOffset, 4));
  return w.Uint<uint32_t>(checksum, 0, 0xFFFFFFFFu);
}

WireError ReadDatagram(std::span<const uint8_t> d, DatagramHeader& header,
                       std::span<const uint8_t>& payload) {
  if (d.size() > kMaxDatagramBytes) return WireError::kTooLarge;
  if (d.size() < kDatagramHeaderBytes) return WireError::kTruncated;
  if (d[0] != kDatagramMagic0 || d[1] != kDatagramMagic1) return WireError::kBadMagic;
  if (d[2] != kDatagramVersion) return WireError::kUnsupportedVersion;
  ByteReader r(d.subspan(kDatagramChecksumOffset, kDatagramHeaderBytes - kDatagramChecksumOffset));
  uint32_t checksum = 0;
  r.Uint<uint32_t>(checksum, 0, 0xFFFFFFFFu);
  // Before any other field is believed: a damaged type byte is a damaged datagram.
  if (checksum != DatagramChecksum(d)) return WireError::kBadChecksum;
  if (d[3] < 1 || d[3] > 4) return WireError::kUnknownType;
  DatagramHeader h;
  h.type = static_cast<DatagramType>(d[3]);
  r.Uint<uint16_t>(h.sequence, 0, 0xFFFF);
  r.Uint<uint16_t>(h.ack, 0, 0xFFFF);
  r.Uint<uint32_t>(h.ack_bits, 0, 0xFFFFFFFFu);
  header = h;
  payload = d.subspan(kDatagramHeaderBytes);
  return WireError::kNone;
}

size_t WriteBind(const DatagramBind& bind, std::span<uint8_t> payload) {
  const size_t size = kMinBindBytes - kDatagramHeaderBytes;
  if (payload.size() < size) return 0;
  ByteWriter w(payload.first(size));
  uint64_t id = bind.session_id;
  UdpCookie cookie = bind.cookie;
  w.Uint<uint64_t>(id, 0, UINT64_MAX);
  w.Fixed(cookie);
  const uint8_t zeros[64] = {};
  w.Raw(zeros, size - w.size());
  return w.error() == WireError::kNone ? size : 0;
}

WireError ReadBind(std::span<const uint8_t> payload, DatagramBind& bind) {
  if (payload.size() != kMinBindBytes - kDatagramHeaderBytes) {
    return payload.size() < kMinBindBytes - kDatagramHeaderBytes ? WireError::kTruncated
                                                                 : WireError::kTrailingBytes;
  }
  ByteReader r(payload);
  DatagramBind b;
  r.Uint<uint64_t>(b.session_id, 0, UINT64_MAX);
  r.Fixed(b.cookie);
  for (size_t i = r.position(); i < payload.size(); ++i) {
    if (payload[i] != 0) return WireError::kBadPadding;
  }
  bind = b;
  return WireError::kNone;
}

size_t WriteBindAck(const DatagramBindAck& ack, std::span<uint8_t> payload) {
  ByteWriter w(payload);
  uint64_t id = ack.session_id;
  UdpCookie token = ack.address_token;
  return w.Uint<uint64_t>(id, 0, UINT64_MAX) && w.Fixed(token) ? w.size() : 0;
}

WireError ReadBindAck(std::span<const uint8_t> payload, DatagramBindAck& ack) {
  ByteReader r(payload);
  DatagramBindAck a;
  if (!r.Uint<uint64_t>(a.session_id, 0, UINT64_MAX) || !r.Fixed(a.address_token)) {
    return r.error();
  }
  if (r.remaining() != 0) return WireError::kTrailingBytes;
  ack = a;
  return WireError::kNone;
}

size_t WriteFrameAck(const DatagramFrameAck& ack, std::span<uint8_t> payload) {
  ByteWriter w(payload);
  DatagramFrameAck a = ack;
  size_t n = a.acks.size();
  if (!w.Fixed(a.cookie) || !w.Count(n, kMaxDatagramAcks, 8)) return 0;
  for (FrameAckEntry& e : a.acks) {
    if (!w.Uint<uint32_t>(e.entity_id, 0, 0xFFFFFFFFu) ||
        !w.Uint<uint32_t>(e.tick, 0, 0xFFFFFFFFu)) {
      return 0;
    }
  }
  return w.size();
}

WireError ReadFrameAck(std::span<const uint8_t> payload, DatagramFrameAck& ack) {
  ByteReader r(payload);
  DatagramFrameAck a;
  size_t n = 0;
  if (!r.Fixed(a.cookie) || !r.Count(n, kMaxDatagramAcks, 8)) return r.error();
  a.acks.resize(n);
  for (FrameAckEntry& e : a.acks) {
    r.Uint<uint32_t>(e.entity_id, 0, 0xFFFFFFFFu);
    r.Uint<uint32_t>(e.tick, 0, 0xFFFFFFFFu);
  }
  if (r.error() != WireError::kNone) return r.error();
  if (r.remaining() != 0) return WireError::kTrailingBytes;
  ack = std::move(a);
  return WireError::kNone;
}

bool SequenceWindow::IsNew(uint16_t sequence) const {
  if (!any_) return true;
  const int d = static_cast<int16_t>(static_cast<uint16_t>(sequence - newest_));
  if (d > 0) return true;
  if (d == 0) return false;
  const int back = -d - 1;
  return back < 64 && ((mask_ >> back) & 1u) == 0;
}

bool SequenceWindow::Accept(uint16_t sequence) {
  if (!any_) {
    any_ = true;
    newest_ = sequence;
    mask_ = 0;
    return true;
  }
  const int d = static_cast<int16_t>(static_cast<uint16_t>(sequence - newest_));
  if (d > kMaxSequenceJump || d < -kMaxSequenceJump) {
    // Far from the window: believe it only when a second datagram lands just after it.
    const int from_candidate =
        static_cast<int16_t>(static_cast<uint16_t>(sequence - far_candidate_));
    if (far_pending_ && from_candidate > 0 && from_candidate <= 8) {
      far_pending_ = false;
      newest_ = sequence;
      mask_ = 0;
      return true;
    }
    far_pending_ = true;
    far_candidate_ = sequence;
    return false;
  }
  if (d > 0) {
    mask_ = (d >= 64 ? 0 : mask_ << d) | (d <= 64 ? uint64_t{1} << (d - 1) : 0);
    newest_ = sequence;
    return true;
  }
  if (d == 0) return false;
  const int back = -d - 1;
  if (back >= 64 || ((mask_ >> back) & 1u) != 0) return false;
  mask_ |= uint64_t{1} << back;
  return true;
}

}  // namespace posecast::protocol
