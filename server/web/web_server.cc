#include "server/web/web_server.h"

#include <asio.hpp>
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

#include <atomic>
#include <chrono>
#include <cstring>
#include <deque>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>
#include <vector>

namespace posecast::web {
namespace {

using WsServer = websocketpp::server<websocketpp::config::asio>;
using Handle = websocketpp::connection_hdl;

constexpr const char* kSocketPath = "/ws";

std::string PathOnly(const std::string& resource) {
  const size_t q = resource.find('?');
  return q == std::string::npos ? resource : resource.substr(0, q);
}

// Only plain file names directly in the web root are served: no folders, no dot files, so no
// request can reach outside it.
const char* ContentType(const std::string& name) {
  if (name.empty() || name[0] == '.' || name.size() > 64) return nullptr;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.';
    if (!ok) return nullptr;
  }
  auto ends = [&](const char* ext) {
    const size_t n = std::strlen(ext);
    return name.size() > n && name.compare(name.size() - n, n, ext) == 0;
  };
  if (ends(".html")) return "text/html; charset=utf-8";
  if (ends(".js")) return "text/javascript; charset=utf-8";
  if (ends(".css")) return "text/css; charset=utf-8";
  if (ends(".png")) return "image/png";
  return nullptr;
}

}  // namespace

struct WebServer::Impl {
  struct Bridge : std::enable_shared_from_this<Bridge> {
    Bridge(asio::io_context& io, Handle handle)
        : handle(std::move(handle)), tcp(io), retry(io) {}
    Handle handle;
    asio::ip::tcp::socket tcp;
    asio::steady_timer retry;
    std::vector<uint8_t> read_buffer;
    size_t buffered = 0;
    std::deque<std::string> to_daemon;
    size_t to_daemon_bytes = 0;
    bool connected = false;
    bool writing = false;
    bool closed = false;
  };

  explicit Impl(WebServerOptions o) : options(std::move(o)) {}

  void Log(const std::string& line) {
    if (options.log) options.log(line);
  }

  void Close(const std::shared_ptr<Bridge>& b, websocketpp::close::status::value code,
             const std::string& why) {
    if (b->closed) return;
    b->closed = true;
    asio::error_code ignored;
    b->tcp.close(ignored);
    b->retry.cancel();
    websocketpp::lib::error_code ec;
    ws.close(b->handle, code, why, ec);
    Log("web: closed a WebSocket session: " + why);
  }

  void OnOpen(Handle h) {
    auto b = std::make_shared<Bridge>(io, h);
    b->read_buffer.resize(4 + options.max_message_bytes + 65536);
    bridges[h] = b;
    asio::error_code ec;
    const asio::ip::address address = asio::ip::make_address(options.daemon_host, ec);
    if (ec) {
      Close(b, websocketpp::close::status::internal_endpoint_error, "bad daemon address");
      return;
    }
    b->tcp.async_connect(asio::ip::tcp::endpoint(address, options.daemon_port),
                         [this, b](const asio::error_code& error) {
                           if (b->closed) return;
                           if (error) {
                             Close(b, websocketpp::close::status::try_again_later,
                                   "daemon unreachable: " + error.message());
                             return;
                           }
                           b->connected = true;
                           asio::error_code ignored;
                           b->tcp.set_option(asio::ip::tcp::no_delay(true), ignored);
                           ReadDaemon(b);
                           WriteDaemon(b);
                         });
  }

  void OnClose(Handle h) {
    auto it = bridges.find(h);
    if (it == bridges.end()) return;
    std::shared_ptr<Bridge> b = it->second;
    bridges.erase(it);
    b->closed = true;
    asio::error_code ignored;
    b->tcp.close(ignored);
    b->retry.cancel();
  }

