#include "netsim/proxy.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <vector>

namespace posecast::netsim {

UdpProxy::UdpProxy(uint16_t target_port, LinkConfig up, LinkConfig down, Clock* clock,
                   bool forward_tcp)
    : target_port_(target_port), forward_tcp_(forward_tcp), clock_(clock != nullptr ? clock : &steady_),
      up_(std::move(up)), down_(std::move(down)) {}

UdpProxy::~UdpProxy() { Stop(); }

bool UdpProxy::Start(std::string* error) {
  // With TCP forwarding both sockets need one port number: take an ephemeral UDP port, then
  // the same TCP port (tried again with another UDP port when TCP has it taken).
  for (int attempt = 0; attempt < 50; ++attempt) {
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    front_fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (front_fd_ < 0 || ::bind(front_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
      *error = std::string("proxy socket: ") + std::strerror(errno);
      return false;
    }
    socklen_t len = sizeof(addr);
    ::getsockname(front_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    front_port_ = ntohs(addr.sin_port);
    if (!forward_tcp_) break;
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    const int one = 1;
    ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
    if (listen_fd_ >= 0 && ::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
        ::listen(listen_fd_, 64) == 0) {
      break;
    }
    if (listen_fd_ >= 0) ::close(listen_fd_);
    listen_fd_ = -1;
    ::close(front_fd_);
    front_fd_ = -1;
  }
  if (front_fd_ < 0 || (forward_tcp_ && listen_fd_ < 0)) {
    *error = "proxy: no port free for both UDP and TCP";
    return false;
  }
  back_fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (back_fd_ < 0) {
    *error = std::string("proxy socket: ") + std::strerror(errno);
    return false;
  }
  if (target_port_ != 0 && !Retarget(target_port_, error)) return false;
  thread_ = std::thread([this] { Run(); });
  if (forward_tcp_) tcp_thread_ = std::thread([this] { RunTcp(); });
  return true;
}

bool UdpProxy::Retarget(uint16_t target_port, std::string* error) {
  std::lock_guard<std::mutex> lock(mutex_);
  target_port_ = target_port;
  sockaddr_in target{};
  target.sin_family = AF_INET;
  target.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  target.sin_port = htons(target_port_);
  if (::connect(back_fd_, reinterpret_cast<sockaddr*>(&target), sizeof(target)) != 0) {
    *error = std::string("proxy connect: ") + std::strerror(errno);
    return false;
  }
  return true;
}

void UdpProxy::Stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  if (tcp_thread_.joinable()) tcp_thread_.join();
  if (front_fd_ >= 0) ::close(front_fd_);
  if (back_fd_ >= 0) ::close(back_fd_);
  if (listen_fd_ >= 0) ::close(listen_fd_);
  front_fd_ = back_fd_ = listen_fd_ = -1;
}

// Plain byte pipes between accepted connections and the target (poll, small buffers, blocking
// writes: a test forwarder, not a production proxy).
void UdpProxy::RunTcp() {
  struct Pipe {
    int client = -1, target = -1;
  };
  std::vector<Pipe> pipes;
  uint8_t buffer[16384];
  auto close_pipe = [](Pipe& p) {
    ::close(p.client);
    ::close(p.target);
    p.client = p.target = -1;
  };
  while (!stop_.load()) {
    std::vector<pollfd> fds{{listen_fd_, POLLIN, 0}};
    for (const Pipe& p : pipes) {
      fds.push_back({p.client, POLLIN, 0});
      fds.push_back({p.target, POLLIN, 0});
    }
    ::poll(fds.data(), fds.size(), 20);
    if (fds[0].revents & POLLIN) {
      const int client = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (client >= 0) {
        const int target = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        sockaddr_in to{};
        to.sin_family = AF_INET;
        to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        to.sin_port = htons(target_port_);
        if (target >= 0 && ::connect(target, reinterpret_cast<sockaddr*>(&to), sizeof(to)) == 0) {
          pipes.push_back({client, target});
        } else {
          ::close(client);
          if (target >= 0) ::close(target);
        }
      }
    }
    for (size_t i = 0; i < pipes.size() && 1 + 2 * i + 1 < fds.size(); ++i) {
      Pipe& p = pipes[i];
      for (int side = 0; side < 2 && p.client >= 0; ++side) {
        if ((fds[1 + 2 * i + static_cast<size_t>(side)].revents & (POLLIN | POLLHUP | POLLERR)) == 0) continue;
        const int from = side == 0 ? p.client : p.target, to = side == 0 ? p.target : p.client;
        const ssize_t n = ::recv(from, buffer, sizeof(buffer), 0);
        if (n <= 0) {
          close_pipe(p);
          break;
        }
        for (ssize_t sent = 0; sent < n;) {
          const ssize_t w = ::send(to, buffer + sent, static_cast<size_t>(n - sent), MSG_NOSIGNAL);
          if (w <= 0) {
            close_pipe(p);
            break;
          }
          sent += w;
        }
      }
    }
    std::erase_if(pipes, [](const Pipe& p) { return p.client < 0; });
  }
  for (Pipe& p : pipes) close_pipe(p);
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
