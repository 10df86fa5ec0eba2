// soak_load: everything that happens to posecastd during the soak (tests/soak/soak.py), in one
// process, until --seconds pass or SIGTERM:
//  - viewers that connect and disconnect at random, a third each over TCP and UDP (the client
//    library: hello, time sync, rigs, subscription, decoding, reconnecting after the daemon
//    restarts) and over WebSocket (ws_viewers.h, as the browser does);
//  - a controller that creates and destroys entities and sets parameters of the config's
//    entities, writing every request and its outcome to a ledger (JSON lines, steady-clock
//    nanoseconds) from which soak.py tells what the state directory must have kept;
//  - hostile traffic: garbage, huge or truncated TCP messages, messages out of order, damaged or
//    forged UDP datagrams, junk HTTP to the metrics and web ports, junk WebSocket messages.
// At the end it prints one JSON object of counts on stdout.
//
//   soak_load --port P --token T --ledger FILE [--http-port H] [--metrics-port M]
//             [--seconds S] [--viewers 50] [--fox-entities 500] [--seed N]
//             [--rate-divisor 10]
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "client/lib/client.h"
#include "protocol/datagram.h"
#include "protocol/message_serialize.h"
#include "tests/soak/ws_viewers.h"
#include "tests/support/raw_peer.h"

namespace {

namespace proto = posecast::protocol;
using posecast::testing::RawPeer;
using Steady = std::chrono::steady_clock;

std::atomic<bool> g_stop{false};

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Steady::now().time_since_epoch())
      .count();
}

struct Options {
  uint16_t port = 0, http_port = 0, metrics_port = 0;
  std::string token, ledger;
  double seconds = 1e9;
  int viewers = 50;
  int fox_entities = 500;
  uint64_t seed = 1;
  int rate_divisor = 10;
};

// Sleeps up to `ms`, waking early when the run ends.
void Nap(int64_t ms) {
  const auto end = Steady::now() + std::chrono::milliseconds(ms);
  while (!g_stop && Steady::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(20));
}

// --- viewers through the client library (TCP and UDP) -----------------------------------------

struct ViewerStats {
  std::atomic<uint64_t> connects{0}, connect_failures{0}, sessions_ended{0}, frames{0};
  std::atomic<uint64_t> reconnects{0}, udp_datagrams{0}, udp_rejected{0}, udp_fallbacks{0};
};

void RunViewer(const Options& o, proto::Transport transport, uint64_t seed, ViewerStats& stats) {
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> session_s(2.0, 15.0), pause_s(0.5, 3.0);
  Nap(static_cast<int64_t>(pause_s(random) * 1000));
  while (!g_stop) {
    posecast::client::ClientOptions options;
    options.port = o.port;
    options.transport = transport;
    options.rate_divisor = o.rate_divisor;
    options.reconnect = true;  // sessions that span a daemon restart come back on their own
    options.client_name = transport == proto::Transport::kUdp ? "soak-udp" : "soak-tcp";
    auto client = std::make_unique<posecast::client::Client>(options);
    std::string error;
    if (!client->Connect(&error)) {
      stats.connect_failures.fetch_add(1);
      Nap(1000);
      continue;
    }
    stats.connects.fetch_add(1);
    if (transport == proto::Transport::kUdp && client->transport() != proto::Transport::kUdp) {
      stats.udp_fallbacks.fetch_add(1);
    }
    const auto end =
        Steady::now() + std::chrono::milliseconds(static_cast<int64_t>(session_s(random) * 1000));
    while (!g_stop && Steady::now() < end) client->Poll(20);
    stats.frames.fetch_add(client->frames_decoded());
    stats.reconnects.fetch_add(static_cast<uint64_t>(client->reconnects()));
    stats.udp_datagrams.fetch_add(client->udp_stats().datagrams);
    stats.udp_rejected.fetch_add(client->udp_stats().rejected);
    stats.sessions_ended.fetch_add(1);
    client.reset();
    Nap(static_cast<int64_t>(pause_s(random) * 1000));
  }
}

