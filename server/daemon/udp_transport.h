// posecastd's UDP side (PROTOCOL.md §8): one datagram socket on the TCP listen port, on the I/O
// thread. UdpCore holds the rules and no socket (tests drive it on simulated time):
//   - cookies: HelloAnswer.udp_cookie = expiry (u32 s) + HMAC-SHA256(secret, session, expiry)
//     truncated to 12 bytes; the secret is random per daemon run. A bind must carry a live
//     session's unexpired cookie.
//   - address validation: a valid bind from address A is answered (bind_ack, smaller than the
//     bind) with an address token HMAC(secret, session, A). A becomes the session's stream
//     address only when a frame_ack carrying that token arrives from A, so a bind with a spoofed
//     source never turns the daemon into an amplifier: before that proof an address receives at
//     most as many bytes as it sent (a per-address ledger), and frames only go to proven ones.
//   - unknown, malformed, replayed (per-session sequence window) or spoofed (wrong token, wrong
//     source) datagrams get no answer and change nothing.
//   - frames: the tick thread fills the session's UDP outbox with ready datagrams
//     (protocol/frame_sink.h); Flush() stamps sequence/ack/ack bits and sends them without blocking
//     (a full socket buffer drops the datagram: a newer frame supersedes it).
#pragma once

#include <asio.hpp>

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <unordered_map>

#include "protocol/datagram.h"
#include "server/daemon/outbox.h"

namespace posecast::daemon {

using UdpEndpoint = asio::ip::udp::endpoint;

// Keyed hashes of the cookie and the address token.
class UdpKeys {
 public:
  UdpKeys();  // random secret
  explicit UdpKeys(const std::array<uint8_t, 32>& secret) : secret_(secret) {}
  protocol::UdpCookie IssueCookie(uint64_t session_id, uint32_t expiry_s) const;
  // True when the cookie is this daemon's for the session and now_s < its expiry.
  bool CheckCookie(uint64_t session_id, const protocol::UdpCookie& cookie, uint32_t now_s) const;
  protocol::UdpCookie AddressToken(uint64_t session_id, const UdpEndpoint& address) const;

 private:
  std::array<uint8_t, 32> secret_{};
};

// Constant-time comparison of two cookies or tokens.
bool SameCookie(const protocol::UdpCookie& a, const protocol::UdpCookie& b);

// Where UdpCore's datagrams go. False: not sent (socket buffer full), the datagram is dropped.
class DatagramSink {
 public:
  static constexpr size_t kMaxBatch = 32;
  virtual ~DatagramSink() = default;
  virtual bool SendTo(const UdpEndpoint& to, std::span<const uint8_t> datagram) = 0;
  // Up to kMaxBatch datagrams to one address, in order; returns how many were sent (the first
  // ones; the rest are dropped). This default sends one at a time and stops at the first refusal.
  virtual size_t SendBatch(const UdpEndpoint& to, std::span<const std::span<const uint8_t>> datagrams);
};

struct UdpCounters {
  std::atomic<uint64_t> received{0}, received_bytes{0};
  std::atomic<uint64_t> rejected_malformed{0};  // failed §9.1
  std::atomic<uint64_t> rejected_damaged{0};    // checksum mismatch (also counted as malformed)
  std::atomic<uint64_t> rejected_unknown{0};    // bad cookie / unknown session / unbound source
  std::atomic<uint64_t> rejected_replay{0};     // sequence already seen or too old
  std::atomic<uint64_t> rejected_spoofed{0};    // wrong address token for that source
  std::atomic<uint64_t> binds{0}, bind_acks{0}, bind_acks_withheld{0}, addresses_proven{0};
  std::atomic<uint64_t> datagrams_sent{0}, bytes_sent{0}, send_dropped{0};
  std::atomic<uint64_t> frames_unsent{0};       // frames for sessions without a proven address
  std::atomic<uint64_t> peer_acked{0};          // our datagrams the peers acknowledged (header)
};

class UdpCore {
 public:
  struct Options {
    int64_t cookie_lifetime_ns = 60'000'000'000;  // a bind must come this soon after hello
    int64_t silence_timeout_ns = 3'000'000'000;   // no frame_ack this long: stop streaming
    size_t max_ledger_addresses = 4096;           // unproven addresses tracked
  };
  UdpCore(UdpKeys keys, Options options);

