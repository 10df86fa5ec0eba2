// posecastd configuration: command-line flags and an optional TOML file (rigs, graphs,
// entities, listen addresses, tick rate, tokens, limits). Parsing never throws: every problem is
// reported at once, each naming the file and key.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "server/daemon/bindings.h"
#include "server/daemon/rig_asset.h"

namespace posecast::daemon {

struct HostPort {
  std::string host = "127.0.0.1";
  uint16_t port = 0;
  std::string ToString() const;
};

// "HOST:PORT" (IPv4 literal or name, port 0..65535; "[v6]:port" accepted). False on error.
bool ParseHostPort(std::string_view text, HostPort* out);
// "10s", "2m", "1h", "250ms", "1.5s" -> nanoseconds (> 0). False on error.
bool ParseDuration(std::string_view text, int64_t* out_ns);

struct Limits {
  int max_clients = 256;
  int64_t handshake_timeout_ns = 5'000'000'000;
  uint32_t max_message_bytes = 65536;     // client -> server, type byte + payload
  int max_messages_per_second = 2000;     // sustained, per session
  int message_burst = 4000;               // token bucket depth
  int send_queue_frames = 8;              // per session, frames waiting (old ones dropped)
  size_t send_queue_bytes = 8u << 20;     // per session, control replies waiting
  int64_t write_stall_timeout_ns = 5'000'000'000;  // a write in flight this long: disconnect
  int history_ticks = 120;                // pose history per entity
  int max_entities = 1024;                // live entities (config + EntityCreate), <= 65536
};

struct RigConfig {
  RigConfig() = default;
  RigConfig(std::string n, std::string p, std::vector<CapsuleOverride> c = {})
      : name(std::move(n)), path(std::move(p)), capsules(std::move(c)) {}
  std::string name;
  std::string path;  // "default" or a glTF path (relative to the config file)
  std::vector<CapsuleOverride> capsules;  // [rigs.NAME.capsules]: hit capsule overrides
};

struct GraphConfig {
  std::string name;
  std::string path;  // "default" (the embedded default graph) or a TOML graph file
  std::string rig;   // rig name in the config
};

// VMC (OSC over UDP) links of an entity (server/daemon/vmc_live.h), as written in its
// [[entities]] table: vmc = { out = "HOST:PORT" } or vmc = { in = "HOST:PORT" }, or a
// [entities.vmc] table with the options below.
struct VmcEntityConfig {
  std::optional<HostPort> in;        // receive a performer (bind here; "PORT" alone: 127.0.0.1)
  std::optional<HostPort> out;       // send this entity's pose there every tick
  std::vector<std::string> sources;  // IP literals allowed to send (empty: loopback only)
  float weight = 1.0f;               // of every received bone's override
  // HumanBodyBones names the input takes ("Name/*": the bone and every humanoid bone below it);
  // empty: every mapped bone. The graph's override_mask applies on top.
  std::vector<std::string> mask;
  int64_t hold_ns = 2'000'000'000;  // a bone holds its last value this long after its last message
  int64_t fade_ns = 500'000'000;    // then fades back to the graph over this long
  std::vector<std::pair<std::string, std::string>> bones;        // bone name -> joint name
  std::vector<std::pair<std::string, std::string>> blendshapes;  // VMC name -> morph name
  std::string where;  // "line N: entities[i].vmc", for problems found once rigs are loaded
  bool empty() const { return !in && !out; }
};

struct EntityConfig {
  std::string id;
  std::string graph = "default";
  float position[3] = {0, 0, 0};
  float rotation[4] = {0, 0, 0, 1};  // x, y, z, w
  float scale = 1.0f;
  bool wander = false;  // the demo behaviour: `speed` wanders, `wave` fires now and then
  uint64_t seed = 1;
  // Initial parameter values by name: numbers, booleans, enum names, [x, y].
  struct Param {
    std::string name;
    enum class Kind { kNumber, kBool, kString, kVec2 } kind = Kind::kNumber;
    double number = 0;
    bool boolean = false;
    std::string text;
    float vec[2] = {0, 0};
  };
  std::vector<Param> params;
  EntityInputConfig input;  // controller, record, bindings (server/daemon/bindings.h)
  VmcEntityConfig vmc;
};

struct DaemonConfig {
  HostPort listen{"127.0.0.1", 7430};
  std::optional<HostPort> metrics;
  // The UDP endpoint HelloAnswer names when clients must not send to the host and port they
  // reached over TCP (a UDP port mapped elsewhere than the TCP one).
  std::optional<HostPort> advertise_udp;
  std::optional<std::filesystem::path> state_dir;
  int64_t state_interval_ns = 5'000'000'000;
  int tick_rate_hz = 60;
  int workers = 0;  // evaluation threads besides the tick thread; 0 = cores - 1
  std::vector<std::string> controller_tokens;  // empty: one random token at start
  Limits limits;
  std::vector<RigConfig> rigs;      // "default" is always present
  std::vector<GraphConfig> graphs;  // "default" is always present
  std::vector<EntityConfig> entities;
  bool entities_declared = false;   // false: the demo entity is served
  std::filesystem::path base_dir;   // for relative paths in the file
};

struct ConfigResult {
  std::optional<DaemonConfig> config;
  std::vector<std::string> problems;
};

// Parses TOML text (label names it in problems) on top of the defaults; paths resolve against
// base_dir. Keys:
//   listen = "H:P"  metrics = "H:P"  advertise_udp = "H:P"  state_dir = "DIR"  state_interval = "5s"
//   tick_rate = 60  workers = 1  controller_tokens = ["t1", ...]  (or controller_token = "t")
//   [limits] max_clients, handshake_timeout ("5s"), max_message_bytes, max_messages_per_second,
//            message_burst, send_queue_frames, send_queue_bytes, write_stall_timeout,
//            history_ticks, max_entities
//   [rigs.NAME] path = "x.glb"            [graphs.NAME] path = "g.toml" rig = "NAME"
//   [[entities]] id, graph, position = [x,y,z], rotation = [x,y,z,w], scale, wander, seed,
//                params = { speed = 1.5, mode = "run", aim = [0.1, 0.2] },
//                vmc = { in = "H:P", out = "H:P", sources, weight, mask, hold, fade, bones,
//                        blendshapes } (vmc_toml.h)
ConfigResult ParseConfig(std::string_view text, std::string_view label,
                         const std::filesystem::path& base_dir);
// Reads and parses a file (label = file name, base_dir = its folder).
ConfigResult LoadConfigFile(const std::filesystem::path& path);

// The entity served when the config declares none: id `demo` on the default graph, wandering.
EntityConfig DemoEntity();

}  // namespace posecast::daemon
