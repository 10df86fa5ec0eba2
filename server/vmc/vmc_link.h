// The socket side of VMC: UDP sockets, the receiver thread that feeds a MarionetteDecoder and
// publishes its latest input for the tick, and the sender thread that encodes the frames a tick
// publishes and sends them. The tick thread only copies into / out of preallocated latest-value
// slots (latest_value.h): it never waits on a socket and never allocates.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "server/vmc/latest_value.h"
#include "server/vmc/marionette.h"
#include "server/vmc/performer.h"
#include "server/vmc/source_filter.h"

namespace posecast::vmc {

class UdpSocket {
 public:
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;
  // A socket bound to host:port (an IP literal or "localhost"; port 0 picks one).
  static std::unique_ptr<UdpSocket> Bind(const std::string& host, uint16_t port,
                                         std::string* error);
  // A socket that sends to host:port.
  static std::unique_ptr<UdpSocket> Connect(const std::string& host, uint16_t port,
                                            std::string* error);
  uint16_t local_port() const;
  // Waits up to timeout_ms (0: no wait) for a datagram; its size, or -1 when none came.
  int Receive(std::span<uint8_t> buffer, SourceAddress* from, int timeout_ms);
  // Non-blocking; false when the kernel refused it (buffer full, no route, peer unreachable).
  bool Send(std::span<const uint8_t> bytes);

 private:
  explicit UdpSocket(int fd) : fd_(fd) {}
  int fd_ = -1;
};

class MarionetteReceiver {
 public:
  // `now` stamps every datagram (the clock the tick compares with).
  MarionetteReceiver(std::unique_ptr<UdpSocket> socket, MarionetteDecoder decoder,
                     std::function<int64_t()> now);
  ~MarionetteReceiver();
  void Start();
  void Stop();
  uint16_t port() const { return socket_->local_port(); }
  // Tick thread: the newest published input (the same object until a newer one arrives).
  const MarionetteInput& Latest();
  // Receiver thread's counters (read them after Stop, or as approximate figures).
  const DecoderCounters& counters() const { return decoder_.counters(); }

 private:
  void Run();
  std::unique_ptr<UdpSocket> socket_;
  MarionetteDecoder decoder_;
  std::function<int64_t()> now_;
  MarionetteInput work_;
  LatestValue<MarionetteInput> slot_;
  std::vector<uint8_t> buffer_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

struct SenderCounters {
  std::atomic<uint64_t> frames{0}, datagrams{0}, bytes{0}, send_errors{0};
};

class PerformerSender {
 public:
  PerformerSender(std::unique_ptr<UdpSocket> socket, std::unique_ptr<Performer> performer);
  ~PerformerSender();
  void Start();
  void Stop();
  // Tick thread: fill back(), then Publish (wakes the sender; never blocks or allocates).
  PerformerFrame& back() { return slot_.back(); }
  void Publish();
  // Sender thread, after a frame's datagrams went to the kernel.
  void set_on_sent(std::function<void(const PerformerFrame&, size_t bytes)> fn) {
    on_sent_ = std::move(fn);
  }
  const SenderCounters& counters() const { return counters_; }
  uint64_t frames_replaced() const { return slot_.replaced(); }  // dropped before being sent

 private:
  void Run();
  std::unique_ptr<UdpSocket> socket_;
  std::unique_ptr<Performer> performer_;
  LatestValue<PerformerFrame> slot_;
  std::atomic<uint32_t> wake_{0};
  std::atomic<bool> stop_{false};
  std::function<void(const PerformerFrame&, size_t)> on_sent_;
  // A tick's datagrams, encoded before any is sent (the buffers keep their capacity).
  std::vector<std::vector<uint8_t>> pending_;
  SenderCounters counters_;
  std::thread thread_;
};

}  // namespace posecast::vmc
