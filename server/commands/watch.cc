// `posecast watch HOST:PORT [--seconds S] [--encoding compact|raw] [--transport udp|tcp]
//                           [--udp-port P] [--json]`
// Subscribes to every entity at the full tick rate for S seconds (default 5) and reports per
// entity: distinct ticks received, frames/s, gaps, bytes per joint per tick (all frame bytes
// received / (joints * frames)) and latency from the tick's server time (after time sync) to
// decode. Frames come over UDP by default (falling back to TCP, with a warning, when the daemon
// does not answer the UDP bind); --transport tcp keeps them on the TCP stream. --udp-port sends
// the UDP side to another port of the host (e.g. a posecast-netsim proxy). "transport" in the
// output is the transport the frames actually used. With --json stdout holds exactly one JSON
// object.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "client/cli/values.h"
#include "client/lib/client.h"
#include "server/commands/commands.h"

namespace posecast::cli {

namespace {

struct EntityStats {
  std::string rig;
  int joints = 0;
  std::vector<uint32_t> ticks;
  size_t bytes = 0;
  size_t blocks = 0;
  std::vector<double> latency_ms;
};

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i =
      std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
}

double Round(double v, double scale) { return std::round(v * scale) / scale; }

struct WatchOptions {
  client::ClientOptions client;
  double seconds = 5.0;
  bool json = false;
  std::string encoding = "compact", transport = "udp";
};

int Watch(WatchOptions& o) {
  client::ClientOptions& options = o.client;
  const double seconds = o.seconds;
  const bool json = o.json;
  const std::string& encoding = o.encoding;
  const std::string& transport = o.transport;
  options.transport = transport == "udp" ? protocol::Transport::kUdp : protocol::Transport::kTcp;
  options.encoding = encoding == "raw" ? protocol::Encoding::kRaw : protocol::Encoding::kCompact;
  options.client_name = "posecast-watch";
  options.reconnect = true;
  client::Client client(options);
  std::map<std::string, EntityStats> stats;  // by entity name
  client.on_frame = [&](const client::FrameInfo& info) {
    const client::EntityState* e = client.FindEntity(info.entity_id);
    if (e == nullptr) return;
    EntityStats& s = stats[e->name];
    s.rig = e->rig;
    s.joints = e->rig_state->codec.num_joints();
    s.ticks.push_back(info.tick);
    s.bytes += info.bytes;
    ++s.blocks;
    s.latency_ms.push_back(info.latency_ns / 1e6);
  };
  std::string error;
  if (!client.Connect(&error)) {
    std::fprintf(stderr, "posecast watch: %s\n", error.c_str());
    return 1;
  }
  if (options.transport == protocol::Transport::kUdp &&
      client.transport() != protocol::Transport::kUdp) {
    std::fprintf(stderr, "posecast watch: %s\n", client.last_error().c_str());
  }
  for (const auto& e : client.entities()) {
    EntityStats& s = stats[e->name];
    s.rig = e->rig;
    s.joints = e->rig_state->codec.num_joints();
  }
  const auto start = std::chrono::steady_clock::now();
  const auto end = start + std::chrono::duration<double>(seconds);
  bool warned = false;
  while (true) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= end) break;
    const int left_ms =
        static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(end - now).count());
    if (!client.Poll(std::max(1, std::min(left_ms, 100))) && !warned) {
      std::fprintf(stderr, "posecast watch: disconnected (%s); reconnecting\n",
                   client.last_error().c_str());
      warned = true;
    }
    if (client.connected()) warned = false;
  }
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  nlohmann::ordered_json out;
  out["seconds"] = seconds;
  out["encoding"] = encoding;
  out["transport"] = client.transport() == protocol::Transport::kUdp ? "udp" : "tcp";
  out["entities"] = nlohmann::ordered_json::array();
  for (auto& [name, s] : stats) {
    std::sort(s.ticks.begin(), s.ticks.end());
    const size_t distinct =
        static_cast<size_t>(std::unique(s.ticks.begin(), s.ticks.end()) - s.ticks.begin());
    s.ticks.resize(distinct);
    const int64_t span =
        distinct == 0 ? 0 : static_cast<int64_t>(s.ticks.back()) - s.ticks.front() + 1;
    const int64_t gaps = distinct == 0 ? 0 : span - static_cast<int64_t>(distinct);
    const double bpjt = s.blocks == 0 || s.joints == 0
                            ? 0.0
                            : static_cast<double>(s.bytes) /
                                  (static_cast<double>(s.joints) * static_cast<double>(s.blocks));
    nlohmann::ordered_json e;
    e["id"] = name;
    e["rig"] = s.rig;
    e["joints"] = s.joints;
    e["frames"] = distinct;
    e["frames_per_s"] = Round(static_cast<double>(distinct) / elapsed, 100.0);
    e["gaps"] = gaps;
    e["bytes_per_joint_per_tick"] = Round(bpjt, 1000.0);
    e["latency_ms"] = {{"p50", Round(Percentile(s.latency_ms, 0.5), 1000.0)},
                       {"p99", Round(Percentile(s.latency_ms, 0.99), 1000.0)}};
    out["entities"].push_back(std::move(e));
  }
  if (json) {
    std::printf("%s\n", out.dump().c_str());
  } else {
    std::printf("watched %s:%u for %.1f s (%s over %s, %d reconnects, %llu blocks not decoded)\n",
                options.host.c_str(), options.port, elapsed, encoding.c_str(),
                out["transport"].get<std::string>().c_str(), client.reconnects(),
                static_cast<unsigned long long>(client.decode_failures()));
    if (client.decode_failures() > 0)
      std::printf("  last problem: %s\n", client.last_error().c_str());
    for (const auto& e : out["entities"]) {
      std::printf(
          "  %s (%s, %d joints): %d frames, %.2f frames/s, %d gaps, %.3f B/joint/tick, latency p50 "
          "%.3f ms p99 %.3f ms\n",
          e["id"].get<std::string>().c_str(), e["rig"].get<std::string>().c_str(),
          e["joints"].get<int>(), e["frames"].get<int>(), e["frames_per_s"].get<double>(),
          e["gaps"].get<int>(), e["bytes_per_joint_per_tick"].get<double>(),
          e["latency_ms"]["p50"].get<double>(), e["latency_ms"]["p99"].get<double>());
    }
  }
  return 0;
}

}  // namespace

