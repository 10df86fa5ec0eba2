// A connected, non-blocking UDP socket: the kernel drops datagrams from any other source than
// the daemon's address, sends never block (a full buffer drops the datagram).
#pragma once

#include <cstdint>
#include <span>
#include <string>

namespace posecast::client {

class UdpSocket {
 public:
  UdpSocket() = default;
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;

  bool Open(const std::string& host, uint16_t port, std::string* error);
  void Close();
  bool open() const { return fd_ >= 0; }
  int fd() const { return fd_; }
  // False when not sent (would block or error).
  bool Send(std::span<const uint8_t> datagram);
  // One datagram into `buffer` (non-blocking): its size, or -1 when none is waiting.
  int Receive(std::span<uint8_t> buffer);

 private:
  int fd_ = -1;
};

}  // namespace posecast::client
