#include "server/vmc/vmc_link.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace posecast::vmc {
namespace {

// Resolves a numeric host (or "localhost", as 127.0.0.1) without touching the network.
bool Resolve(const std::string& host, uint16_t port, sockaddr_storage* out, socklen_t* len,
             std::string* error) {
  const std::string name = host == "localhost" ? "127.0.0.1" : host;
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  hints.ai_flags = AI_NUMERICHOST | AI_NUMERICSERV;
  addrinfo* found = nullptr;
  const std::string service = std::to_string(port);
  const int rc = getaddrinfo(name.c_str(), service.c_str(), &hints, &found);
  if (rc != 0 || found == nullptr) {
    *error = host + ": not an IP address (" + gai_strerror(rc) + ")";
    return false;
  }
  std::memcpy(out, found->ai_addr, found->ai_addrlen);
  *len = found->ai_addrlen;
  freeaddrinfo(found);
  return true;
}

}  // namespace

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) ::close(fd_);
}

std::unique_ptr<UdpSocket> UdpSocket::Bind(const std::string& host, uint16_t port,
                                           std::string* error) {
  sockaddr_storage addr{};
  socklen_t len = 0;
  if (!Resolve(host, port, &addr, &len, error)) return nullptr;
  const int fd = ::socket(addr.ss_family, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    *error = std::string("socket: ") + std::strerror(errno);
    return nullptr;
  }
  std::unique_ptr<UdpSocket> s(new UdpSocket(fd));
  const int size = 1 << 20;  // a burst of frames while the thread is descheduled
  ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &size, sizeof size);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), len) != 0) {
    *error = host + ":" + std::to_string(port) + ": bind: " + std::strerror(errno);
    return nullptr;
  }
  return s;
}

std::unique_ptr<UdpSocket> UdpSocket::Connect(const std::string& host, uint16_t port,
                                              std::string* error) {
  sockaddr_storage addr{};
  socklen_t len = 0;
  if (!Resolve(host, port, &addr, &len, error)) return nullptr;
  const int fd = ::socket(addr.ss_family, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) {
    *error = std::string("socket: ") + std::strerror(errno);
    return nullptr;
  }
  std::unique_ptr<UdpSocket> s(new UdpSocket(fd));
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), len) != 0) {
    *error = host + ":" + std::to_string(port) + ": connect: " + std::strerror(errno);
    return nullptr;
  }
  return s;
}

uint16_t UdpSocket::local_port() const {
  sockaddr_storage addr{};
  socklen_t len = sizeof addr;
  if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len) != 0) return 0;
  if (addr.ss_family == AF_INET) return ntohs(reinterpret_cast<sockaddr_in*>(&addr)->sin_port);
  return ntohs(reinterpret_cast<sockaddr_in6*>(&addr)->sin6_port);
}

int UdpSocket::Receive(std::span<uint8_t> buffer, SourceAddress* from, int timeout_ms) {
  if (timeout_ms > 0) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return -1;
  }
  sockaddr_storage addr{};
  socklen_t len = sizeof addr;
  const ssize_t n = ::recvfrom(fd_, buffer.data(), buffer.size(), MSG_DONTWAIT,
                               reinterpret_cast<sockaddr*>(&addr), &len);
  if (n < 0) return -1;
  if (addr.ss_family == AF_INET) {
    *from = SourceAddress::FromV4(
        reinterpret_cast<const uint8_t*>(&reinterpret_cast<sockaddr_in*>(&addr)->sin_addr));
  } else if (addr.ss_family == AF_INET6) {
    *from = SourceAddress::FromV6(
        reinterpret_cast<const uint8_t*>(&reinterpret_cast<sockaddr_in6*>(&addr)->sin6_addr));
  } else {
    *from = SourceAddress{};  // not an IP peer: 0.0.0.0, never loopback
  }
  return static_cast<int>(n);
}

bool UdpSocket::Send(std::span<const uint8_t> bytes) {
  return ::send(fd_, bytes.data(), bytes.size(), MSG_DONTWAIT) ==
         static_cast<ssize_t>(bytes.size());
}

