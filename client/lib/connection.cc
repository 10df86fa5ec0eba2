#include "client/lib/connection.h"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

#include "client/lib/socket_connect.h"

namespace posecast::client {

namespace {
int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
}  // namespace

Connection::~Connection() { Close(); }

void Connection::Close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  begin_ = end_ = pending_consume_ = 0;
}

bool Connection::Connect(const std::string& host, uint16_t port, int timeout_ms,
                         std::string* error) {
  Close();
  fd_ = ConnectSocket(host, port, SOCK_STREAM, timeout_ms, "connect", error);
  if (fd_ < 0) return false;
  const int one = 1;
  ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  if (buffer_.size() < protocol::kMaxMessageBytes + 65536) {
    buffer_.resize(protocol::kMaxMessageBytes + 65536);
  }
  return true;
}

bool Connection::SendBytes(std::span<const uint8_t> bytes, int timeout_ms) {
  if (fd_ < 0) return false;
  const int64_t deadline = NowMs() + timeout_ms;
  size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n = ::send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n > 0) {
      sent += static_cast<size_t>(n);
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
      const int64_t left = deadline - NowMs();
      pollfd p{fd_, POLLOUT, 0};
      if (left <= 0 || ::poll(&p, 1, static_cast<int>(left)) <= 0) {
        last_error_ = "send timed out";
        Close();
        return false;
      }
      continue;
    }
    last_error_ = std::string("send failed: ") + std::strerror(errno);
    Close();
    return false;
  }
  return true;
}

Connection::Result Connection::Receive(int timeout_ms, protocol::MessageView* view,
                                       std::span<const uint8_t>* framed) {
  begin_ += pending_consume_;
  pending_consume_ = 0;
  const int64_t deadline = NowMs() + timeout_ms;
  while (true) {
    if (fd_ < 0) return Result::kClosed;
    size_t consumed = 0;
    protocol::WireError error = protocol::WireError::kNone;
    const auto status = protocol::ParseStreamMessage(
        std::span<const uint8_t>(buffer_.data() + begin_, end_ - begin_), protocol::kMaxMessageBytes,
        *view, consumed, error);
    if (status == protocol::ParseStatus::kComplete) {
      if (framed != nullptr) *framed = std::span<const uint8_t>(buffer_.data() + begin_, consumed);
      pending_consume_ = consumed;
      return Result::kMessage;
    }
    if (status == protocol::ParseStatus::kMalformed) {
      last_error_ = std::string("malformed stream: ") + protocol::ToString(error);
      Close();
      return Result::kMalformed;
    }
    // Need more: compact the buffer, then read.
    if (begin_ > 0) {
      std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
      end_ -= begin_;
      begin_ = 0;
    }
    const int64_t left = deadline - NowMs();
    pollfd p{fd_, POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(left > 0 ? left : 0));
    if (ready == 0) return Result::kTimeout;
    if (ready < 0) {
      if (errno == EINTR) continue;
      Close();
      return Result::kClosed;
    }
    const ssize_t n = ::recv(fd_, buffer_.data() + end_, buffer_.size() - end_, 0);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
      last_error_ = n == 0 ? "connection closed by the daemon" : std::string("recv: ") + std::strerror(errno);
      Close();
      return Result::kClosed;
    }
    if (n > 0) {
      end_ += static_cast<size_t>(n);
      bytes_received_ += static_cast<uint64_t>(n);
    }
  }
}

}  // namespace posecast::client
