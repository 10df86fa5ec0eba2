// posecast_web: the daemon's browser transport. An HTTP listener that serves the static web
// client (client/web/, plain ES modules) at GET / and a WebSocket endpoint at /ws speaking the
// wire protocol with one protocol message (type byte + payload, PROTOCOL.md §4 without the u32
// length) per binary WebSocket message.
//
// Each WebSocket connection is bridged to its own TCP session on the daemon's client listener,
// so the browser gets exactly the session logic, limits and rules (§9.2) every TCP client gets;
// this side only enforces WebSocket-level rules (binary only, size limit, bounded queues). A
// malformed WebSocket frame or message closes that connection and nothing else.
//
// The header exposes no Asio or websocketpp types: websocketpp needs Asio's deprecated names,
// which the daemon compiles without (ASIO_NO_DEPRECATED).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace posecast::web {

struct WebServerOptions {
  std::string http_host = "127.0.0.1";
  uint16_t http_port = 0;               // 0 picks a free port (see WebServer::port())
  std::string daemon_host = "127.0.0.1";  // the daemon's TCP client listener
  uint16_t daemon_port = 0;
  std::string web_root;                 // folder served at /; empty: the built-in default
  size_t max_message_bytes = 1u << 20;  // PROTOCOL.md §4 limit for one message
  size_t max_connections = 64;
  // Bytes the bridge may hold for one slow browser before it stops reading from the daemon
  // (the daemon then drops that client's old frames, as for any slow TCP client).
  size_t max_buffered_bytes = 4u << 20;
  std::function<void(const std::string&)> log;  // one line per call; may be empty
};

class WebServer {
 public:
  explicit WebServer(WebServerOptions options);
  ~WebServer();  // stops and joins
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;

  // Binds and starts the I/O thread. False with *error set when it cannot listen.
  bool Start(std::string* error);
  void Stop();
  uint16_t port() const;

  // The folder compiled in as the default web root (the source tree's client/web).
  static std::string DefaultWebRoot();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace posecast::web
