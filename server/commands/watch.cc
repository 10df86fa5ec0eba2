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
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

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
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
}

double Round(double v, double scale) { return std::round(v * scale) / scale; }

int Usage() {
  std::fprintf(stderr,
               "usage: posecast watch HOST:PORT [--seconds S] [--encoding compact|raw] "
               "[--transport udp|tcp] [--udp-port P] [--json]\n");
  return 2;
}

}  // namespace

int RunWatch(Args args) {
  if (args.empty()) return Usage();
  client::ClientOptions options;
  if (!client::ParseAddress(std::string(args[0]), &options.host, &options.port)) {
    std::fprintf(stderr, "posecast watch: expected HOST:PORT, got '%.*s'\n",
                 static_cast<int>(args[0].size()), args[0].data());
    return 2;
  }
  double seconds = 5.0;
  bool json = false;
  std::string encoding = "compact", transport = "udp";
  int udp_port = 0;
  for (size_t i = 1; i < args.size(); ++i) {
    const std::string_view a = args[i];
    const bool has_value = i + 1 < args.size();
    if (a == "--json") {
      json = true;
    } else if (a == "--seconds" && has_value) {
      const std::string v(args[++i]);
      char* end = nullptr;
      seconds = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(seconds > 0.0) || seconds > 86400.0) {
        std::fprintf(stderr, "posecast watch: --seconds: expected a positive number, got '%s'\n", v.c_str());
        return 2;
      }
    } else if (a == "--encoding" && has_value) {
      encoding = std::string(args[++i]);
      if (encoding != "compact" && encoding != "raw") {
        std::fprintf(stderr, "posecast watch: --encoding: expected compact or raw\n");
        return 2;
      }
    } else if (a == "--udp-port" && has_value) {
      const std::string v(args[++i]);
      char* end = nullptr;
      const long p = std::strtol(v.c_str(), &end, 10);
      if (end == v.c_str() || *end != '\0' || p < 1 || p > 65535) {
        std::fprintf(stderr, "posecast watch: --udp-port: expected 1..65535, got '%s'\n", v.c_str());
        return 2;
      }
      udp_port = static_cast<int>(p);
    } else if (a == "--transport" && has_value) {
      transport = std::string(args[++i]);
      if (transport != "tcp" && transport != "udp") {
        std::fprintf(stderr, "posecast watch: --transport: expected udp or tcp\n");
        return 2;
      }
    } else {
      return Usage();
    }
  }
  options.transport = transport == "udp" ? protocol::Transport::kUdp : protocol::Transport::kTcp;
  options.udp_port = static_cast<uint16_t>(udp_port);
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
  if (options.transport == protocol::Transport::kUdp && client.transport() != protocol::Transport::kUdp) {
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
    const int left_ms = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(end - now).count());
    if (!client.Poll(std::max(1, std::min(left_ms, 100))) && !warned) {
      std::fprintf(stderr, "posecast watch: disconnected (%s); reconnecting\n", client.last_error().c_str());
      warned = true;
    }
    if (client.connected()) warned = false;
  }
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  nlohmann::ordered_json out;
  out["seconds"] = seconds;
  out["encoding"] = encoding;
  out["transport"] = client.transport() == protocol::Transport::kUdp ? "udp" : "tcp";
  out["entities"] = nlohmann::ordered_json::array();
  for (auto& [name, s] : stats) {
    std::sort(s.ticks.begin(), s.ticks.end());
    const size_t distinct = static_cast<size_t>(std::unique(s.ticks.begin(), s.ticks.end()) - s.ticks.begin());
    s.ticks.resize(distinct);
    const int64_t span = distinct == 0 ? 0 : static_cast<int64_t>(s.ticks.back()) - s.ticks.front() + 1;
    const int64_t gaps = distinct == 0 ? 0 : span - static_cast<int64_t>(distinct);
    const double bpjt = s.blocks == 0 || s.joints == 0
                            ? 0.0
                            : static_cast<double>(s.bytes) / (static_cast<double>(s.joints) * static_cast<double>(s.blocks));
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
                out["transport"].get<std::string>().c_str(),
                client.reconnects(), static_cast<unsigned long long>(client.decode_failures()));
    if (client.decode_failures() > 0) std::printf("  last problem: %s\n", client.last_error().c_str());
    for (const auto& e : out["entities"]) {
      std::printf("  %s (%s, %d joints): %d frames, %.2f frames/s, %d gaps, %.3f B/joint/tick, latency p50 %.3f ms p99 %.3f ms\n",
                  e["id"].get<std::string>().c_str(), e["rig"].get<std::string>().c_str(),
                  e["joints"].get<int>(), e["frames"].get<int>(), e["frames_per_s"].get<double>(),
                  e["gaps"].get<int>(), e["bytes_per_joint_per_tick"].get<double>(),
                  e["latency_ms"]["p50"].get<double>(), e["latency_ms"]["p99"].get<double>());
    }
  }
  return 0;
}

}  // namespace posecast::cli