void AddWatch(CommandLine& cl, CLI::App& parent) {
  auto o = std::make_shared<WatchOptions>();
  CLI::App& cmd =
      cl.Add(parent, "watch", "subscribes to every entity and reports the stream's statistics",
             Usage{"posecast watch",
                   "usage: posecast watch HOST:PORT [--seconds S] [--encoding compact|raw] "
                   "[--transport udp|tcp] [--udp-port P] [--json]"},
             [o] { return Watch(*o); });
  AddValue<client::ClientOptions>(
      cmd, "ADDRESS", &o->client,
      [](const std::string& text, client::ClientOptions* c) {
        return client::ParseAddress(text, &c->host, &c->port);
      },
      "HOST:PORT", "posecastd's address (HOST:PORT)")
      ->required()
      ->type_name("");
  AddValue<double>(
      cmd, "--seconds", &o->seconds,
      [](const std::string& text, double* s) {
        return ParseNumber(text, s) && *s > 0.0 && *s <= 86400.0;
      },
      "a positive number", "how long to watch (default 5)")
      ->type_name("S");
  AddValue<std::string>(
      cmd, "--encoding", &o->encoding,
      [](const std::string& text, std::string* e) {
        *e = text;
        return text == "compact" || text == "raw";
      },
      "compact or raw", "frame encoding to subscribe with (default compact)")
      ->type_name("compact|raw");
  AddValue<std::string>(
      cmd, "--transport", &o->transport,
      [](const std::string& text, std::string* t) {
        *t = text;
        return text == "udp" || text == "tcp";
      },
      "udp or tcp", "where frames travel (default udp; falls back to tcp with a warning)")
      ->type_name("udp|tcp");
  AddCount(cmd, "--udp-port", &o->client.udp_port, 1, 65535,
           "send the UDP side to this port of the host (e.g. a posecast-netsim proxy)")
      ->type_name("P");
  cmd.add_flag("--json", o->json, "print exactly one JSON object on stdout");
}

}  // namespace posecast::cli