  // Session lifecycle (I/O thread). Register at hello: returns the session's cookie.
  protocol::UdpCookie Register(uint64_t session_id, int64_t now_ns);
  // A UDP Subscribe: frames for this session come from this outbox.
  void SetOutbox(uint64_t session_id, std::shared_ptr<Outbox> outbox);
  void Unregister(uint64_t session_id);

  // One datagram received from `from` (answers, if any, through sink).
  void OnDatagram(const UdpEndpoint& from, std::span<const uint8_t> bytes, int64_t now_ns,
                  DatagramSink& sink);
  // Sends every queued frame datagram of every session with a proven, live address (records
  // written by protocol::DatagramFrameSink; sealed here).
  void Flush(int64_t now_ns, DatagramSink& sink);
  // After the last datagram of a slot went to the socket (tick-start-to-wire measurement).
  std::function<void(const Outbox::Slot& slot)> on_slot_sent;

  // Tests and metrics.
  bool IsProven(uint64_t session_id, UdpEndpoint* address = nullptr) const;
  // Bytes sent to / received from an address not (yet) proven; 0/0 when unknown.
  void Ledger(const UdpEndpoint& address, uint64_t* received, uint64_t* sent) const;
  const UdpCounters& counters() const { return counters_; }
  std::string MetricsText() const;

 private:
  struct Peer {
    uint64_t session_id = 0;
    protocol::UdpCookie cookie{};
    std::shared_ptr<Outbox> outbox;
    bool proven = false;
    UdpEndpoint address;  // proven stream address
    bool pending = false;
    UdpEndpoint pending_address;
    protocol::SequenceWindow received;  // from the proven address
    uint16_t next_sequence = 0;
    int64_t last_heard_ns = 0;
  };
  struct LedgerEntry {
    uint64_t received = 0, sent = 0;
    int64_t last_ns = 0;
  };
  bool SendUnproven(const UdpEndpoint& to, std::span<const uint8_t> datagram, DatagramSink& sink);
  void OnBind(const UdpEndpoint& from, std::span<const uint8_t> payload, int64_t now_ns,
              DatagramSink& sink);
  void OnFrameAck(const UdpEndpoint& from, const protocol::DatagramHeader& header,
                  std::span<const uint8_t> payload, int64_t now_ns);

  UdpKeys keys_;
  Options options_;
  std::unordered_map<uint64_t, Peer> peers_;
  std::map<UdpEndpoint, uint64_t> by_address_;  // proven and pending addresses -> session
  std::map<UdpEndpoint, LedgerEntry> ledger_;
  protocol::DatagramFrameAck ack_scratch_;
  std::array<std::span<const uint8_t>, DatagramSink::kMaxBatch> batch_{};  // one slot's datagrams
  UdpCounters counters_;
};

// The socket around UdpCore: async receive on the I/O context, non-blocking sends.
class UdpTransport final : public DatagramSink {
 public:
  UdpTransport(asio::io_context& io, UdpCore::Options options = {});
  // Binds to the TCP listener's address and port. False with *error.
  bool Open(const asio::ip::address& address, uint16_t port, std::string* error);
  void Close();
  uint16_t port() const { return port_; }
  UdpCore& core() { return core_; }
  void Flush(int64_t now_ns) { core_.Flush(now_ns, *this); }
  bool SendTo(const UdpEndpoint& to, std::span<const uint8_t> datagram) override;
  // One sendmmsg(2) for the whole batch: a viewer's datagrams of a tick cost one system call.
  size_t SendBatch(const UdpEndpoint& to, std::span<const std::span<const uint8_t>> datagrams) override;
  // Clock for received datagrams (the daemon's clock).
  void set_clock(std::function<int64_t()> now) { now_ = std::move(now); }

 private:
  void Receive();
  // Reads what the socket holds, kReceiveBatch datagrams per recvmmsg(2): a tick's
  // acknowledgements from every viewer cost a few system calls, not one each.
  void Drain();

  static constexpr size_t kReceiveBatch = 32;
  static constexpr size_t kReceiveBytes = 2048;  // larger datagrams arrive truncated: malformed
  asio::ip::udp::socket socket_;
  UdpCore core_;
  uint16_t port_ = 0;
  std::array<std::array<uint8_t, kReceiveBytes>, kReceiveBatch> buffers_{};
  std::array<UdpEndpoint, kReceiveBatch> from_{};
  std::function<int64_t()> now_;
};

}  // namespace posecast::daemon
