// A blocking TCP connection with timeouts that frames protocol messages (u32 length, u8 type,
// payload). Single-threaded; every wait is bounded by the caller's timeout.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "protocol/message_serialize.h"
#include "protocol/messages.h"

namespace posecast::client {

class Connection {
 public:
  Connection() = default;
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // Resolves and connects within timeout_ms. False with *error on failure.
  bool Connect(const std::string& host, uint16_t port, int timeout_ms, std::string* error);
  void Close();
  bool connected() const { return fd_ >= 0; }
  int fd() const { return fd_; }

  // Writes all bytes (blocking up to timeout_ms). False (and closed) on failure.
  bool SendBytes(std::span<const uint8_t> bytes, int timeout_ms = 2000);
  template <class M>
  bool Send(const M& message) {
    protocol::WireError error = protocol::WireError::kNone;
    const std::vector<uint8_t> bytes = protocol::EncodeMessage(message, &error);
    return error == protocol::WireError::kNone && SendBytes(bytes);
  }

  enum class Result { kMessage, kTimeout, kClosed, kMalformed };
  // Waits up to timeout_ms for one complete message. The view (and `framed`, the whole message
  // with its header) stay valid until the next Receive.
  Result Receive(int timeout_ms, protocol::MessageView* view,
                 std::span<const uint8_t>* framed = nullptr);
  uint64_t bytes_received() const { return bytes_received_; }
  const std::string& last_error() const { return last_error_; }

 private:
  int fd_ = -1;
  std::vector<uint8_t> buffer_;
  size_t begin_ = 0, end_ = 0;  // unread bytes are buffer_[begin_, end_)
  size_t pending_consume_ = 0;
  uint64_t bytes_received_ = 0;
  std::string last_error_;
};

}  // namespace posecast::client
