#include "server/daemon/config.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include <toml++/toml.h>

#include "server/daemon/bindings_toml.h"
#include "server/daemon/vmc_toml.h"

namespace posecast::daemon {

std::string HostPort::ToString() const {
  if (host.find(':') != std::string::npos) return "[" + host + "]:" + std::to_string(port);
  return host + ":" + std::to_string(port);
}

bool ParseHostPort(std::string_view text, HostPort* out) {
  std::string_view host, port;
  if (!text.empty() && text.front() == '[') {
    const size_t close = text.find(']');
    if (close == std::string_view::npos || close + 1 >= text.size() || text[close + 1] != ':') {
      return false;
    }
    host = text.substr(1, close - 1);
    port = text.substr(close + 2);
  } else {
    const size_t colon = text.rfind(':');
    if (colon == std::string_view::npos) return false;
    host = text.substr(0, colon);
    port = text.substr(colon + 1);
    if (host.find(':') != std::string_view::npos) return false;
  }
  if (host.empty() || port.empty() || host.size() > 253) return false;
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
  if (ec != std::errc() || end != port.data() + port.size() || value > 65535) return false;
  out->host = std::string(host);
  out->port = static_cast<uint16_t>(value);
  return true;
}

bool ParseDuration(std::string_view text, int64_t* out_ns) {
  size_t unit = 0;
  while (unit < text.size() && ((text[unit] >= '0' && text[unit] <= '9') || text[unit] == '.')) {
    ++unit;
  }
  if (unit == 0 || unit > 20) return false;
  double value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + unit, value);
  if (ec != std::errc() || end != text.data() + unit) return false;
  const std::string_view suffix = text.substr(unit);
  double scale = 0;
  if (suffix == "ms") scale = 1e6;
  else if (suffix == "s") scale = 1e9;
  else if (suffix == "m") scale = 60e9;
  else if (suffix == "h") scale = 3600e9;
  else return false;
  const double ns = value * scale;
  if (!std::isfinite(ns) || ns < 1.0 || ns > 9.0e18) return false;
  *out_ns = static_cast<int64_t>(ns);
  return true;
}

EntityConfig DemoEntity() {
  EntityConfig demo;
  demo.id = "demo";
  demo.graph = "default";
  demo.wander = true;
  demo.seed = 7430;
  return demo;
}

namespace {

bool ValidName(std::string_view name) {
  if (name.empty() || name.size() > 64) return false;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.';
    if (!ok) return false;
  }
  return true;
}

class Parser {
 public:
  Parser(std::string_view label, std::vector<std::string>* problems)
      : label_(label), problems_(problems) {}

  void Problem(std::string_view place, std::string_view message) {
    problems_->push_back(std::string(label_) + ": " + std::string(place) + ": " +
                         std::string(message));
  }

  bool String(const toml::node& node, std::string_view place, std::string* out) {
    if (const auto* s = node.as_string()) {
      *out = s->get();
      return true;
    }
    Problem(place, "expected a string");
    return false;
  }
  bool Int(const toml::node& node, std::string_view place, int64_t min, int64_t max,
           int64_t* out) {
    const auto* i = node.as_integer();
    if (i == nullptr) {
      Problem(place, "expected an integer");
      return false;
    }
    if (i->get() < min || i->get() > max) {
      Problem(place, "must be in [" + std::to_string(min) + ", " + std::to_string(max) + "]");
      return false;
    }
    *out = i->get();
    return true;
  }
  bool Number(const toml::node& node, std::string_view place, double* out) {
    if (const auto* f = node.as_floating_point()) {
      *out = f->get();
    } else if (const auto* i = node.as_integer()) {
      *out = static_cast<double>(i->get());
    } else {
      Problem(place, "expected a number");
      return false;
    }
    if (!std::isfinite(*out) || std::fabs(*out) > 1e9) {
      Problem(place, "must be a finite number of magnitude <= 1e9");
      return false;
    }
    return true;
  }
  bool Duration(const toml::node& node, std::string_view place, int64_t* out) {
    std::string text;
    if (!String(node, place, &text)) return false;
    if (!ParseDuration(text, out)) {
      Problem(place, "expected a duration such as \"5s\", \"250ms\" or \"2m\"");
      return false;
    }
    return true;
  }
  bool Address(const toml::node& node, std::string_view place, HostPort* out) {
    std::string text;
    if (!String(node, place, &text)) return false;
    if (!ParseHostPort(text, out)) {
      Problem(place, "expected HOST:PORT");
      return false;
    }
    return true;
  }
  bool Floats(const toml::node& node, std::string_view place, float* out, size_t n) {
    const auto* array = node.as_array();
    if (array == nullptr || array->size() != n) {
      Problem(place, "expected an array of " + std::to_string(n) + " numbers");
      return false;
    }
    for (size_t i = 0; i < n; ++i) {
      double v = 0;
      if (!Number(*array->get(i), std::string(place) + "[" + std::to_string(i) + "]", &v)) {
        return false;
      }
      out[i] = static_cast<float>(v);
    }
    return true;
  }

