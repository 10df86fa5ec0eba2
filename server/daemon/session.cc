#include "server/daemon/session.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "protocol/message_serialize.h"
#include "server/daemon/session_handlers.h"

namespace posecast::daemon {

using protocol::ErrorCode;
using protocol::MessageType;
using protocol::MessageView;
using protocol::WireError;

namespace {
constexpr size_t kReadChunk = 16384;
constexpr int64_t kWatchdogPeriodNs = 250'000'000;
}  // namespace

Session::Session(SessionServices& services, asio::ip::tcp::socket socket, uint64_t id)
    : services_(services), socket_(std::move(socket)), id_(id), watchdog_(socket_.get_executor()) {
  std::error_code ec;
  const auto endpoint = socket_.remote_endpoint(ec);
  peer_ = ec ? std::string("unknown")
             : endpoint.address().to_string() + ":" + std::to_string(endpoint.port());
  local_ = socket_.local_endpoint(ec);
  socket_.set_option(asio::ip::tcp::no_delay(true), ec);
  const Limits& limits = services_.limits;
  read_buffer_.resize(limits.max_message_bytes + protocol::kMessageHeaderBytes + kReadChunk);
  streams_.tcp = std::make_shared<Outbox>(limits.send_queue_frames, 4096);
  tokens_ = limits.message_burst;
}

void Session::Start() {
  started_ns_ = services_.clock.NowNs();
  refill_ns_ = started_ns_;
  ArmWatchdog();
  DoRead();
}

void Session::Stop(const std::string& reason) {
  if (stopped_) return;
  stopped_ = true;
  std::error_code ec;
  socket_.shutdown(asio::ip::tcp::socket::shutdown_both, ec);
  socket_.close(ec);
  watchdog_.cancel();
  Command c;
  c.kind = Command::Kind::kSessionClosed;
  c.session_id = id_;
  services_.engine.Push(std::move(c));
  if (services_.udp != nullptr) services_.udp->core().Unregister(id_);
  services_.on_closed(id_, reason);
}

void Session::Fail(ErrorCode code, const std::string& text, const std::string& reason) {
  if (stopped_ || closing_) return;
  protocol::Error e;
  e.code = code;
  e.text = text.substr(0, protocol::kMaxErrorTextBytes);
  Send(protocol::EncodeMessage(e));
  closing_ = true;
  close_reason_ = reason;
  services_.log.Printf("posecastd: warn session_error session=%llu peer=%s reason=%s detail=\"%s\"",
                       static_cast<unsigned long long>(id_), peer_.c_str(), reason.c_str(),
                       text.c_str());
  DoWrite();
}

void Session::ArmWatchdog() {
  watchdog_.expires_after(std::chrono::nanoseconds(kWatchdogPeriodNs));
  watchdog_.async_wait([self = shared_from_this()](std::error_code ec) {
    if (ec || self->stopped_) return;
    const int64_t now = self->services_.clock.NowNs();
    const Limits& limits = self->services_.limits;
    if (!self->hello_done_ && now - self->started_ns_ > limits.handshake_timeout_ns) {
      if (!self->closing_) {
        self->Fail(ErrorCode::kHandshakeTimeout, "no hello within the handshake timeout",
                   "handshake_timeout");
      } else {
        self->Stop("handshake_timeout");
      }
    }
    if (self->writing_ && now - self->write_started_ns_ > limits.write_stall_timeout_ns) {
      self->Stop("write_stall");  // the peer stopped reading
      return;
    }
    if (self->closing_ && now - self->started_ns_ > limits.handshake_timeout_ns * 2 &&
        !self->writing_) {
      self->Stop(self->close_reason_);
      return;
    }
    self->ArmWatchdog();
  });
}

void Session::DoRead() {
  if (stopped_) return;
  const size_t room = read_buffer_.size() - buffered_;
  socket_.async_read_some(asio::buffer(read_buffer_.data() + buffered_, room),
                          [self = shared_from_this()](std::error_code ec, size_t n) {
                            if (self->stopped_) return;
                            if (ec) {
                              // A client that closes (FIN, or a reset while we had nothing to say)
                              // is not an error.
                              const bool closed =
                                  ec == asio::error::eof || ec == asio::error::connection_reset;
                              self->Stop(closed ? "peer_closed" : "read_error");
                              return;
                            }
                            self->OnBytes(n);
                          });
}

bool Session::TakeToken() {
  const Limits& limits = services_.limits;
  const int64_t now = services_.clock.NowNs();
  tokens_ =
      std::min<double>(limits.message_burst, tokens_ + static_cast<double>(now - refill_ns_) *
                                                           1e-9 * limits.max_messages_per_second);
  refill_ns_ = now;
  if (tokens_ < 1.0) return false;
  tokens_ -= 1.0;
  return true;
}

void Session::OnBytes(size_t n) {
  buffered_ += n;
  size_t offset = 0;
  const uint32_t max_bytes = services_.limits.max_message_bytes;
  while (!stopped_ && !closing_) {
    MessageView view;
    size_t consumed = 0;
    WireError error = WireError::kNone;
    const auto status = protocol::ParseStreamMessage(
        std::span<const uint8_t>(read_buffer_.data() + offset, buffered_ - offset), max_bytes, view,
        consumed, error);
    if (status == protocol::ParseStatus::kNeedMore) break;
    if (status == protocol::ParseStatus::kMalformed) {
      services_.counters.decode_errors.fetch_add(1);
      Fail(ErrorCode::kMalformed, std::string("bad message frame: ") + protocol::ToString(error),
           error == WireError::kTooLarge ? "oversized_message" : "malformed_message");
      return;
    }
    services_.counters.messages_received.fetch_add(1);
    if (!TakeToken()) {
      Fail(ErrorCode::kLimitExceeded, "message rate limit exceeded", "rate_limit");
      return;
    }
    offset += consumed;
    if (!Handle(view)) return;
  }
  if (stopped_) return;
  if (offset > 0) {
    std::memmove(read_buffer_.data(), read_buffer_.data() + offset, buffered_ - offset);
    buffered_ -= offset;
  }
  if (!closing_) DoRead();
}

void Session::Send(std::vector<uint8_t> bytes) {
  if (stopped_) return;
  control_bytes_ += bytes.size();
  control_.push_back(std::move(bytes));
  if (control_bytes_ > services_.limits.send_queue_bytes) {
    Stop("send_queue_full");
    return;
  }
  DoWrite();
}

void Session::KickWrite() {
  if (!stopped_ && streams_.subscribed) DoWrite();
}

void Session::DoWrite() {
  if (stopped_ || writing_) return;
  const void* data = nullptr;
  size_t size = 0;
  if (!control_.empty()) {
    data = control_.front().data();
    size = control_.front().size();
  } else if (!closing_) {
    writing_slot_ = streams_.tcp->TakeOldest();
    if (writing_slot_ != nullptr) {
      data = writing_slot_->data.data();
      size = writing_slot_->size;
    }
  }
  if (data == nullptr) {
    if (closing_) Stop(close_reason_);
    return;
  }
  writing_ = true;
  write_started_ns_ = services_.clock.NowNs();
  asio::async_write(socket_, asio::buffer(data, size),
                    [self = shared_from_this()](std::error_code ec, size_t n) {
                      self->writing_ = false;
                      if (self->writing_slot_ != nullptr) {
                        if (!ec) self->services_.on_frame_written(*self->writing_slot_);
                        self->streams_.tcp->Release(self->writing_slot_);
                        self->writing_slot_ = nullptr;
                      } else if (!self->control_.empty()) {
                        self->control_bytes_ -= self->control_.front().size();
                        self->control_.pop_front();
                      }
                      if (self->stopped_) return;
                      if (ec) {
                        self->Stop("write_error");
                        return;
                      }
                      self->services_.counters.bytes_written.fetch_add(n);
                      self->DoWrite();
                    });
}

bool Session::HandleHello(const MessageView& view) {
  protocol::Hello hello;
  if (view.type != MessageType::kHello) {
    Fail(ErrorCode::kUnexpectedMessage,
         std::string("expected hello, got ") + protocol::ToString(view.type), "out_of_order");
    return false;
  }
  if (protocol::DecodeMessage(view, hello) != WireError::kNone) {
    services_.counters.decode_errors.fetch_add(1);
    Fail(ErrorCode::kMalformed, "hello does not decode", "malformed_message");
    return false;
  }
  if (hello.min_version > protocol::kProtocolVersion ||
      hello.max_version < protocol::kProtocolVersion || hello.min_version > hello.max_version) {
    Fail(ErrorCode::kUnsupportedVersion,
         "this daemon speaks protocol version " + std::to_string(protocol::kProtocolVersion) +
             " only",
         "unsupported_version");
    return false;
  }
  if (hello.role == protocol::Role::kController &&
      !services_.admission.IsControllerToken(hello.token)) {
    services_.counters.refused_control.fetch_add(1);
    Fail(ErrorCode::kNotAuthorized, "controller token refused", "bad_token");
    return false;
  }
  hello_done_ = true;
  controller_ = hello.role == protocol::Role::kController;
  protocol::HelloAnswer answer;
  answer.role = hello.role;
  answer.session_id = id_;
  answer.tick_rate_hz = static_cast<uint16_t>(services_.engine.tick_rate_hz());
  answer.current_tick = services_.engine.current_tick();
  answer.max_message_bytes = std::max<uint32_t>(1024, services_.limits.max_message_bytes);
  if (UdpTransport* udp = services_.udp) {
    // UDP shares the TCP port, so by default the client sends to where it reached us over TCP
    // (which also works through port maps and proxies that forward both protocols).
    if (services_.advertise_udp) {
      answer.udp_mode = protocol::UdpMode::kAdvertised;
      answer.udp_host = services_.advertise_udp->host;
      answer.udp_port = services_.advertise_udp->port;
    } else {
      answer.udp_mode = protocol::UdpMode::kSameAsTcp;
    }
    answer.udp_cookie = udp->core().Register(id_, services_.clock.NowNs());
  }
  Send(protocol::EncodeMessage(answer));
  services_.log.Printf("posecastd: info session_hello session=%llu peer=%s role=%s client=\"%s\"",
                       static_cast<unsigned long long>(id_), peer_.c_str(),
                       controller_ ? "controller" : "viewer", hello.client_name.c_str());
  return true;
}

bool Session::Handle(const MessageView& view) {
  if (!hello_done_) return HandleHello(view);
  const std::shared_ptr<const Catalog> catalog = services_.engine.catalog();
  HandlerContext ctx{services_, *this, *catalog, id_, controller_, streams_};
  switch (view.type) {
    case MessageType::kRigCatalogueRequest:
    case MessageType::kRigInfoRequest:
    case MessageType::kAssetFetch:
    case MessageType::kEntityListRequest:
      return HandleCatalogue(view, ctx);
    case MessageType::kSetParameter:
    case MessageType::kFireTrigger:
    case MessageType::kEntityCreate:
    case MessageType::kEntityDestroy:
    case MessageType::kSetJointOverride:
    case MessageType::kSetIkTarget:
      return HandleControl(view, ctx);
    case MessageType::kSubscribe:
    case MessageType::kUnsubscribe:
    case MessageType::kFrameAck:
      return HandleStream(view, ctx);
    case MessageType::kPing:
    case MessageType::kPoseQuery:
    case MessageType::kStatsRequest:
    case MessageType::kHitQuery:
      return HandleQuery(view, ctx);
    default:
      // Server-to-client messages (and a second hello) are out of order from a client.
      Fail(ErrorCode::kUnexpectedMessage,
           std::string("a client may not send ") + protocol::ToString(view.type), "out_of_order");
      return false;
  }
}

}  // namespace posecast::daemon
