#include "server/daemon/state_store.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace posecast::daemon {

using Json = nlohmann::json;

namespace {
constexpr const char* kFileName = "state.json";
constexpr int kFormatVersion = 1;
}  // namespace

bool WriteStateFile(const std::filesystem::path& dir, const EngineSnapshot& snapshot,
                    std::string* error) {
  Json root;
  root["format"] = kFormatVersion;
  root["next_id"] = snapshot.next_id;
  root["tick"] = snapshot.tick;
  Json& entities = root["entities"] = Json::array();
  for (const EngineSnapshot::Entity& e : snapshot.entities) {
    Json j;
    j["id"] = e.id;
    j["name"] = e.config.id;
    j["rig"] = e.rig;
    j["graph"] = e.config.graph;
    j["position"] = {e.config.position[0], e.config.position[1], e.config.position[2]};
    j["rotation"] = {e.config.rotation[0], e.config.rotation[1], e.config.rotation[2],
                     e.config.rotation[3]};
    j["scale"] = e.config.scale;
    j["wander"] = e.config.wander;
    j["seed"] = e.config.seed;
    if (!e.graph_state.empty()) {
      static const char* kHex = "0123456789abcdef";
      std::string hex;
      hex.reserve(e.graph_state.size() * 2);
      for (unsigned char b : e.graph_state) {
        hex.push_back(kHex[b >> 4]);
        hex.push_back(kHex[b & 15]);
      }
      j["graph_state"] = std::move(hex);
    }
    Json& params = j["params"] = Json::object();
    for (const EntityConfig::Param& p : e.config.params) {
      switch (p.kind) {
        case EntityConfig::Param::Kind::kNumber: params[p.name] = p.number; break;
        case EntityConfig::Param::Kind::kBool: params[p.name] = p.boolean; break;
        case EntityConfig::Param::Kind::kString: params[p.name] = p.text; break;
        case EntityConfig::Param::Kind::kVec2: params[p.name] = {p.vec[0], p.vec[1]}; break;
      }
    }
    entities.push_back(std::move(j));
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  // Write-then-rename: a crash at any moment leaves the previous state.json or the new one,
  // never a torn file. The data reaches the disk before the rename (fsync), and the rename
  // before this returns (fsync of the folder), so a power cut keeps the newest complete state.
  const std::filesystem::path tmp = dir / (std::string(kFileName) + ".tmp");
  const std::string text = root.dump(2) + "\n";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    *error = tmp.string() + ": cannot write (" + std::strerror(errno) + ")";
    return false;
  }
  size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = ::write(fd, text.data() + written, text.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    written += static_cast<size_t>(n);
  }
  const bool complete = written == text.size() && ::fsync(fd) == 0;
  const int write_errno = errno;
  ::close(fd);
  if (!complete) {
    *error = tmp.string() + ": write failed (" + std::strerror(write_errno) + ")";
    return false;
  }
  std::filesystem::rename(tmp, dir / kFileName, ec);
  if (ec) {
    *error = (dir / kFileName).string() + ": " + ec.message();
    return false;
  }
  if (const int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC); dir_fd >= 0) {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
  return true;
}

