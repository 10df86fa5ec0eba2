#include "server/daemon/udp_transport.h"

#include <sys/socket.h>
#include <sys/uio.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <random>
#include <sstream>

#include "protocol/crypto.h"
#include "protocol/frame_sink.h"

namespace posecast::daemon {

using protocol::DatagramType;
using protocol::UdpCookie;
using protocol::WireError;

namespace {

constexpr uint8_t kCookieLabel = 'C', kTokenLabel = 'A';

void PutU64(uint8_t* out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out[i] = static_cast<uint8_t>(v >> (8 * i));
}

}  // namespace

bool SameCookie(const UdpCookie& a, const UdpCookie& b) {
  uint8_t diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<uint8_t>(a[i] ^ b[i]);
  return diff == 0;
}

UdpKeys::UdpKeys() {
  std::random_device device;
  for (size_t i = 0; i < secret_.size(); i += 4) {
    const uint32_t r = device();
    for (size_t k = 0; k < 4; ++k) secret_[i + k] = static_cast<uint8_t>(r >> (8 * k));
  }
}

UdpCookie UdpKeys::IssueCookie(uint64_t session_id, uint32_t expiry_s) const {
  uint8_t message[13];
  message[0] = kCookieLabel;
  PutU64(message + 1, session_id);
  for (int i = 0; i < 4; ++i) message[9 + i] = static_cast<uint8_t>(expiry_s >> (8 * i));
  const std::array<uint8_t, 32> mac = protocol::HmacSha256(secret_, message);
  UdpCookie cookie{};
  std::memcpy(cookie.data(), message + 9, 4);
  std::memcpy(cookie.data() + 4, mac.data(), 12);
  return cookie;
}

bool UdpKeys::CheckCookie(uint64_t session_id, const UdpCookie& cookie, uint32_t now_s) const {
  uint32_t expiry = 0;
  for (int i = 0; i < 4; ++i) expiry |= static_cast<uint32_t>(cookie[static_cast<size_t>(i)]) << (8 * i);
  const bool fresh = now_s < expiry;
  return SameCookie(IssueCookie(session_id, expiry), cookie) && fresh;
}

UdpCookie UdpKeys::AddressToken(uint64_t session_id, const UdpEndpoint& address) const {
  uint8_t message[1 + 8 + 16 + 2 + 1] = {};
  message[0] = kTokenLabel;
  PutU64(message + 1, session_id);
  const asio::ip::address ip = address.address();
  if (ip.is_v4()) {
    const auto b = ip.to_v4().to_bytes();
    std::memcpy(message + 9, b.data(), b.size());
    message[27] = 4;
  } else {
    const auto b = ip.to_v6().to_bytes();
    std::memcpy(message + 9, b.data(), b.size());
    message[27] = 6;
  }
  message[25] = static_cast<uint8_t>(address.port() & 0xFF);
  message[26] = static_cast<uint8_t>(address.port() >> 8);
  const std::array<uint8_t, 32> mac = protocol::HmacSha256(secret_, message);
  UdpCookie token{};
  std::memcpy(token.data(), mac.data(), token.size());
  return token;
}

UdpCore::UdpCore(UdpKeys keys, Options options) : keys_(keys), options_(options) {
  ack_scratch_.acks.reserve(protocol::kMaxDatagramAcks);
}

UdpCookie UdpCore::Register(uint64_t session_id, int64_t now_ns) {
  Peer& peer = peers_[session_id];
  peer.session_id = session_id;
  const int64_t expiry_s = (now_ns + options_.cookie_lifetime_ns) / 1'000'000'000 + 1;
  peer.cookie = keys_.IssueCookie(session_id, static_cast<uint32_t>(std::clamp<int64_t>(expiry_s, 1, UINT32_MAX)));
  return peer.cookie;
}

void UdpCore::SetOutbox(uint64_t session_id, std::shared_ptr<Outbox> outbox) {
  const auto it = peers_.find(session_id);
  if (it != peers_.end()) it->second.outbox = std::move(outbox);
}

void UdpCore::Unregister(uint64_t session_id) {
  const auto it = peers_.find(session_id);
  if (it == peers_.end()) return;
  if (it->second.proven) by_address_.erase(it->second.address);
  if (it->second.pending) by_address_.erase(it->second.pending_address);
  peers_.erase(it);
}

bool UdpCore::IsProven(uint64_t session_id, UdpEndpoint* address) const {
  const auto it = peers_.find(session_id);
  if (it == peers_.end() || !it->second.proven) return false;
  if (address != nullptr) *address = it->second.address;
  return true;
}

void UdpCore::Ledger(const UdpEndpoint& address, uint64_t* received, uint64_t* sent) const {
  const auto it = ledger_.find(address);
  *received = it == ledger_.end() ? 0 : it->second.received;
  *sent = it == ledger_.end() ? 0 : it->second.sent;
}

bool UdpCore::SendUnproven(const UdpEndpoint& to, std::span<const uint8_t> datagram,
                           DatagramSink& sink) {
  const auto it = ledger_.find(to);
  if (it == ledger_.end() || it->second.sent + datagram.size() > it->second.received) {
    counters_.bind_acks_withheld.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  if (!sink.SendTo(to, datagram)) {
    counters_.send_dropped.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  it->second.sent += datagram.size();
  counters_.datagrams_sent.fetch_add(1, std::memory_order_relaxed);
  counters_.bytes_sent.fetch_add(datagram.size(), std::memory_order_relaxed);
  return true;
}

void UdpCore::OnDatagram(const UdpEndpoint& from, std::span<const uint8_t> bytes, int64_t now_ns,
                         DatagramSink& sink) {
  counters_.received.fetch_add(1, std::memory_order_relaxed);
  counters_.received_bytes.fetch_add(bytes.size(), std::memory_order_relaxed);
  // Every byte an address sends counts toward what it may receive before it is proven.
  if (const auto it = ledger_.find(from); it != ledger_.end()) {
    it->second.received += bytes.size();
    it->second.last_ns = now_ns;
  }
  protocol::DatagramHeader header;
  std::span<const uint8_t> payload;
  if (const WireError err = protocol::ReadDatagram(bytes, header, payload); err != WireError::kNone) {
    counters_.rejected_malformed.fetch_add(1, std::memory_order_relaxed);
    if (err == WireError::kBadChecksum) counters_.rejected_damaged.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  switch (header.type) {
    case DatagramType::kBind:
      OnBind(from, payload, now_ns, sink);
      return;
    case DatagramType::kFrameAck:
      OnFrameAck(from, header, payload, now_ns);
      return;
    default:  // server-to-client types from a client
      counters_.rejected_malformed.fetch_add(1, std::memory_order_relaxed);
      return;
  }
}

void UdpCore::OnBind(const UdpEndpoint& from, std::span<const uint8_t> payload, int64_t now_ns,
                     DatagramSink& sink) {
  protocol::DatagramBind bind;
  if (protocol::ReadBind(payload, bind) != WireError::kNone) {
    counters_.rejected_malformed.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const auto it = peers_.find(bind.session_id);
  const uint32_t now_s = static_cast<uint32_t>(std::max<int64_t>(0, now_ns / 1'000'000'000));
  if (it == peers_.end() || !keys_.CheckCookie(bind.session_id, bind.cookie, now_s) ||
      !SameCookie(bind.cookie, it->second.cookie)) {
    counters_.rejected_unknown.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  counters_.binds.fetch_add(1, std::memory_order_relaxed);
  Peer& peer = it->second;
  const bool is_proven_address = peer.proven && peer.address == from;
  if (!is_proven_address) {
    // A new candidate address: recorded, not trusted. Another session's address is left alone.
    const auto owner = by_address_.find(from);
    if (owner != by_address_.end() && owner->second != peer.session_id) {
      counters_.rejected_unknown.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    if (peer.pending && peer.pending_address != from) by_address_.erase(peer.pending_address);
    peer.pending = true;
    peer.pending_address = from;
    by_address_[from] = peer.session_id;
    auto entry = ledger_.find(from);
    if (entry == ledger_.end()) {
      if (ledger_.size() >= options_.max_ledger_addresses) {
        for (auto e = ledger_.begin(); e != ledger_.end();) {
          e = now_ns - e->second.last_ns > 5'000'000'000 ? ledger_.erase(e) : std::next(e);
        }
      }
      if (ledger_.size() >= options_.max_ledger_addresses) return;  // flooded: answer nobody new
      entry = ledger_.emplace(from, LedgerEntry{payload.size() + protocol::kDatagramHeaderBytes, 0, now_ns}).first;
    }
  }
  std::array<uint8_t, 64> out{};
  protocol::DatagramHeader h;
  h.type = DatagramType::kBindAck;
  h.sequence = peer.next_sequence++;
  protocol::DatagramBindAck ack;
  ack.session_id = peer.session_id;
  ack.address_token = keys_.AddressToken(peer.session_id, from);
  const size_t n = protocol::WriteBindAck(ack, std::span<uint8_t>(out).subspan(protocol::kDatagramHeaderBytes));
  const std::span<uint8_t> datagram(out.data(), protocol::kDatagramHeaderBytes + n);
  if (n == 0 || !protocol::SealDatagram(h, datagram)) return;
  bool sent = false;
  if (is_proven_address) {
    sent = sink.SendTo(from, datagram);
    if (sent) {
      counters_.datagrams_sent.fetch_add(1, std::memory_order_relaxed);
      counters_.bytes_sent.fetch_add(datagram.size(), std::memory_order_relaxed);
    }
  } else {
    sent = SendUnproven(from, datagram, sink);
  }
  if (sent) counters_.bind_acks.fetch_add(1, std::memory_order_relaxed);
}

void UdpCore::OnFrameAck(const UdpEndpoint& from, const protocol::DatagramHeader& header,
                         std::span<const uint8_t> payload, int64_t now_ns) {
  if (protocol::ReadFrameAck(payload, ack_scratch_) != WireError::kNone) {
    counters_.rejected_malformed.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const auto owner = by_address_.find(from);
  if (owner == by_address_.end()) {
    counters_.rejected_unknown.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const auto it = peers_.find(owner->second);
  if (it == peers_.end()) {
    counters_.rejected_unknown.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  Peer& peer = it->second;
  if (!SameCookie(ack_scratch_.cookie, keys_.AddressToken(peer.session_id, from))) {
    counters_.rejected_spoofed.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const bool from_proven = peer.proven && peer.address == from;
  if (from_proven) {
    if (!peer.received.Accept(header.sequence)) {
      counters_.rejected_replay.fetch_add(1, std::memory_order_relaxed);
      return;
    }
  } else {
    // The token proves the sender receives at `from`: it becomes the stream address.
    if (peer.proven) by_address_.erase(peer.address);
    peer.proven = true;
    peer.address = from;
    peer.pending = false;
    peer.received.Reset();
    peer.received.Accept(header.sequence);
    ledger_.erase(from);
    counters_.addresses_proven.fetch_add(1, std::memory_order_relaxed);
  }
  peer.last_heard_ns = now_ns;
  if (peer.outbox != nullptr && !ack_scratch_.acks.empty()) peer.outbox->PushAcks(ack_scratch_.acks);
}

void UdpCore::Flush(int64_t now_ns, DatagramSink& sink) {
  for (auto& [id, peer] : peers_) {
    if (peer.outbox == nullptr) continue;
    const bool live = peer.proven && now_ns - peer.last_heard_ns <= options_.silence_timeout_ns;
    const UdpEndpoint to = peer.address;
    while (Outbox::Slot* slot = peer.outbox->TakeOldest()) {
      size_t offset = 0;
      std::span<uint8_t> datagram;
      bool unsent = false, sent_any = false;
      size_t batched = 0;
      const auto send_batch = [&] {
        if (batched == 0) return;
        const size_t sent = sink.SendBatch(to, std::span(batch_.data(), batched));
        size_t bytes = 0;
        for (size_t i = 0; i < sent; ++i) bytes += batch_[i].size();
        sent_any = sent_any || sent > 0;
        counters_.datagrams_sent.fetch_add(sent, std::memory_order_relaxed);
        counters_.bytes_sent.fetch_add(bytes, std::memory_order_relaxed);
        counters_.send_dropped.fetch_add(batched - sent, std::memory_order_relaxed);
        batched = 0;
      };
      const std::span<uint8_t> records(slot->data.data(), slot->size);
      while (protocol::NextDatagramRecord(records, offset, datagram)) {
        if (!live) {
          unsent = true;
          continue;
        }
        protocol::DatagramHeader h;
        h.type = DatagramType::kFrame;
        h.sequence = peer.next_sequence++;
        h.ack = peer.received.newest();
        h.ack_bits = peer.received.ack_bits();
        protocol::SealDatagram(h, datagram);
        batch_[batched++] = datagram;
        if (batched == batch_.size()) send_batch();
      }
      send_batch();
      if (unsent) counters_.frames_unsent.fetch_add(1, std::memory_order_relaxed);
      if (sent_any && on_slot_sent) on_slot_sent(*slot);
      peer.outbox->Release(slot);
    }
  }
}

std::string UdpCore::MetricsText() const {
  std::ostringstream out;
  auto metric = [&](const char* name, const char* help, uint64_t value) {
    out << "# HELP " << name << " " << help << "\n# TYPE " << name << " counter\n"
        << name << " " << value << "\n";
  };
  const UdpCounters& c = counters_;
  metric("posecast_udp_datagrams_received_total", "UDP datagrams received.", c.received.load());
  metric("posecast_udp_bytes_received_total", "UDP bytes received.", c.received_bytes.load());
  metric("posecast_udp_datagrams_sent_total", "UDP datagrams sent.", c.datagrams_sent.load());
  metric("posecast_udp_bytes_sent_total", "UDP bytes sent.", c.bytes_sent.load());
  metric("posecast_udp_send_dropped_total", "UDP datagrams dropped (socket buffer full).", c.send_dropped.load());
  out << "# HELP posecast_udp_rejected_total UDP datagrams dropped without an answer, by reason.\n"
         "# TYPE posecast_udp_rejected_total counter\n"
      << "posecast_udp_rejected_total{reason=\"malformed\"} " << c.rejected_malformed.load() << "\n"
      << "posecast_udp_rejected_total{reason=\"unknown\"} " << c.rejected_unknown.load() << "\n"
      << "posecast_udp_rejected_total{reason=\"replay\"} " << c.rejected_replay.load() << "\n"
      << "posecast_udp_rejected_total{reason=\"spoofed\"} " << c.rejected_spoofed.load() << "\n";
  metric("posecast_udp_damaged_total", "UDP datagrams whose checksum failed (among the malformed).", c.rejected_damaged.load());
  metric("posecast_udp_binds_total", "Valid UDP binds received.", c.binds.load());
  metric("posecast_udp_bind_acks_withheld_total", "Bind answers withheld by the amplification bound.", c.bind_acks_withheld.load());
  metric("posecast_udp_addresses_proven_total", "UDP addresses proven (address token echoed).", c.addresses_proven.load());
  metric("posecast_udp_frames_unsent_total", "Frames not sent: no proven, live UDP address.", c.frames_unsent.load());
  return out.str();
}

UdpTransport::UdpTransport(asio::io_context& io, UdpCore::Options options)
    : socket_(io), core_(UdpKeys(), options) {}

bool UdpTransport::Open(const asio::ip::address& address, uint16_t port, std::string* error) {
  std::error_code ec;
  const UdpEndpoint endpoint(address, port);
  socket_.open(endpoint.protocol(), ec);
  if (!ec) socket_.bind(endpoint, ec);
  if (!ec) socket_.non_blocking(true, ec);
  if (ec) {
    *error = ec.message();
    std::error_code ignored;
    socket_.close(ignored);
    return false;
  }
  port_ = socket_.local_endpoint(ec).port();
  Receive();
  return true;
}

void UdpTransport::Close() {
  std::error_code ec;
  socket_.close(ec);
}

size_t DatagramSink::SendBatch(const UdpEndpoint& to, std::span<const std::span<const uint8_t>> datagrams) {
  size_t sent = 0;
  while (sent < datagrams.size() && SendTo(to, datagrams[sent])) ++sent;
  return sent;
}

bool UdpTransport::SendTo(const UdpEndpoint& to, std::span<const uint8_t> datagram) {
  std::error_code ec;
  socket_.send_to(asio::buffer(datagram.data(), datagram.size()), to, 0, ec);
  return !ec;
}

size_t UdpTransport::SendBatch(const UdpEndpoint& to, std::span<const std::span<const uint8_t>> datagrams) {
  if (!socket_.is_open()) return 0;
  std::array<mmsghdr, kMaxBatch> messages{};
  std::array<iovec, kMaxBatch> parts{};
  const size_t n = std::min(datagrams.size(), kMaxBatch);
  for (size_t i = 0; i < n; ++i) {
    parts[i].iov_base = const_cast<uint8_t*>(datagrams[i].data());
    parts[i].iov_len = datagrams[i].size();
    messages[i].msg_hdr.msg_name = const_cast<void*>(static_cast<const void*>(to.data()));
    messages[i].msg_hdr.msg_namelen = static_cast<socklen_t>(to.size());
    messages[i].msg_hdr.msg_iov = &parts[i];
    messages[i].msg_hdr.msg_iovlen = 1;
  }
  int sent = 0;
  do {
    sent = ::sendmmsg(socket_.native_handle(), messages.data(), static_cast<unsigned>(n), MSG_DONTWAIT);
  } while (sent < 0 && errno == EINTR);
  return sent < 0 ? 0 : static_cast<size_t>(sent);
}

void UdpTransport::Receive() {
  socket_.async_wait(asio::socket_base::wait_read, [this](std::error_code ec) {
    if (ec == asio::error::operation_aborted || !socket_.is_open()) return;
    if (!ec) Drain();
    Receive();
  });
}

void UdpTransport::Drain() {
  std::array<mmsghdr, kReceiveBatch> messages{};
  std::array<iovec, kReceiveBatch> parts{};
  // Bounded, so that a flood cannot keep the I/O thread from its other work.
  for (int round = 0; round < 16; ++round) {
    for (size_t i = 0; i < kReceiveBatch; ++i) {
      parts[i].iov_base = buffers_[i].data();
      parts[i].iov_len = buffers_[i].size();
      messages[i].msg_hdr = msghdr{};
      messages[i].msg_hdr.msg_name = from_[i].data();
      messages[i].msg_hdr.msg_namelen = static_cast<socklen_t>(from_[i].capacity());
      messages[i].msg_hdr.msg_iov = &parts[i];
      messages[i].msg_hdr.msg_iovlen = 1;
    }
    int n = 0;
    do {
      n = ::recvmmsg(socket_.native_handle(), messages.data(), kReceiveBatch, MSG_DONTWAIT,
                     nullptr);
    } while (n < 0 && errno == EINTR);
    if (n <= 0) return;  // empty (EAGAIN) or an error the next wait reports
    const int64_t now = now_ ? now_() : 0;
    for (size_t i = 0; i < static_cast<size_t>(n); ++i) {
      from_[i].resize(messages[i].msg_hdr.msg_namelen);
      core_.OnDatagram(from_[i], std::span<const uint8_t>(buffers_[i].data(), messages[i].msg_len),
                       now, *this);
    }
    if (static_cast<size_t>(n) < kReceiveBatch) return;
  }
}

}  // namespace posecast::daemon
