// Browser-like viewers for the soak (soak_load): WebSocket connections to posecastd's /ws that
// say hello, subscribe, count what arrives, close after a random while and come back later, and
// keep trying while the daemon is down. websocketpp's client on standalone Asio, in a C++17
// translation unit of its own (websocketpp 0.8 does not build as C++20), so this header carries
// no websocketpp type and takes the protocol messages as bytes.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace posecast::soak {

struct WsViewerOptions {
  std::string host = "127.0.0.1";
  uint16_t port = 0;  // the daemon's --http port
  int viewers = 0;
  uint64_t seed = 1;
  // One protocol message each (type byte + payload, no length prefix), as the browser sends.
  std::vector<uint8_t> hello, subscribe;
  uint8_t frame_type = 0;  // the type byte of a palette frame
  double min_session_s = 2.0, max_session_s = 15.0;
  double min_pause_s = 0.5, max_pause_s = 3.0;
};

struct WsViewerStats {
  std::atomic<uint64_t> connects{0}, connect_failures{0}, closed_by_us{0}, closed_by_daemon{0};
  std::atomic<uint64_t> messages{0}, frames{0}, bytes{0};
  std::atomic<uint64_t> hostile_sent{0};
};

class WsViewers {
 public:
  explicit WsViewers(WsViewerOptions options);
  ~WsViewers();
  void Start();
  void Stop();
  // A hostile peer on the WebSocket: a text message, or a binary one that is not a protocol
  // message (the bridge must close that connection and nothing else).
  void SendHostile(bool text);
  const WsViewerStats& stats() const { return stats_; }

 private:
  struct Impl;
  WsViewerStats stats_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace posecast::soak