MarionetteReceiver::MarionetteReceiver(std::unique_ptr<UdpSocket> socket, MarionetteDecoder decoder,
                                       std::function<int64_t()> now)
    : socket_(std::move(socket)),
      decoder_(std::move(decoder)),
      now_(std::move(now)),
      work_(decoder_.MakeInput()),
      slot_(work_),
      buffer_(65536) {}

MarionetteReceiver::~MarionetteReceiver() { Stop(); }

void MarionetteReceiver::Start() {
  if (thread_.joinable()) return;
  stop_.store(false, std::memory_order_release);
  thread_ = std::thread([this] { Run(); });
}

void MarionetteReceiver::Stop() {
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
}

const MarionetteInput& MarionetteReceiver::Latest() {
  if (const MarionetteInput* fresh = slot_.Take()) return *fresh;
  return slot_.front();
}

void MarionetteReceiver::Run() {
  SourceAddress from;
  while (!stop_.load(std::memory_order_acquire)) {
    int n = socket_->Receive(buffer_, &from, 100);
    if (n < 0) continue;
    bool changed = false;
    // Everything queued now, then one publish: the tick sees whole datagrams only.
    do {
      const int64_t now = now_();
      changed = decoder_.Receive(std::span<const uint8_t>(buffer_.data(), static_cast<size_t>(n)),
                                 from, now, work_) ||
                changed;
      n = socket_->Receive(buffer_, &from, 0);
    } while (n >= 0);
    if (changed) {
      slot_.back() = work_;  // same sizes: copies without allocating
      slot_.Publish();
    }
  }
}

PerformerSender::PerformerSender(std::unique_ptr<UdpSocket> socket,
                                 std::unique_ptr<Performer> performer)
    : socket_(std::move(socket)),
      performer_(std::move(performer)),
      slot_(performer_->MakeFrame()) {}

PerformerSender::~PerformerSender() { Stop(); }

void PerformerSender::Start() {
  if (thread_.joinable()) return;
  stop_.store(false, std::memory_order_release);
  thread_ = std::thread([this] { Run(); });
}

void PerformerSender::Stop() {
  stop_.store(true, std::memory_order_release);
  wake_.fetch_add(1, std::memory_order_acq_rel);
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
}

void PerformerSender::Publish() {
  slot_.Publish();
  wake_.fetch_add(1, std::memory_order_acq_rel);
  wake_.notify_one();  // a futex wake: no lock, no allocation
}

void PerformerSender::Run() {
  // The slot is looked at before each wait: a frame published before this thread first ran
  // (its wake-up then already counted in `seen`) is sent, not lost.
  uint32_t seen = wake_.load(std::memory_order_acquire);
  while (true) {
    if (stop_.load(std::memory_order_acquire)) break;
    const PerformerFrame* frame = slot_.Take();
    if (frame == nullptr) {
      wake_.wait(seen, std::memory_order_acquire);
      seen = wake_.load(std::memory_order_acquire);
      continue;
    }
    // Encoded first, then sent back to back: a receiver reading the first datagram of a tick
    // finds the rest already queued far more often than when formatting (liblo) came between
    // the sends, so it applies the tick whole rather than torn across two of its ticks.
    size_t count = 0;
    const size_t bytes = performer_->Encode(*frame, [this, &count](std::span<const uint8_t> d) {
      if (count == pending_.size()) pending_.emplace_back();
      pending_[count++].assign(d.begin(), d.end());
    });
    for (size_t i = 0; i < count; ++i) {
      if (socket_->Send(pending_[i])) {
        counters_.datagrams.fetch_add(1, std::memory_order_relaxed);
      } else {
        counters_.send_errors.fetch_add(1, std::memory_order_relaxed);
      }
    }
    counters_.frames.fetch_add(1, std::memory_order_relaxed);
    counters_.bytes.fetch_add(bytes, std::memory_order_relaxed);
    if (on_sent_) on_sent_(*frame, bytes);
  }
}

}  // namespace posecast::vmc
