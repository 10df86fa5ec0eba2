#include "netsim/proxy.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>

namespace posecast::netsim {

UdpProxy::UdpProxy(uint16_t target_port, LinkConfig up, LinkConfig down, Clock* clock)
    : target_port_(target_port), clock_(clock != nullptr ? clock : &steady_), up_(std::move(up)),
      down_(std::move(down)) {}

UdpProxy::~UdpProxy() { Stop(); }

bool UdpProxy::Start(std::string* error) {
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  front_fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  back_fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (front_fd_ < 0 || back_fd_ < 0 ||
      ::bind(front_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    *error = std::string("proxy socket: ") + std::strerror(errno);
    return false;
  }
  socklen_t len = sizeof(addr);
  ::getsockname(front_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  front_port_ = ntohs(addr.sin_port);
  sockaddr_in target{};
  target.sin_family = AF_INET;
  target.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  target.sin_port = htons(target_port_);
  if (::connect(back_fd_, reinterpret_cast<sockaddr*>(&target), sizeof(target)) != 0) {
    *error = std::string("proxy connect: ") + std::strerror(errno);
    return false;
  }
  thread_ = std::thread([this] { Run(); });
  return true;
}

void UdpProxy::Stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  if (front_fd_ >= 0) ::close(front_fd_);
  if (back_fd_ >= 0) ::close(back_fd_);
  front_fd_ = back_fd_ = -1;
}

void UdpProxy::StartOutage(int64_t duration_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  const int64_t now = clock_->NowNs();
  up_.config().outages.push_back({now, now + duration_ns});
  down_.config().outages.push_back({now, now + duration_ns});
}

LinkStats UdpProxy::up_stats() {
  std::lock_guard<std::mutex> lock(mutex_);
  return up_.stats();
}
LinkStats UdpProxy::down_stats() {
  std::lock_guard<std::mutex> lock(mutex_);
  return down_.stats();
}

void UdpProxy::Run() {
  sockaddr_in client{};
  bool have_client = false;
  uint8_t buffer[2048];
  while (!stop_.load()) {
    int timeout_ms = 2;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      const int64_t now = clock_->NowNs();
      const int64_t next = std::min(up_.NextDeliveryNs() < 0 ? INT64_MAX : up_.NextDeliveryNs(),
                                    down_.NextDeliveryNs() < 0 ? INT64_MAX : down_.NextDeliveryNs());
      if (next != INT64_MAX) timeout_ms = static_cast<int>(std::clamp<int64_t>((next - now) / 1'000'000, 0, 2));
    }
    pollfd fds[2] = {{front_fd_, POLLIN, 0}, {back_fd_, POLLIN, 0}};
    ::poll(fds, 2, timeout_ms);
    std::lock_guard<std::mutex> lock(mutex_);
    const int64_t now = clock_->NowNs();
    while (true) {  // client -> proxy
      sockaddr_in from{};
      socklen_t len = sizeof(from);
      const ssize_t n = ::recvfrom(front_fd_, buffer, sizeof(buffer), 0, reinterpret_cast<sockaddr*>(&from), &len);
      if (n < 0) break;
      client = from;
      have_client = true;
      up_.Send(std::span<const uint8_t>(buffer, static_cast<size_t>(n)), now);
    }
    while (true) {  // target -> proxy
      const ssize_t n = ::recv(back_fd_, buffer, sizeof(buffer), 0);
      if (n < 0) break;
      down_.Send(std::span<const uint8_t>(buffer, static_cast<size_t>(n)), now);
    }
    up_.Deliver(now, [&](std::span<const uint8_t> d, bool) { ::send(back_fd_, d.data(), d.size(), 0); });
    down_.Deliver(now, [&](std::span<const uint8_t> d, bool) {
      if (have_client) {
        ::sendto(front_fd_, d.data(), d.size(), 0, reinterpret_cast<const sockaddr*>(&client), sizeof(client));
      }
    });
  }
}

}  // namespace posecast::netsim