 private:
  std::string_view label_;
  std::vector<std::string>* problems_;
};

void ParseLimits(Parser& p, const toml::table& table, Limits& limits) {
  for (auto&& [key_node, node] : table) {
    const std::string key(key_node.str());
    const std::string place = "limits." + key;
    int64_t v = 0;
    if (key == "max_clients") {
      if (p.Int(node, place, 1, 65536, &v)) limits.max_clients = static_cast<int>(v);
    } else if (key == "handshake_timeout") {
      p.Duration(node, place, &limits.handshake_timeout_ns);
    } else if (key == "write_stall_timeout") {
      p.Duration(node, place, &limits.write_stall_timeout_ns);
    } else if (key == "max_message_bytes") {
      if (p.Int(node, place, 1024, 1 << 20, &v)) limits.max_message_bytes = static_cast<uint32_t>(v);
    } else if (key == "max_messages_per_second") {
      if (p.Int(node, place, 1, 1000000, &v)) limits.max_messages_per_second = static_cast<int>(v);
    } else if (key == "message_burst") {
      if (p.Int(node, place, 1, 1000000, &v)) limits.message_burst = static_cast<int>(v);
    } else if (key == "send_queue_frames") {
      if (p.Int(node, place, 2, 1024, &v)) limits.send_queue_frames = static_cast<int>(v);
    } else if (key == "send_queue_bytes") {
      if (p.Int(node, place, 65536, int64_t{1} << 32, &v)) limits.send_queue_bytes = static_cast<size_t>(v);
    } else if (key == "history_ticks") {
      if (p.Int(node, place, 1, 100000, &v)) limits.history_ticks = static_cast<int>(v);
    } else if (key == "max_entities") {
      if (p.Int(node, place, 1, 65536, &v)) limits.max_entities = static_cast<int>(v);
    } else {
      p.Problem(place, "unknown key");
    }
  }
}

void ParseEntity(Parser& p, const toml::table& table, const std::string& place,
                 EntityConfig& entity) {
  for (auto&& [key_node, node] : table) {
    const std::string key(key_node.str());
    const std::string at = place + "." + key;
    if (key == "id") {
      if (p.String(node, at, &entity.id) && !ValidName(entity.id)) {
        p.Problem(at, "must be 1-64 characters of [A-Za-z0-9_.-]");
      }
    } else if (key == "graph") {
      p.String(node, at, &entity.graph);
    } else if (key == "position") {
      p.Floats(node, at, entity.position, 3);
    } else if (key == "rotation") {
      if (p.Floats(node, at, entity.rotation, 4)) {
        const float* q = entity.rotation;
        const float len2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
        if (std::fabs(len2 - 1.0f) > 1e-3f) p.Problem(at, "must be a unit quaternion [x, y, z, w]");
      }
    } else if (key == "scale") {
      double s = 0;
      if (p.Number(node, at, &s)) {
        if (s <= 0 || s > 1e6) p.Problem(at, "must be in (0, 1e6]");
        entity.scale = static_cast<float>(s);
      }
    } else if (key == "wander") {
      if (const auto* b = node.as_boolean()) entity.wander = b->get();
      else p.Problem(at, "expected true or false");
    } else if (key == "seed") {
      int64_t v = 0;
      if (p.Int(node, at, 0, INT64_MAX, &v)) entity.seed = static_cast<uint64_t>(v);
    } else if (key == "params") {
      const auto* params = node.as_table();
      if (params == nullptr) {
        p.Problem(at, "expected a table of parameter values");
        continue;
      }
      for (auto&& [name_node, value] : *params) {
        EntityConfig::Param param;
        param.name = std::string(name_node.str());
        const std::string vat = at + "." + param.name;
        if (value.is_boolean()) {
          param.kind = EntityConfig::Param::Kind::kBool;
          param.boolean = value.as_boolean()->get();
        } else if (value.is_string()) {
          param.kind = EntityConfig::Param::Kind::kString;
          param.text = value.as_string()->get();
        } else if (value.is_array()) {
          param.kind = EntityConfig::Param::Kind::kVec2;
          if (!p.Floats(value, vat, param.vec, 2)) continue;
        } else if (!p.Number(value, vat, &param.number)) {
          continue;
        }
        entity.params.push_back(std::move(param));
      }
    } else if (key == "vmc") {
      ParseEntityVmc(
          node, at, [&p](std::string_view where, std::string_view what) { p.Problem(where, what); },
          entity.vmc);
    } else if (key == "controller" || key == "record" || key == "bindings") {
      ParseEntityInput(key, node, at,
                       [&p](std::string_view where, std::string_view what) { p.Problem(where, what); },
                       entity.input);
    } else {
      p.Problem(at, "unknown key");
    }
  }
  if (entity.id.empty()) p.Problem(place, "missing id");
}