std::optional<EngineSnapshot> ParseState(std::string_view text, std::string* error) {
  const Json root = Json::parse(text.begin(), text.end(), nullptr, false);
  auto fail = [&](const std::string& what) -> std::optional<EngineSnapshot> {
    *error = what;
    return std::nullopt;
  };
  if (root.is_discarded() || !root.is_object()) return fail("not a JSON object");
  if (!root.contains("format") || root["format"] != kFormatVersion) return fail("format: expected 1");
  EngineSnapshot snap;
  if (!root.contains("next_id") || !root["next_id"].is_number_unsigned()) return fail("next_id: expected an unsigned integer");
  snap.next_id = static_cast<uint32_t>(std::min<uint64_t>(root["next_id"].get<uint64_t>(), UINT32_MAX));
  if (root.contains("tick") && root["tick"].is_number_integer()) snap.tick = root["tick"].get<int64_t>();
  if (!root.contains("entities") || !root["entities"].is_array()) return fail("entities: expected an array");
  size_t index = 0;
  for (const Json& j : root["entities"]) {
    const std::string at = "entities[" + std::to_string(index++) + "]";
    if (!j.is_object()) return fail(at + ": expected an object");
    auto str = [&](const char* key, std::string* out) {
      if (!j.contains(key) || !j[key].is_string()) return false;
      *out = j[key].get<std::string>();
      return !out->empty() && out->size() <= 64;
    };
    auto floats = [&](const char* key, float* out, size_t n) {
      if (!j.contains(key) || !j[key].is_array() || j[key].size() != n) return false;
      for (size_t k = 0; k < n; ++k) {
        if (!j[key][k].is_number()) return false;
        const double v = j[key][k].get<double>();
        if (!std::isfinite(v) || std::fabs(v) > 1e9) return false;
        out[k] = static_cast<float>(v);
      }
      return true;
    };
    EngineSnapshot::Entity e;
    if (!j.contains("id") || !j["id"].is_number_unsigned()) return fail(at + ".id: expected an unsigned integer");
    const uint64_t id = j["id"].get<uint64_t>();
    if (id == 0 || id > UINT32_MAX) return fail(at + ".id: out of range");
    e.id = static_cast<uint32_t>(id);
    if (!str("name", &e.config.id)) return fail(at + ".name: expected a name");
    if (!str("rig", &e.rig)) return fail(at + ".rig: expected a name");
    if (!str("graph", &e.config.graph)) return fail(at + ".graph: expected a name");
    if (!floats("position", e.config.position, 3)) return fail(at + ".position: expected 3 numbers");
    if (!floats("rotation", e.config.rotation, 4)) return fail(at + ".rotation: expected 4 numbers");
    const float* q = e.config.rotation;
    if (std::fabs(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] - 1.0f) > 1e-3f) {
      return fail(at + ".rotation: not a unit quaternion");
    }
    if (!j.contains("scale") || !j["scale"].is_number()) return fail(at + ".scale: expected a number");
    e.config.scale = j["scale"].get<float>();
    if (!(e.config.scale > 0.0f && e.config.scale <= 1e6f)) return fail(at + ".scale: out of range");
    if (j.contains("wander") && j["wander"].is_boolean()) e.config.wander = j["wander"].get<bool>();
    if (j.contains("seed") && j["seed"].is_number_unsigned()) e.config.seed = j["seed"].get<uint64_t>();
    if (j.contains("graph_state")) {
      // Bad hex drops the graph state only (the entity starts fresh); Restore checks the bytes.
      const Json& g = j["graph_state"];
      if (g.is_string() && g.get_ref<const std::string&>().size() % 2 == 0 &&
          g.get_ref<const std::string&>().size() <= (32u << 20)) {
        const std::string& hex = g.get_ref<const std::string&>();
        auto nibble = [](char c) -> int {
          if (c >= '0' && c <= '9') return c - '0';
          if (c >= 'a' && c <= 'f') return c - 'a' + 10;
          if (c >= 'A' && c <= 'F') return c - 'A' + 10;
          return -1;
        };
        std::string bytes;
        bytes.reserve(hex.size() / 2);
        for (size_t k = 0; k + 1 < hex.size(); k += 2) {
          const int hi = nibble(hex[k]), lo = nibble(hex[k + 1]);
          if (hi < 0 || lo < 0) {
            bytes.clear();
            break;
          }
          bytes.push_back(static_cast<char>(hi * 16 + lo));
        }
        e.graph_state = std::move(bytes);
      }
    }
    if (j.contains("params")) {
      if (!j["params"].is_object()) return fail(at + ".params: expected an object");
      for (const auto& [name, value] : j["params"].items()) {
        EntityConfig::Param p;
        p.name = name;
        if (value.is_boolean()) {
          p.kind = EntityConfig::Param::Kind::kBool;
          p.boolean = value.get<bool>();
        } else if (value.is_string()) {
          p.kind = EntityConfig::Param::Kind::kString;
          p.text = value.get<std::string>();
        } else if (value.is_array() && value.size() == 2 && value[0].is_number() && value[1].is_number()) {
          p.kind = EntityConfig::Param::Kind::kVec2;
          p.vec[0] = value[0].get<float>();
          p.vec[1] = value[1].get<float>();
        } else if (value.is_number()) {
          p.number = value.get<double>();
          if (!std::isfinite(p.number)) return fail(at + ".params." + name + ": not finite");
        } else {
          return fail(at + ".params." + name + ": unsupported value");
        }
        e.config.params.push_back(std::move(p));
      }
    }
    snap.entities.push_back(std::move(e));
  }
  return snap;
}

std::optional<EngineSnapshot> ReadStateFile(const std::filesystem::path& dir, std::string* error) {
  error->clear();
  const std::filesystem::path path = dir / kFileName;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::nullopt;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path.string() + ": cannot read";
    return std::nullopt;
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  std::string why;
  std::optional<EngineSnapshot> snap = ParseState(buffer.str(), &why);
  if (!snap) *error = path.string() + ": " + why;
  return snap;
}

StateWriter::StateWriter(std::filesystem::path dir, LogRing* log)
    : dir_(std::move(dir)), log_(log), thread_([this] { Loop(); }) {}

StateWriter::~StateWriter() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void StateWriter::SetSource(std::function<std::optional<EngineSnapshot>()> source) {
  std::lock_guard<std::mutex> lock(mutex_);
  source_ = std::move(source);
}

void StateWriter::Kick() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    kicked_ = true;
  }
  wake_.notify_one();
}

void StateWriter::Submit(EngineSnapshot snapshot) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_ = std::move(snapshot);
  }
  wake_.notify_one();
}

bool StateWriter::WriteNow(const EngineSnapshot& snapshot) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_.reset();
    kicked_ = false;
  }
  std::lock_guard<std::mutex> write(write_mutex_);
  final_written_ = true;
  std::string error;
  if (!WriteStateFile(dir_, snapshot, &error)) {
    if (log_) log_->Printf("posecastd: error state_write problem=\"%s\"", error.c_str());
    return false;
  }
  return true;
}

void StateWriter::Loop() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    wake_.wait(lock, [&] { return stop_ || pending_.has_value() || kicked_; });
    if (stop_) return;
    std::optional<EngineSnapshot> snap;
    if (pending_) {
      snap = std::move(pending_);
      pending_.reset();
    }
    const bool kicked = kicked_;
    kicked_ = false;
    std::function<std::optional<EngineSnapshot>()> source = source_;
    lock.unlock();  // Kick (tick thread) never waits for the disk
    if (kicked && source) {
      if (std::optional<EngineSnapshot> s = source()) snap = std::move(s);
    }
    if (snap) {
      std::lock_guard<std::mutex> write(write_mutex_);
      std::string error;
      // After WriteNow (shutdown) an older interval capture must not overwrite the final state.
      if (!final_written_ && !WriteStateFile(dir_, *snap, &error) && log_) {
        log_->Printf("posecastd: error state_write problem=\"%s\"", error.c_str());
      }
    }
    lock.lock();
  }
}

}  // namespace posecast::daemon