nlohmann::json ToJson(const ViewerStats& s, int slots) {
  return {{"slots", slots},
          {"connects", s.connects.load()},
          {"connect_failures", s.connect_failures.load()},
          {"sessions_ended", s.sessions_ended.load()},
          {"frames", s.frames.load()},
          {"reconnects", s.reconnects.load()},
          {"udp_datagrams", s.udp_datagrams.load()},
          {"udp_rejected", s.udp_rejected.load()},
          {"udp_fallbacks_to_tcp", s.udp_fallbacks.load()}};
}

// --- the controller ------------------------------------------------------------------------

class Ledger {
 public:
  explicit Ledger(const std::string& path) : file_(std::fopen(path.c_str(), "w")) {}
  ~Ledger() {
    if (file_ != nullptr) std::fclose(file_);
  }
  void Write(nlohmann::json line) {
    line["t_ns"] = NowNs();
    const std::string text = line.dump() + "\n";
    if (file_ != nullptr) {
      std::fwrite(text.data(), 1, text.size(), file_);
      std::fflush(file_);  // soak.py reads it at every kill
    }
  }
  bool ok() const { return file_ != nullptr; }

 private:
  std::FILE* file_;
};

struct ControllerStats {
  std::map<std::string, uint64_t> ok, failed;
  uint64_t reconnects = 0;
};

void RunController(const Options& o, ControllerStats& stats, Ledger& ledger) {
  std::mt19937_64 random(o.seed * 7919 + 1);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::unique_ptr<RawPeer> peer;
  std::map<std::string, uint32_t> fox_ids;
  std::deque<std::pair<std::string, uint32_t>> churn;  // created and not destroyed (newest last)
  uint64_t next_churn = 0;
  auto count = [&](const char* op, bool ok) { ++(ok ? stats.ok : stats.failed)[op]; };
  while (!g_stop) {
    if (peer == nullptr || peer->closed()) {
      peer =
          std::make_unique<RawPeer>(o.port, proto::Role::kController, o.token, "soak-controller");
      if (!peer->ok()) {
        peer.reset();
        Nap(500);
        continue;
      }
      ++stats.reconnects;
      fox_ids.clear();
      churn.clear();
      for (const proto::EntityEntry& e : peer->List()) {
        if (e.name.rfind("fox", 0) == 0) fox_ids[e.name] = e.entity_id;
        if (e.name.rfind("churn", 0) == 0) churn.emplace_back(e.name, e.entity_id);
      }
    }
    std::string error;
    const double pick = unit(random);
    if (pick < 0.3 && churn.size() < 40) {
      proto::EntityCreate create;
      create.name = "churn" + std::to_string(o.seed) + "_" + std::to_string(next_churn++);
      create.graph = "fox";
      create.placement.translation[0] = static_cast<float>(unit(random) * 20000.0);
      create.placement.translation[2] = -3000.0f - static_cast<float>(unit(random) * 3000.0);
      uint32_t id = 0;
      const bool ok = peer->Request(create, &error, &id) == proto::MessageType::kEntityCreated;
      count("create", ok);
      if (ok) churn.emplace_back(create.name, id);
      ledger.Write(
          {{"op", "create"}, {"name", create.name}, {"id", id}, {"ok", ok}, {"error", error}});
    } else if (pick < 0.55 && !churn.empty()) {
      const size_t at =
          static_cast<size_t>(unit(random) * static_cast<double>(churn.size())) % churn.size();
      const auto [name, id] = churn[at];
      churn.erase(churn.begin() + static_cast<long>(at));
      proto::EntityDestroy destroy;
      destroy.entity_id = id;
      const bool ok = peer->Request(destroy, &error) == proto::MessageType::kOk;
      count("destroy", ok);
      ledger.Write({{"op", "destroy"}, {"name", name}, {"id", id}, {"ok", ok}, {"error", error}});
    } else if (!fox_ids.empty()) {
      auto it = fox_ids.begin();
      std::advance(it, static_cast<long>(unit(random) * static_cast<double>(fox_ids.size())) %
                           static_cast<long>(fox_ids.size()));
      proto::SetParameter set;
      set.entity_id = it->second;
      set.name = "speed";
      set.value.type = proto::ParamType::kFloat;
      // Fox units per second, within the graph's [0, 400]; a whole number, exact in a float.
      set.value.f[0] = static_cast<float>(static_cast<int>(unit(random) * 400.0));
      const bool ok = peer->Request(set, &error) == proto::MessageType::kOk;
      count("set", ok);
      ledger.Write({{"op", "set"},
                    {"name", it->first},
                    {"id", it->second},
                    {"param", "speed"},
                    {"value", set.value.f[0]},
                    {"ok", ok},
                    {"error", error}});
    }
    Nap(150 + static_cast<int64_t>(unit(random) * 200));
  }
}