// [rigs.NAME.capsules] JOINT = { radius = R, from = [x, y, z], to = [x, y, z] }: the joint's
// hit capsule radius (0: none) and/or its segment ends in the joint's bind frame, in metres.
void ParseCapsules(Parser& p, const toml::node& node, const std::string& place,
                   std::vector<CapsuleOverride>& out) {
  const auto* table = node.as_table();
  if (table == nullptr) {
    p.Problem(place, "expected a table of joint = { radius, from, to }");
    return;
  }
  for (auto&& [joint_node, entry_node] : *table) {
    const std::string at = place + "." + std::string(joint_node.str());
    const auto* entry = entry_node.as_table();
    if (entry == nullptr) {
      p.Problem(at, "expected a table { radius = R, from = [x, y, z], to = [x, y, z] }");
      continue;
    }
    CapsuleOverride c;
    c.joint = std::string(joint_node.str());
    bool from = false, to = false;
    for (auto&& [field_node, field] : *entry) {
      const std::string name(field_node.str());
      const std::string where = at + "." + name;
      double r = 0.0;
      if (name == "radius") {
        if (p.Number(field, where, &r)) {
          if (!(r >= 0.0 && r <= 1000.0)) p.Problem(where, "expected metres in [0, 1000]");
          else c.radius = static_cast<float>(r);
        }
      } else if (name == "from") {
        from = p.Floats(field, where, &c.from.x, 3);
      } else if (name == "to") {
        to = p.Floats(field, where, &c.to.x, 3);
      } else {
        p.Problem(where, "unknown key (radius, from, to)");
      }
    }
    if (from != to) p.Problem(at, "give both from and to, or neither");
    c.has_ends = from && to;
    out.push_back(std::move(c));
  }
}

}  // namespace

