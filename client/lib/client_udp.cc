// The client's UDP half (PROTOCOL.md §8): the address proof (Bind until the daemon's
// BindAnswer), datagram acknowledgements, and frames arriving in datagrams.
#include <array>

#include "client/lib/client.h"
#include "protocol/frame.h"
#include "protocol/message_serialize.h"

namespace posecast::client {

using protocol::MessageType;
using protocol::MessageView;
using protocol::WireError;

void Client::SendUdp(std::span<const uint8_t> datagram) {
  if (datagram_sender) {
    datagram_sender(datagram);
  } else {
    udp_.Send(datagram);
  }
}

void Client::BeginUdpBind() {
  udp_state_ = UdpState::kBinding;
  std::array<uint8_t, protocol::kMinBindBytes> out{};
  protocol::DatagramHeader h;
  h.type = protocol::DatagramType::kBind;
  h.sequence = tx_sequence_++;
  protocol::DatagramBind bind{session_id_, cookie_};
  const size_t n =
      protocol::WriteBind(bind, std::span<uint8_t>(out).subspan(protocol::kDatagramHeaderBytes));
  const std::span<uint8_t> datagram(out.data(), protocol::kDatagramHeaderBytes + n);
  if (n == 0 || !protocol::SealDatagram(h, datagram)) return;
  SendUdp(datagram);
  next_bind_ns_ = clock_->NowNs() + 100'000'000;
}

// Sends ack_.acks (frame acks of completed compact poses) in frame_ack datagrams of ≤ 64 each;
// with none, one empty frame_ack (the keep-alive that also proves the address).
void Client::SendUdpAcks() {
  size_t at = 0;
  do {
    const size_t n = std::min(protocol::kMaxDatagramAcks, ack_.acks.size() - at);
    udp_ack_.cookie = address_token_;
    udp_ack_.acks.assign(ack_.acks.begin() + static_cast<long>(at),
                         ack_.acks.begin() + static_cast<long>(at + n));
    std::array<uint8_t, protocol::kDatagramHeaderBytes + 18 + 8 * protocol::kMaxDatagramAcks> out{};
    protocol::DatagramHeader h;
    h.type = protocol::DatagramType::kFrameAck;
    h.sequence = tx_sequence_++;
    h.ack = rx_window_.newest();
    h.ack_bits = rx_window_.ack_bits();
    const size_t size = protocol::WriteFrameAck(
        udp_ack_, std::span<uint8_t>(out).subspan(protocol::kDatagramHeaderBytes));
    const std::span<uint8_t> datagram(out.data(), protocol::kDatagramHeaderBytes + size);
    if (size == 0 || !protocol::SealDatagram(h, datagram)) return;
    SendUdp(datagram);
    ++udp_stats_.acks_sent;
    at += n;
  } while (at < ack_.acks.size());
  next_keepalive_ns_ = clock_->NowNs() + int64_t{options_.keepalive_ms} * 1'000'000;
}

void Client::ServiceUdp() {
  const int64_t now = clock_->NowNs();
  if (udp_state_ == UdpState::kBinding && now >= next_bind_ns_) BeginUdpBind();
  if (udp_state_ == UdpState::kBound && now >= next_keepalive_ns_) {
    ack_.acks.clear();
    SendUdpAcks();
  }
}

void Client::DrainUdp() {
  while (udp_.open()) {
    const int n = udp_.Receive(datagram_buffer_);
    if (n < 0) break;
    HandleDatagram(std::span<const uint8_t>(datagram_buffer_.data(), static_cast<size_t>(n)));
  }
}

bool Client::HandleDatagram(std::span<const uint8_t> datagram) {
  ++udp_stats_.datagrams;
  udp_stats_.bytes += datagram.size();
  protocol::DatagramHeader header;
  std::span<const uint8_t> payload;
  if (const WireError err = protocol::ReadDatagram(datagram, header, payload);
      err != WireError::kNone) {
    ++udp_stats_.rejected;
    udp_stats_.damaged += err == WireError::kBadChecksum;
    return false;
  }
  if (!rx_window_.IsNew(header.sequence)) {
    ++udp_stats_.replayed;
    return false;
  }
  if (header.type == protocol::DatagramType::kBindAck) {
    protocol::DatagramBindAck ack;
    if (udp_state_ == UdpState::kOff || protocol::ReadBindAck(payload, ack) != WireError::kNone ||
        ack.session_id != session_id_) {
      ++udp_stats_.rejected;
      return false;
    }
    rx_window_.Accept(header.sequence);
    address_token_ = ack.address_token;
    udp_state_ = UdpState::kBound;
    ack_.acks.clear();
    SendUdpAcks();  // proves the address at once
    return true;
  }
  protocol::FrameView frame;
  if (header.type != protocol::DatagramType::kFrame || udp_state_ != UdpState::kBound ||
      protocol::ReadFrame(payload, frame) != WireError::kNone || frame.block_count == 0) {
    ++udp_stats_.rejected;
    return false;
  }
  if (!rx_window_.Accept(header.sequence)) {
    ++udp_stats_.replayed;
    return false;
  }
  AcceptFrame(payload, datagram.size());
  if (!ack_.acks.empty()) SendUdpAcks();
  return true;
}

}  // namespace posecast::client
