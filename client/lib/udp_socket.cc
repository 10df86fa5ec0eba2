#include "client/lib/udp_socket.h"

#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>

#include "client/lib/socket_connect.h"

namespace posecast::client {

UdpSocket::~UdpSocket() { Close(); }

void UdpSocket::Close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

bool UdpSocket::Open(const std::string& host, uint16_t port, std::string* error) {
  Close();
  fd_ = ConnectSocket(host, port, SOCK_DGRAM, 0, "open UDP", error);
  return fd_ >= 0;
}

bool UdpSocket::Send(std::span<const uint8_t> datagram) {
  if (fd_ < 0) return false;
  return ::send(fd_, datagram.data(), datagram.size(), MSG_NOSIGNAL | MSG_DONTWAIT) ==
         static_cast<ssize_t>(datagram.size());
}

int UdpSocket::Receive(std::span<uint8_t> buffer) {
  if (fd_ < 0) return -1;
  while (true) {
    const ssize_t n = ::recv(fd_, buffer.data(), buffer.size(), MSG_DONTWAIT);
    if (n >= 0) return static_cast<int>(n);
    if (errno == EINTR) continue;
    return -1;  // EAGAIN, or ECONNREFUSED from an ICMP error: nothing to read now
  }
}

}  // namespace posecast::client
