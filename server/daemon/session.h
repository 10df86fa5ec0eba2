// One TCP connection (Asio's http/server connection and chat_server shape): it owns its socket,
// a fixed read buffer parsed incrementally (complete, need more, malformed), a bounded queue of
// control replies, and its frame Outboxes shared with the tick thread. One async_write in
// flight; every completion checks stopped(). Protocol violations end the session with a logged
// reason. Requests are answered by the handlers of their message family (session_handlers.h),
// which receive only what they need (SessionServices), never the whole server.
#pragma once

#include <asio.hpp>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "protocol/messages.h"
#include "server/daemon/admission.h"
#include "server/daemon/clock.h"
#include "server/daemon/config.h"
#include "server/daemon/engine.h"
#include "server/daemon/log.h"
#include "server/daemon/outbox.h"
#include "server/daemon/server_counters.h"
#include "server/daemon/udp_transport.h"

namespace posecast::daemon {

// What sessions use of the daemon.
struct SessionServices {
  Engine& engine;
  LogRing& log;
  Clock& clock;
  const Limits& limits;
  ServerCounters& counters;
  const Admission& admission;
  UdpTransport* udp = nullptr;            // null: no UDP socket
  std::optional<HostPort> advertise_udp;  // the UDP endpoint HelloAnswer names, when set
  std::function<size_t()> session_count;
  // A session ended (the server drops it from its set) / a frame slot went to the socket.
  std::function<void(uint64_t session_id, const std::string& reason)> on_closed;
  std::function<void(const Outbox::Slot& slot)> on_frame_written;
};

// What a handler may do to the session it serves.
class Peer {
 public:
  virtual ~Peer() = default;
  // Queues an encoded (framed) message for the client.
  virtual void Send(std::vector<uint8_t> message) = 0;
  // Sends an Error, then closes once it is written.
  virtual void Fail(protocol::ErrorCode code, const std::string& text,
                    const std::string& reason) = 0;
};

// A session's streams, as the Subscribe handlers set them up.
struct SessionStreams {
  std::shared_ptr<Outbox> tcp;  // frames of a TCP stream, and every Events message
  std::shared_ptr<Outbox> udp;  // frames of a UDP stream (made on the first UDP Subscribe)
  bool subscribed = false;
};

class Session final : public Peer, public std::enable_shared_from_this<Session> {
 public:
  Session(SessionServices& services, asio::ip::tcp::socket socket, uint64_t id);
  void Start();
  // Ends the session at once (idempotent): closes the socket, tells the engine, logs `reason`.
  void Stop(const std::string& reason);
  // Sends an Error then closes once it is written (bounded by the write stall timeout).
  void Fail(protocol::ErrorCode code, const std::string& text, const std::string& reason) override;
  void Send(std::vector<uint8_t> message) override;
  // Starts a write if frames or replies are waiting (I/O thread).
  void KickWrite();
  bool stopped() const { return stopped_; }
  uint64_t id() const { return id_; }
  const std::string& peer() const { return peer_; }
  bool subscribed() const { return streams_.subscribed; }

 private:
  void DoRead();
  void OnBytes(size_t n);
  bool Handle(const protocol::MessageView& view);
  bool HandleHello(const protocol::MessageView& view);
  void DoWrite();
  void ArmWatchdog();
  bool TakeToken();

  SessionServices& services_;
  asio::ip::tcp::socket socket_;
  uint64_t id_;
  std::string peer_;
  asio::ip::tcp::endpoint local_;  // where the client reached us (HelloAnswer's UDP endpoint)
  std::vector<uint8_t> read_buffer_;
  size_t buffered_ = 0;
  std::deque<std::vector<uint8_t>> control_;
  size_t control_bytes_ = 0;
  SessionStreams streams_;
  Outbox::Slot* writing_slot_ = nullptr;
  bool writing_ = false;
  int64_t write_started_ns_ = 0;
  bool stopped_ = false;
  bool closing_ = false;
  std::string close_reason_;
  bool hello_done_ = false;
  bool controller_ = false;
  int64_t started_ns_ = 0;
  double tokens_ = 0;
  int64_t refill_ns_ = 0;
  asio::steady_timer watchdog_;
};

}  // namespace posecast::daemon