  void OnMessage(Handle h, WsServer::message_ptr message) {
    auto it = bridges.find(h);
    if (it == bridges.end()) return;
    std::shared_ptr<Bridge> b = it->second;
    if (message->get_opcode() != websocketpp::frame::opcode::binary) {
      Close(b, websocketpp::close::status::unsupported_data, "binary messages only");
      return;
    }
    const std::string& payload = message->get_payload();
    if (payload.empty() || payload.size() > options.max_message_bytes) {
      Close(b, websocketpp::close::status::policy_violation, "message size out of range");
      return;
    }
    // A browser that sends faster than the daemon reads is misbehaving: bounded, then closed.
    if (b->to_daemon_bytes + payload.size() + 4 > 2 * options.max_message_bytes + 8) {
      Close(b, websocketpp::close::status::policy_violation, "too many unsent messages");
      return;
    }
    std::string framed(4, '\0');
    const uint32_t length = static_cast<uint32_t>(payload.size());
    for (int i = 0; i < 4; ++i) framed[i] = static_cast<char>((length >> (8 * i)) & 0xFF);
    framed += payload;
    b->to_daemon_bytes += framed.size();
    b->to_daemon.push_back(std::move(framed));
    WriteDaemon(b);
  }

  void WriteDaemon(const std::shared_ptr<Bridge>& b) {
    if (b->closed || !b->connected || b->writing || b->to_daemon.empty()) return;
    b->writing = true;
    asio::async_write(b->tcp, asio::buffer(b->to_daemon.front()),
                      [this, b](const asio::error_code& error, size_t) {
                        b->writing = false;
                        if (b->closed) return;
                        if (error) {
                          Close(b, websocketpp::close::status::going_away, "daemon write failed");
                          return;
                        }
                        b->to_daemon_bytes -= b->to_daemon.front().size();
                        b->to_daemon.pop_front();
                        WriteDaemon(b);
                      });
  }

  void ReadDaemon(const std::shared_ptr<Bridge>& b) {
    if (b->closed) return;
    WsServer::connection_ptr con = ws.get_con_from_hdl(b->handle);
    // Backpressure: while the browser has not taken what it was sent, stop reading; the
    // daemon's per-session outbox then drops old frames for this client only.
    if (con->get_buffered_amount() > options.max_buffered_bytes) {
      b->retry.expires_after(std::chrono::milliseconds(5));
      b->retry.async_wait([this, b](const asio::error_code& error) {
        if (!error) ReadDaemon(b);
      });
      return;
    }
    b->tcp.async_read_some(
        asio::buffer(b->read_buffer.data() + b->buffered, b->read_buffer.size() - b->buffered),
        [this, b](const asio::error_code& error, size_t n) {
          if (b->closed) return;
          if (error) {
            Close(b, websocketpp::close::status::normal, "daemon ended the session");
            return;
          }
          b->buffered += n;
          size_t at = 0;
          while (b->buffered - at >= 4) {
            const uint8_t* p = b->read_buffer.data() + at;
            const uint32_t length = p[0] | (p[1] << 8) | (p[2] << 16) |
                                    (static_cast<uint32_t>(p[3]) << 24);
            if (length == 0 || length > options.max_message_bytes) {
              Close(b, websocketpp::close::status::internal_endpoint_error,
                    "daemon sent an out-of-range length");
              return;
            }
            if (b->buffered - at < 4 + static_cast<size_t>(length)) break;
            websocketpp::lib::error_code ec;
            ws.send(b->handle, p + 4, length, websocketpp::frame::opcode::binary, ec);
            if (ec) {
              Close(b, websocketpp::close::status::going_away, "send failed: " + ec.message());
              return;
            }
            at += 4 + length;
          }
          std::memmove(b->read_buffer.data(), b->read_buffer.data() + at, b->buffered - at);
          b->buffered -= at;
          ReadDaemon(b);
        });
  }

  void OnHttp(Handle h) {
    WsServer::connection_ptr con = ws.get_con_from_hdl(h);
    std::string path = PathOnly(con->get_resource());
    if (path == "/") path = "/index.html";
    const std::string name = path.substr(1);
    const char* type = con->get_request().get_method() == "GET" ? ContentType(name) : nullptr;
    std::string body;
    if (type != nullptr) {
      std::ifstream in(options.web_root + "/" + name, std::ios::binary);
      if (in) {
        std::ostringstream s;
        s << in.rdbuf();
        body = s.str();
      } else {
        type = nullptr;
      }
    }
    if (type == nullptr) {
      con->set_status(websocketpp::http::status_code::not_found);
      con->append_header("Content-Type", "text/plain");
      con->set_body("not found\n");
      return;
    }
    con->set_status(websocketpp::http::status_code::ok);
    con->append_header("Content-Type", type);
    con->append_header("Cache-Control", "no-cache");
    con->set_body(body);
  }

