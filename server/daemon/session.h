// One TCP connection (Asio's http/server connection and chat_server shape): it owns its socket,
// a fixed read buffer parsed incrementally (complete, need more, malformed), a bounded queue of
// control replies, and its frame Outbox shared with the tick thread. One async_write in flight;
// every completion checks stopped(). Protocol violations end the session with a logged reason.
#pragma once

#include <asio.hpp>

#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "protocol/messages.h"
#include "server/daemon/outbox.h"

namespace posecast::daemon {

class Server;
struct Catalog;
struct CatalogEntity;

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(Server& server, asio::ip::tcp::socket socket, uint64_t id);
  void Start();
  // Ends the session at once (idempotent): closes the socket, tells the engine, logs `reason`.
  void Stop(const std::string& reason);
  // Sends an Error then closes once it is written (bounded by the write stall timeout).
  void Fail(protocol::ErrorCode code, const std::string& text, const std::string& reason);
  // Starts a write if frames or replies are waiting (I/O thread).
  void KickWrite();
  // Queues an already framed message (Events of a UDP subscription). Dropped, not fatal, when
  // the control queue is over its byte limit (the caller may be iterating the UDP peers).
  void SendMessageBytes(std::span<const uint8_t> message);
  bool stopped() const { return stopped_; }
  uint64_t id() const { return id_; }
  const std::string& peer() const { return peer_; }
  bool subscribed() const { return subscribed_; }

 private:
  void DoRead();
  void OnBytes(size_t n);
  bool Handle(const protocol::MessageView& view);
  bool HandleHello(const protocol::MessageView& view);
  template <class M>
  void Reply(const M& message);
  void ReplyError(uint32_t request_id, protocol::ErrorCode code, const std::string& text);
  void ReplyOk(uint32_t request_id);
  // Counts a control request; a viewer is answered not_authorized ("viewers cannot `what`").
  bool MayControl(uint32_t request_id, const char* what);
  // The entity a request names, or null after answering unknown_entity.
  const CatalogEntity* EntityOrReply(const Catalog& catalog, uint32_t request_id,
                                     uint32_t entity_id);
  void DoWrite();
  void ArmWatchdog();
  bool TakeToken();

  Server& server_;
  asio::ip::tcp::socket socket_;
  uint64_t id_;
  std::string peer_;
  std::vector<uint8_t> read_buffer_;
  size_t buffered_ = 0;
  std::deque<std::vector<uint8_t>> control_;
  size_t control_bytes_ = 0;
  std::shared_ptr<Outbox> outbox_;
  std::shared_ptr<Outbox> udp_outbox_;  // frames of a transport=udp subscription
  Outbox::Slot* writing_slot_ = nullptr;
  bool writing_ = false;
  int64_t write_started_ns_ = 0;
  bool stopped_ = false;
  bool closing_ = false;
  std::string close_reason_;
  bool hello_done_ = false;
  bool controller_ = false;
  bool subscribed_ = false;
  int64_t started_ns_ = 0;
  double tokens_ = 0;
  int64_t refill_ns_ = 0;
  asio::steady_timer watchdog_;
};

}  // namespace posecast::daemon
