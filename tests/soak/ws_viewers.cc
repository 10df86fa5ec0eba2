#include "tests/soak/ws_viewers.h"

#include <random>
#include <thread>
#include <websocketpp/client.hpp>
#include <websocketpp/config/asio_no_tls_client.hpp>

namespace posecast::soak {

namespace {
using WsClient = websocketpp::client<websocketpp::config::asio_client>;
using Handle = websocketpp::connection_hdl;
}  // namespace

struct WsViewers::Impl {
  WsViewerOptions options;
  WsViewerStats& stats;
  WsClient client;
  std::thread thread;
  std::mt19937_64 random;
  std::atomic<bool> stopping{false};

  Impl(WsViewerOptions o, WsViewerStats& s)
      : options(std::move(o)), stats(s), random(options.seed) {
    client.clear_access_channels(websocketpp::log::alevel::all);
    client.clear_error_channels(websocketpp::log::elevel::all);
    client.init_asio();
    client.start_perpetual();
  }

  long Millis(double lo_s, double hi_s) {
    std::uniform_real_distribution<double> d(lo_s, hi_s);
    return static_cast<long>(d(random) * 1000.0);
  }

  std::string Uri() const {
    return "ws://" + options.host + ":" + std::to_string(options.port) + "/ws";
  }

  // One viewer's life: connect, say hello and subscribe, stay a while, close, pause, again.
  void Connect() {
    if (stopping) return;
    websocketpp::lib::error_code ec;
    WsClient::connection_ptr con = client.get_connection(Uri(), ec);
    if (ec) {
      stats.connect_failures.fetch_add(1);
      client.set_timer(1000, [this](const websocketpp::lib::error_code&) { Connect(); });
      return;
    }
    auto closing = std::make_shared<bool>(false);
    con->set_open_handler([this, closing](Handle h) {
      stats.connects.fetch_add(1);
      websocketpp::lib::error_code e;
      client.send(h, options.hello.data(), options.hello.size(), websocketpp::frame::opcode::binary,
                  e);
      client.send(h, options.subscribe.data(), options.subscribe.size(),
                  websocketpp::frame::opcode::binary, e);
      client.set_timer(Millis(options.min_session_s, options.max_session_s),
                       [this, h, closing](const websocketpp::lib::error_code&) {
                         *closing = true;
                         websocketpp::lib::error_code e2;
                         client.close(h, websocketpp::close::status::normal, "bye", e2);
                       });
    });
    con->set_message_handler([this](Handle, WsClient::message_ptr m) {
      const std::string& payload = m->get_payload();
      stats.messages.fetch_add(1);
      stats.bytes.fetch_add(payload.size());
      if (!payload.empty() && static_cast<uint8_t>(payload[0]) == options.frame_type) {
        stats.frames.fetch_add(1);
      }
    });
    con->set_close_handler([this, closing](Handle) {
      (*closing ? stats.closed_by_us : stats.closed_by_daemon).fetch_add(1);
      client.set_timer(Millis(options.min_pause_s, options.max_pause_s),
                       [this](const websocketpp::lib::error_code&) { Connect(); });
    });
    con->set_fail_handler([this](Handle) {
      stats.connect_failures.fetch_add(1);  // the daemon is down (a restart) or refused us
      client.set_timer(1000, [this](const websocketpp::lib::error_code&) { Connect(); });
    });
    client.connect(con);
  }

  void Hostile(bool text) {
    if (stopping) return;
    websocketpp::lib::error_code ec;
    WsClient::connection_ptr con = client.get_connection(Uri(), ec);
    if (ec) return;
    con->set_open_handler([this, text](Handle h) {
      websocketpp::lib::error_code e;
      const std::string junk = text ? std::string("{\"hello\": \"not binary\"}")
                                    : std::string("\x7f\x01\x02") + " not a protocol message";
      client.send(h, junk.data(), junk.size(),
                  text ? websocketpp::frame::opcode::text : websocketpp::frame::opcode::binary, e);
      stats.hostile_sent.fetch_add(1);
      // Closed by the bridge; close it ourselves later in case it is not.
      client.set_timer(3000, [this, h](const websocketpp::lib::error_code&) {
        websocketpp::lib::error_code e2;
        client.close(h, websocketpp::close::status::normal, "", e2);
      });
    });
    client.connect(con);
  }
};

WsViewers::WsViewers(WsViewerOptions options)
    : impl_(std::make_unique<Impl>(std::move(options), stats_)) {}

WsViewers::~WsViewers() { Stop(); }

void WsViewers::Start() {
  for (int i = 0; i < impl_->options.viewers; ++i) {
    // Staggered starts: viewers do not all arrive in the same millisecond.
    impl_->client.set_timer(20L * i,
                            [this](const websocketpp::lib::error_code&) { impl_->Connect(); });
  }
  impl_->thread = std::thread([this] { impl_->client.run(); });
}

void WsViewers::Stop() {
  if (!impl_ || impl_->stopping.exchange(true)) return;
  impl_->client.stop_perpetual();
  impl_->client.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

void WsViewers::SendHostile(bool text) {
  // Everything of the client endpoint happens on its own thread.
  impl_->client.get_io_service().post([this, text] { impl_->Hostile(text); });
}

}  // namespace posecast::soak