  bool OnValidate(Handle h) {
    WsServer::connection_ptr con = ws.get_con_from_hdl(h);
    if (PathOnly(con->get_resource()) != kSocketPath) return false;
    if (bridges.size() >= options.max_connections) {
      Log("web: refused a WebSocket session: too many connections");
      return false;
    }
    return true;
  }

  WebServerOptions options;
  asio::io_context io{1};
  WsServer ws;
  std::map<Handle, std::shared_ptr<Bridge>, std::owner_less<Handle>> bridges;
  std::thread thread;
  std::atomic<uint16_t> port{0};
  bool running = false;
};

WebServer::WebServer(WebServerOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {
  if (impl_->options.web_root.empty()) impl_->options.web_root = DefaultWebRoot();
}

WebServer::~WebServer() { Stop(); }

std::string WebServer::DefaultWebRoot() { return POSECAST_WEB_DEFAULT_ROOT; }

uint16_t WebServer::port() const { return impl_->port.load(); }

bool WebServer::Start(std::string* error) {
  Impl& m = *impl_;
  WsServer& ws = m.ws;
  ws.clear_access_channels(websocketpp::log::alevel::all);
  ws.clear_error_channels(websocketpp::log::elevel::all);
  websocketpp::lib::error_code ec;
  ws.init_asio(&m.io, ec);
  if (ec) {
    *error = "web: " + ec.message();
    return false;
  }
  ws.set_reuse_addr(true);
  ws.set_max_message_size(m.options.max_message_bytes);
  ws.set_open_handshake_timeout(5000);
  ws.set_close_handshake_timeout(500);
  ws.set_max_http_body_size(0);
  ws.set_open_handler([&m](Handle h) { m.OnOpen(h); });
  ws.set_close_handler([&m](Handle h) { m.OnClose(h); });
  ws.set_fail_handler([&m](Handle h) { m.OnClose(h); });
  ws.set_message_handler([&m](Handle h, WsServer::message_ptr msg) { m.OnMessage(h, msg); });
  ws.set_http_handler([&m](Handle h) { m.OnHttp(h); });
  ws.set_validate_handler([&m](Handle h) { return m.OnValidate(h); });
  asio::error_code aec;
  const asio::ip::address address = asio::ip::make_address(m.options.http_host, aec);
  if (aec) {
    *error = "--http: '" + m.options.http_host + "' is not an IP address";
    return false;
  }
  ws.listen(asio::ip::tcp::endpoint(address, m.options.http_port), ec);
  if (ec) {
    *error = "--http: cannot listen on " + m.options.http_host + ":" +
             std::to_string(m.options.http_port) + ": " + ec.message();
    return false;
  }
  const auto local = ws.get_local_endpoint(aec);
  m.port = local.port();
  ws.start_accept(ec);
  if (ec) {
    *error = "web: accept: " + ec.message();
    return false;
  }
  m.running = true;
  m.thread = std::thread([&m] { m.io.run(); });
  return true;
}

void WebServer::Stop() {
  Impl& m = *impl_;
  if (!m.running) return;
  m.running = false;
  asio::post(m.io, [&m] {
    websocketpp::lib::error_code ec;
    m.ws.stop_listening(ec);
    auto bridges = m.bridges;
    for (auto& [handle, bridge] : bridges) {
      m.Close(bridge, websocketpp::close::status::going_away, "daemon shutting down");
    }
  });
  // The I/O thread ends by itself once every connection has closed; a peer that does not answer
  // the close handshake is cut off after a second.
  for (int i = 0; i < 100 && !m.io.stopped(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  m.io.stop();
  if (m.thread.joinable()) m.thread.join();
}

}  // namespace posecast::web