ConfigResult ParseConfig(std::string_view text, std::string_view label,
                         const std::filesystem::path& base_dir) {
  ConfigResult result;
  toml::table root;
  try {
    root = toml::parse(text, std::string_view(label));
  } catch (const toml::parse_error& error) {
    std::ostringstream where;
    where << "line " << error.source().begin.line << ", column " << error.source().begin.column;
    result.problems.push_back(std::string(label) + ": " + where.str() + ": " +
                              std::string(error.description()));
    return result;
  }
  Parser p(label, &result.problems);
  DaemonConfig config;
  config.base_dir = base_dir;
  for (auto&& [key_node, node] : root) {
    const std::string key(key_node.str());
    int64_t v = 0;
    if (key == "listen") {
      p.Address(node, key, &config.listen);
    } else if (key == "metrics") {
      HostPort metrics;
      if (p.Address(node, key, &metrics)) config.metrics = metrics;
    } else if (key == "advertise_udp") {
      HostPort advertised;
      if (p.Address(node, key, &advertised)) {
        if (advertised.port == 0) p.Problem(key, "needs a port (the UDP port clients send to)");
        else config.advertise_udp = advertised;
      }
    } else if (key == "state_dir") {
      std::string dir;
      if (p.String(node, key, &dir)) {
        if (dir.empty()) p.Problem(key, "must not be empty");
        else config.state_dir = base_dir / dir;
      }
    } else if (key == "state_interval") {
      p.Duration(node, key, &config.state_interval_ns);
    } else if (key == "tick_rate") {
      if (p.Int(node, key, 10, 240, &v)) config.tick_rate_hz = static_cast<int>(v);
    } else if (key == "workers") {
      if (p.Int(node, key, 0, 64, &v)) config.workers = static_cast<int>(v);
    } else if (key == "controller_token" || key == "controller_tokens") {
      std::vector<std::string> tokens;
      if (node.is_string()) {
        tokens.push_back(node.as_string()->get());
      } else if (const auto* array = node.as_array()) {
        for (size_t i = 0; i < array->size(); ++i) {
          std::string t;
          if (p.String(*array->get(i), key + "[" + std::to_string(i) + "]", &t)) tokens.push_back(t);
        }
      } else {
        p.Problem(key, "expected a string or an array of strings");
      }
      for (const std::string& t : tokens) {
        if (t.empty() || t.size() > 128) p.Problem(key, "a token must have 1-128 bytes");
        else config.controller_tokens.push_back(t);
      }
    } else if (key == "limits") {
      if (const auto* table = node.as_table()) ParseLimits(p, *table, config.limits);
      else p.Problem(key, "expected a table");
    } else if (key == "rigs" || key == "graphs") {
      const auto* table = node.as_table();
      if (table == nullptr) {
        p.Problem(key, "expected a table of named entries");
        continue;
      }
      for (auto&& [name_node, entry_node] : *table) {
        const std::string name(name_node.str());
        const std::string place = key + "." + name;
        const auto* entry = entry_node.as_table();
        if (!ValidName(name)) {
          p.Problem(place, "name must be 1-64 characters of [A-Za-z0-9_.-]");
          continue;
        }
        if (entry == nullptr) {
          p.Problem(place, "expected a table");
          continue;
        }
        std::string path, rig = "default";
        std::vector<CapsuleOverride> capsules;
        for (auto&& [field_node, field] : *entry) {
          const std::string field_name(field_node.str());
          const std::string at = place + "." + field_name;
          if (field_name == "path") p.String(field, at, &path);
          else if (field_name == "rig" && key == "graphs") p.String(field, at, &rig);
          else if (field_name == "capsules" && key == "rigs") ParseCapsules(p, field, at, capsules);
          else p.Problem(at, "unknown key");
        }
        // The built-in rig takes capsule overrides only.
        if (name == "default" && (key == "graphs" || !path.empty())) {
          p.Problem(place, "'default' is built in and cannot be redefined");
          continue;
        }
        if (name == "default") {
          config.rigs.push_back({name, "default", std::move(capsules)});
          continue;
        }
        if (path.empty()) {
          p.Problem(place, "missing path");
          continue;
        }
        const std::string resolved =
            path == "default" ? path : (base_dir / path).lexically_normal().string();
        if (key == "rigs") config.rigs.push_back({name, resolved, std::move(capsules)});
        else config.graphs.push_back({name, resolved, rig});
      }
    } else if (key == "entities") {
      const auto* array = node.as_array();
      if (array == nullptr) {
        p.Problem(key, "expected an array of tables ([[entities]])");
        continue;
      }
      config.entities_declared = true;
      for (size_t i = 0; i < array->size(); ++i) {
        const std::string place = "entities[" + std::to_string(i) + "]";
        const auto* table = array->get(i)->as_table();
        if (table == nullptr) {
          p.Problem(place, "expected a table");
          continue;
        }
        EntityConfig entity;
        ParseEntity(p, *table, place, entity);
        config.entities.push_back(std::move(entity));
      }
    } else {
      p.Problem(key, "unknown key");
    }
  }
  // Cross references.
  for (const GraphConfig& g : config.graphs) {
    bool found = g.rig == "default";
    for (const RigConfig& r : config.rigs) found = found || r.name == g.rig;
    if (!found) p.Problem("graphs." + g.name + ".rig", "unknown rig '" + g.rig + "'");
  }
  for (size_t i = 0; i < config.entities.size(); ++i) {
    const EntityConfig& e = config.entities[i];
    bool found = e.graph == "default";
    for (const GraphConfig& g : config.graphs) found = found || g.name == e.graph;
    if (!found) {
      p.Problem("entities[" + std::to_string(i) + "].graph", "unknown graph '" + e.graph + "'");
    }
    for (size_t j = 0; j < i; ++j) {
      if (config.entities[j].id == e.id && !e.id.empty()) {
        p.Problem("entities[" + std::to_string(i) + "].id", "duplicate id '" + e.id + "'");
      }
    }
  }
  if (result.problems.empty()) result.config = std::move(config);
  return result;
}

ConfigResult LoadConfigFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    ConfigResult result;
    result.problems.push_back(path.string() + ": cannot read the file");
    return result;
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  if (text.size() > (16u << 20)) {
    ConfigResult result;
    result.problems.push_back(path.string() + ": larger than 16 MiB");
    return result;
  }
  std::filesystem::path base = path.parent_path();
  if (base.empty()) base = ".";
  return ParseConfig(text, path.filename().string(), base);
}

}  // namespace posecast::daemon