// --- hostile traffic -----------------------------------------------------------------------

struct HostileStats {
  std::map<std::string, uint64_t> sent;
  uint64_t closed_by_daemon = 0, still_open_at_end = 0;
};

class Hostile {
 public:
  Hostile(const Options& o, posecast::soak::WsViewers* ws)
      : o_(o), ws_(ws), random_(o.seed * 31 + 7) {}

  void Run(HostileStats& stats) {
    std::uniform_int_distribution<int> kind(0, 11);
    while (!g_stop) {
      Reap(stats, false);
      switch (kind(random_)) {
        case 0:
          Tcp(stats, "tcp_garbage", Junk(64));
          break;
        case 1:
          Tcp(stats, "tcp_huge_length", {0xF0, 0xFF, 0xFF, 0xFF, 1});
          break;
        case 2:
          Tcp(stats, "tcp_oversized_header", {0x00, 0x20, 0x00, 0x00, 5});
          break;
        case 3: {
          std::vector<uint8_t> hello = proto::EncodeMessage(proto::Hello{});
          hello.resize(6);
          Tcp(stats, "tcp_truncated_hello", hello);  // then silence: the handshake timeout
          break;
        }
        case 4:
          Tcp(stats, "tcp_out_of_order", proto::EncodeMessage(proto::Subscribe{}));
          break;
        case 5: {
          std::vector<uint8_t> bytes = proto::EncodeMessage(proto::Hello{});
          const std::vector<uint8_t> bad = {
              2, 0, 0, 0, static_cast<uint8_t>(proto::MessageType::kPing), 7};
          bytes.insert(bytes.end(), bad.begin(), bad.end());
          Tcp(stats, "tcp_malformed_after_hello", bytes);
          break;
        }
        case 6:
          Udp(stats, "udp_garbage", Junk(1 + static_cast<size_t>(random_() % 1400)));
          break;
        case 7: {
          std::vector<uint8_t> d = Junk(64);  // looks like a datagram, fails its checksum
          d[0] = proto::kDatagramMagic0;
          d[1] = proto::kDatagramMagic1;
          d[2] = proto::kDatagramVersion;
          d[3] = static_cast<uint8_t>(proto::DatagramType::kFrameAck);
          Udp(stats, "udp_bad_checksum", d);
          break;
        }
        case 8: {
          // A well-formed, sealed bind with a made-up session and cookie.
          std::vector<uint8_t> d(proto::kMinBindBytes);
          proto::DatagramHeader h;
          h.type = proto::DatagramType::kBind;
          h.sequence = static_cast<uint16_t>(random_());
          proto::DatagramBind bind;
          bind.session_id = random_();
          for (auto& b : bind.cookie) b = static_cast<uint8_t>(random_());
          const size_t n =
              proto::WriteBind(bind, std::span<uint8_t>(d).subspan(proto::kDatagramHeaderBytes));
          d.resize(proto::kDatagramHeaderBytes + n);
          if (n > 0 && proto::SealDatagram(h, d)) Udp(stats, "udp_forged_bind", d);
          break;
        }
        case 9:
          if (o_.metrics_port != 0) Http(stats, "http_metrics_junk", o_.metrics_port);
          break;
        case 10:
          if (o_.http_port != 0) Http(stats, "http_web_junk", o_.http_port);
          break;
        default:
          if (ws_ != nullptr) {
            const bool text = (random_() & 1) != 0;
            ws_->SendHostile(text);
            ++stats.sent[text ? "ws_text_message" : "ws_junk_binary"];
          }
          break;
      }
      Nap(200 + static_cast<int64_t>(random_() % 400));
    }
    Reap(stats, true);
  }

 private:
  struct Open {
    int fd;
    int64_t close_at_ns;
  };
  std::vector<uint8_t> Junk(size_t n) {
    std::vector<uint8_t> out(n);
    for (auto& b : out) b = static_cast<uint8_t>(random_());
    return out;
  }
  void Tcp(HostileStats& stats, const char* what, const std::vector<uint8_t>& bytes) {
    const int fd = posecast::testing::RawConnect(o_.port);
    if (fd < 0) return;  // the daemon is restarting
    posecast::testing::SendAll(fd, bytes);
    ++stats.sent[what];
    // Kept open a while (the daemon should close it first); closed by us after 8 s at most.
    open_.push_back({fd, NowNs() + 8'000'000'000});
  }
  void Udp(HostileStats& stats, const char* what, const std::vector<uint8_t>& bytes) {
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(o_.port);
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::sendto(fd, bytes.data(), bytes.size(), 0, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
    ::close(fd);
    ++stats.sent[what];
  }
  void Http(HostileStats& stats, const char* what, uint16_t port) {
    const int fd = posecast::testing::RawConnect(port);
    if (fd < 0) return;
    std::vector<uint8_t> bytes;
    if (random_() & 1) {
      const std::string junk = "GET /../../etc/passwd HTTP/1.1\r\nHost: x\r\n\r\n";
      bytes.assign(junk.begin(), junk.end());
    } else {
      bytes = Junk(200);
    }
    posecast::testing::SendAll(fd, bytes);
    ++stats.sent[what];
    open_.push_back({fd, NowNs() + 8'000'000'000});
  }
  // Counts the hostile connections the daemon closed; closes ours when their time is up.
  void Reap(HostileStats& stats, bool all) {
    const int64_t now = NowNs();
    std::erase_if(open_, [&](const Open& c) {
      char buffer[4096];
      ssize_t n;
      while ((n = ::recv(c.fd, buffer, sizeof buffer, MSG_DONTWAIT)) > 0) {
      }
      const bool closed = n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK);
      if (closed) ++stats.closed_by_daemon;
      if (closed || all || now >= c.close_at_ns) {
        if (!closed) ++stats.still_open_at_end;
        ::close(c.fd);
        return true;
      }
      return false;
    });
  }

  const Options& o_;
  posecast::soak::WsViewers* ws_;
  std::mt19937_64 random_;
  std::vector<Open> open_;
};

int Usage(const char* problem) {
  std::fprintf(stderr,
               "soak_load: %s\nusage: soak_load --port P --token T --ledger FILE [--http-port H] "
               "[--metrics-port M] [--seconds S] [--viewers 50] [--fox-entities 500] [--seed N] "
               "[--rate-divisor 10]\n",
               problem);
  return 2;
}

// A WebSocket message is one protocol message without its u32 length prefix (type + payload).
std::vector<uint8_t> Unframed(std::vector<uint8_t> framed) {
  framed.erase(framed.begin(), framed.begin() + 4);
  return framed;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--port")
      o.port = static_cast<uint16_t>(std::stoi(v));
    else if (a == "--http-port")
      o.http_port = static_cast<uint16_t>(std::stoi(v));
    else if (a == "--metrics-port")
      o.metrics_port = static_cast<uint16_t>(std::stoi(v));
    else if (a == "--token")
      o.token = v;
    else if (a == "--ledger")
      o.ledger = v;
    else if (a == "--seconds")
      o.seconds = std::stod(v);
    else if (a == "--viewers")
      o.viewers = std::stoi(v);
    else if (a == "--fox-entities")
      o.fox_entities = std::stoi(v);
    else if (a == "--seed")
      o.seed = std::stoull(v);
    else if (a == "--rate-divisor")
      o.rate_divisor = std::stoi(v);
    else
      return Usage(("unknown option " + a).c_str());
  }
  if (argc % 2 == 0) return Usage("every option takes a value");
  if (o.port == 0 || o.token.empty() || o.ledger.empty())
    return Usage("--port, --token and --ledger are required");
  std::signal(SIGPIPE, SIG_IGN);
  std::signal(SIGTERM, [](int) { g_stop = true; });
  std::signal(SIGINT, [](int) { g_stop = true; });
  Ledger ledger(o.ledger);
  if (!ledger.ok()) return Usage(("cannot write " + o.ledger).c_str());

  const int ws_count = o.http_port != 0 ? o.viewers / 3 : 0;
  const int udp_count = (o.viewers - ws_count) / 2;
  const int tcp_count = o.viewers - ws_count - udp_count;
  ViewerStats tcp, udp;
  std::unique_ptr<posecast::soak::WsViewers> ws;
  if (ws_count > 0) {
    posecast::soak::WsViewerOptions w;
    w.port = o.http_port;
    w.viewers = ws_count;
    w.seed = o.seed * 131 + 3;
    proto::Hello hello;
    hello.client_name = "soak-ws";
    w.hello = Unframed(proto::EncodeMessage(hello));
    proto::Subscribe subscribe;
    subscribe.request_id = 1;
    subscribe.encoding = 1;  // compact, never acknowledged: keyframes, as a browser that lags
    subscribe.rate_divisor = static_cast<uint8_t>(o.rate_divisor);
    w.subscribe = Unframed(proto::EncodeMessage(subscribe));
    w.frame_type = static_cast<uint8_t>(proto::MessageType::kPaletteFrame);
    ws = std::make_unique<posecast::soak::WsViewers>(std::move(w));
    ws->Start();
  }
  std::vector<std::thread> threads;
  for (int i = 0; i < tcp_count; ++i) {
    threads.emplace_back([&, i] { RunViewer(o, proto::Transport::kTcp, o.seed * 1000 + i, tcp); });
  }
  for (int i = 0; i < udp_count; ++i) {
    threads.emplace_back([&, i] { RunViewer(o, proto::Transport::kUdp, o.seed * 2000 + i, udp); });
  }
  ControllerStats controller;
  threads.emplace_back([&] { RunController(o, controller, ledger); });
  HostileStats hostile;
  Hostile hostile_peer(o, ws.get());
  threads.emplace_back([&] { hostile_peer.Run(hostile); });

  const auto end = Steady::now() + std::chrono::duration<double>(o.seconds);
  while (!g_stop && Steady::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  g_stop = true;
  for (std::thread& t : threads) t.join();
  if (ws) ws->Stop();

  nlohmann::ordered_json out;
  out["viewers"]["tcp"] = ToJson(tcp, tcp_count);
  out["viewers"]["udp"] = ToJson(udp, udp_count);
  if (ws) {
    const posecast::soak::WsViewerStats& s = ws->stats();
    out["viewers"]["ws"] = {{"slots", ws_count},
                            {"connects", s.connects.load()},
                            {"connect_failures", s.connect_failures.load()},
                            {"closed_by_us", s.closed_by_us.load()},
                            {"closed_by_daemon", s.closed_by_daemon.load()},
                            {"messages", s.messages.load()},
                            {"frames", s.frames.load()},
                            {"bytes", s.bytes.load()}};
  }
  out["controller"] = {
      {"ok", controller.ok}, {"failed", controller.failed}, {"connections", controller.reconnects}};
  out["hostile"] = {{"sent", hostile.sent},
                    {"closed_by_daemon", hostile.closed_by_daemon},
                    {"closed_by_us", hostile.still_open_at_end}};
  if (ws) out["hostile"]["sent"]["ws_hostile_opened"] = ws->stats().hostile_sent.load();
  std::printf("%s\n", out.dump().c_str());
  return 0;
}
