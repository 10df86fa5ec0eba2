// `posecast take export TAKE --out clip.glb` and `posecast take replay TAKE [--json]`: reading
// takes recorded by posecastd (format: server/input/README.md, "Takes").
//   export: the take's poses as one glTF animation on the rig's nodes and skin (GLB).
//   replay: restores the take's snapshot, applies its recorded inputs tick by tick and compares
//           each pose hash with the recorded one; exit 1 on any mismatch.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <glm/gtc/quaternion.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "anim/graph/default_graph.h"
#include "anim/graph/graph_instance.h"
#include "anim/graph/graph_rig.h"
#include "server/commands/commands.h"

namespace posecast::cli {
namespace {

using nlohmann::json;

struct Take {
  json header;
  std::vector<json> lines;  // after the header, in file order
  std::string snapshot;
  int truncated_lines = 0;  // an unfinished last line (the writer was killed mid-line)
};

bool Unhex(const std::string& hex, std::string* out) {
  if (hex.size() % 2 != 0) return false;
  out->resize(hex.size() / 2);
  for (size_t i = 0; i < out->size(); ++i) {
    auto digit = [](char c) -> int {
      if (c >= '0' && c <= '9') return c - '0';
      if (c >= 'a' && c <= 'f') return c - 'a' + 10;
      return -1;
    };
    const int hi = digit(hex[2 * i]), lo = digit(hex[2 * i + 1]);
    if (hi < 0 || lo < 0) return false;
    (*out)[i] = static_cast<char>(hi * 16 + lo);
  }
  return true;
}

bool ReadTake(const std::string& path, Take* take, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path + ": cannot read";
    return false;
  }
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty()) continue;
    json j = json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) {
      if (in.peek() == EOF) {  // killed mid-line: everything before it is still good
        ++take->truncated_lines;
        break;
      }
      *error = path + ": line " + std::to_string(number) + ": not a JSON object";
      return false;
    }
    if (number == 1) {
      if (!j.contains("posecast_take") || j["posecast_take"] != 1) {
        *error = path + ": line 1: not a posecast take (version 1)";
        return false;
      }
      take->header = std::move(j);
      continue;
    }
    take->lines.push_back(std::move(j));
  }
  if (take->header.is_null()) {
    *error = path + ": empty take";
    return false;
  }
  const json& h = take->header;
  for (const char* key : {"graph_path", "rig_path", "snapshot", "slots", "tick_rate"}) {
    if (!h.contains(key)) {
      *error = path + ": line 1: missing " + key;
      return false;
    }
  }
  if (!h["snapshot"].is_string() || !Unhex(h["snapshot"].get<std::string>(), &take->snapshot)) {
    *error = path + ": line 1: snapshot is not hex";
    return false;
  }
  return true;
}

graph::LoadResult LoadTakeGraph(const json& h) {
  const std::string graph_path = h.value("graph_path", "default");
  const std::string rig_path = h.value("rig_path", "default");
  // The same label as the daemon's, since it is part of the snapshot's identity.
  const std::string label = h.value("graph_label", graph_path == "default" ? "default" : "");
  if (graph_path == "default") {
    return graph::LoadGraphWithRig(graph::DefaultGraphToml(), label,
                                   std::filesystem::current_path(), rig_path);
  }
  std::ifstream in(graph_path, std::ios::binary);
  if (!in) return {nullptr, {graph_path + ": cannot read the take's graph"}};
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return graph::LoadGraphWithRig(
      text, label.empty() ? std::filesystem::path(graph_path).filename().string() : label,
      std::filesystem::path(graph_path).parent_path(), rig_path);
}

float F(const json& v) { return v.is_number() ? v.get<float>() : 0.0f; }

int Replay(const std::string& path, bool as_json) {
  Take take;
  std::string error;
  if (!ReadTake(path, &take, &error)) {
    std::fprintf(stderr, "posecast: %s\n", error.c_str());
    return 1;
  }
  const graph::LoadResult loaded = LoadTakeGraph(take.header);
  if (loaded.graph == nullptr) {
    for (const std::string& p : loaded.problems) std::fprintf(stderr, "posecast: %s\n", p.c_str());
    return 1;
  }
  graph::GraphInstance instance(loaded.graph);
  if (!instance.Restore(take.snapshot, &error)) {
    std::fprintf(stderr, "posecast: %s: snapshot refused: %s\n", path.c_str(), error.c_str());
    return 1;
  }
  int64_t ticks = 0, mismatches = 0, first_mismatch = -1;
  for (const json& j : take.lines) {
    if (j.contains("set")) {
      graph::Value v;
      const json& xyz = j["v"];
      if (xyz.is_array() && xyz.size() == 3) {
        v.x = F(xyz[0]);
        v.y = F(xyz[1]);
        v.z = F(xyz[2]);
      }
      v.i = j.value("i", 0);
      instance.SetParam(j["set"].get<int>(), v);
    } else if (j.contains("fire")) {
      instance.Fire(j["fire"].get<int>());
    } else if (j.contains("joint")) {
      graph::JointOverride o;
      const json& q = j["q"];
      const json& tr = j["tr"];
      if (q.is_array() && q.size() == 4) o.rotation = glm::quat(F(q[0]), F(q[1]), F(q[2]), F(q[3]));
      if (tr.is_array() && tr.size() == 3) o.translation = glm::vec3(F(tr[0]), F(tr[1]), F(tr[2]));
      o.has_translation = j.value("has_tr", false);
      o.model_space = j.value("model", false);
      o.weight = F(j["w"]);
      instance.SetJointOverride(j["joint"].get<int>(), o);
    } else if (j.contains("clear_joint")) {
      instance.ClearJointOverride(j["clear_joint"].get<int>());
    } else if (j.contains("target") || j.contains("clear_target")) {
      if constexpr (requires { instance.ClearTarget(0); }) {
        if (j.contains("target")) {
          const json& p = j["p"];
          if (p.is_array() && p.size() == 3) {
            instance.SetTarget(j["target"].get<int>(), glm::vec3(F(p[0]), F(p[1]), F(p[2])),
                               F(j["w"]));
          }
        } else {
          instance.ClearTarget(j["clear_target"].get<int>());
        }
      }
    } else if (j.contains("hash")) {
      instance.Advance(std::max(1, j.value("adv", 1)));
      char hash[24];
      std::snprintf(hash, sizeof hash, "%016llx",
                    static_cast<unsigned long long>(instance.PoseHash()));
      const std::string recorded = j["hash"].get<std::string>();
      const bool match = recorded == hash;
      ++ticks;
      if (!match) {
        ++mismatches;
        if (first_mismatch < 0) first_mismatch = j.value("t", int64_t{0});
      }
      if (as_json) {
        std::printf("{\"tick\":%lld,\"hash\":\"%s\",\"recorded\":\"%s\",\"match\":%s}\n",
                    static_cast<long long>(j.value("t", int64_t{0})), hash, recorded.c_str(),
                    match ? "true" : "false");
      }
    }
  }
  std::fprintf(as_json ? stderr : stdout, "ticks %lld mismatches %lld%s\n",
               static_cast<long long>(ticks), static_cast<long long>(mismatches),
               first_mismatch >= 0
                   ? (" (first at tick " + std::to_string(first_mismatch) + ")").c_str()
                   : "");
  return mismatches == 0 && ticks > 0 ? 0 : 1;
}

// --- export -----------------------------------------------------------------------------------

class BinBuilder {
 public:
  // Appends floats as one buffer view + accessor; returns the accessor index.
  int Add(json& doc, const std::vector<float>& values, const char* type, int count,
          bool min_max = false) {
    while (bin_.size() % 4 != 0) bin_.push_back(0);
    const size_t offset = bin_.size();
    bin_.resize(offset + values.size() * 4);
    std::memcpy(bin_.data() + offset, values.data(), values.size() * 4);
    json view = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", values.size() * 4}};
    doc["bufferViews"].push_back(view);
    json accessor = {{"bufferView", doc["bufferViews"].size() - 1},
                     {"componentType", 5126},
                     {"count", count},
                     {"type", type}};
    if (min_max) {  // SCALAR only (animation inputs need min/max)
      float lo = values.empty() ? 0 : values[0], hi = lo;
      for (float v : values) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
      accessor["min"] = {lo};
      accessor["max"] = {hi};
    }
    doc["accessors"].push_back(accessor);
    return static_cast<int>(doc["accessors"].size()) - 1;
  }
  std::vector<uint8_t>& bin() { return bin_; }

 private:
  std::vector<uint8_t> bin_;
};

int Export(const std::string& path, const std::string& out, std::string name) {
  Take take;
  std::string error;
  if (!ReadTake(path, &take, &error)) {
    std::fprintf(stderr, "posecast: %s\n", error.c_str());
    return 1;
  }
  const json& h = take.header;
  std::shared_ptr<const graph::Rig> rig =
      graph::LoadRig(h.value("rig_path", "default"), std::filesystem::current_path(), &error);
  if (rig == nullptr) {
    std::fprintf(stderr, "posecast: %s: rig: %s\n", path.c_str(), error.c_str());
    return 1;
  }
  const anim::Skeleton& sk = rig->skeleton;
  const int slots = sk.num_slots();
  if (!h["slots"].is_array() || static_cast<int>(h["slots"].size()) != slots) {
    std::fprintf(stderr, "posecast: %s: the take has %zu slots, the rig %d\n", path.c_str(),
                 h["slots"].is_array() ? h["slots"].size() : 0, slots);
    return 1;
  }
  const double rate = h.value("tick_rate", 60);
  const int64_t start = h.value("start_tick", int64_t{0});
  std::vector<float> times;
  std::vector<std::vector<float>> tr(slots), rot(slots), sc(slots);
  for (const json& j : take.lines) {
    if (!j.contains("pose")) continue;
    const json& pose = j["pose"];
    if (!pose.is_array() || static_cast<int>(pose.size()) != slots) {
      std::fprintf(stderr, "posecast: %s: tick %lld: pose has the wrong size\n", path.c_str(),
                   static_cast<long long>(j.value("t", int64_t{0})));
      return 1;
    }
    const float t =
        static_cast<float>(static_cast<double>(j.value("t", int64_t{0}) - start) / rate);
    if (!times.empty() && t <= times.back()) continue;  // times must increase
    times.push_back(t);
    for (int s = 0; s < slots; ++s) {
      const json& v = pose[static_cast<size_t>(s)];
      if (!v.is_array() || v.size() != 10) {
        std::fprintf(stderr, "posecast: %s: bad pose entry\n", path.c_str());
        return 1;
      }
      for (int k = 0; k < 3; ++k) tr[s].push_back(F(v[k]));
      glm::quat q(F(v[6]), F(v[3]), F(v[4]), F(v[5]));
      const float len = glm::length(q);
      q = len > 0 && std::isfinite(len) ? q / len : glm::quat(1, 0, 0, 0);
      for (float c : {q.x, q.y, q.z, q.w}) rot[s].push_back(c);
      for (int k = 7; k < 10; ++k) sc[s].push_back(F(v[k]));
    }
  }
  if (times.empty()) {
    std::fprintf(stderr, "posecast: %s: no poses recorded\n", path.c_str());
    return 1;
  }
  json doc;
  doc["asset"] = {{"version", "2.0"}, {"generator", "posecast take export"}};
  doc["bufferViews"] = json::array();
  doc["accessors"] = json::array();
  json nodes = json::array();
  std::vector<std::vector<int>> children(slots);
  json roots = json::array();
  for (int s = 0; s < slots; ++s) {
    const int p = sk.parents[static_cast<size_t>(s)];
    if (p >= 0)
      children[static_cast<size_t>(p)].push_back(s);
    else
      roots.push_back(s);
  }
  for (int s = 0; s < slots; ++s) {
    const anim::Transform& rest = sk.rest_pose[static_cast<size_t>(s)];
    glm::quat q = glm::normalize(rest.rotation);
    json n = {{"name", sk.names[static_cast<size_t>(s)]},
              {"translation", {rest.translation.x, rest.translation.y, rest.translation.z}},
              {"rotation", {q.x, q.y, q.z, q.w}},
              {"scale", {rest.scale.x, rest.scale.y, rest.scale.z}}};
    if (!children[static_cast<size_t>(s)].empty()) n["children"] = children[static_cast<size_t>(s)];
    nodes.push_back(n);
  }
  BinBuilder bin;
  if (sk.num_joints() > 0) {
    std::vector<float> ibm;
    for (const glm::mat4& m : sk.inverse_binds) {
      for (int c = 0; c < 4; ++c) {
        for (int r = 0; r < 4; ++r) ibm.push_back(m[c][r]);
      }
    }
    json joints = json::array();
    for (int16_t slot : sk.joint_slots) joints.push_back(slot);
    doc["skins"] =
        json::array({{{"joints", joints},
                      {"inverseBindMatrices", bin.Add(doc, ibm, "MAT4", sk.num_joints())}}});
  }
  const int count = static_cast<int>(times.size());
  const int input = bin.Add(doc, times, "SCALAR", count, true);
  json samplers = json::array(), channels = json::array();
  for (int s = 0; s < slots; ++s) {
    const struct {
      const char* path;
      const std::vector<float>* values;
      const char* type;
    } tracks[] = {
        {"translation", &tr[s], "VEC3"}, {"rotation", &rot[s], "VEC4"}, {"scale", &sc[s], "VEC3"}};
    for (const auto& t : tracks) {
      const int output = bin.Add(doc, *t.values, t.type, count);
      samplers.push_back({{"input", input}, {"output", output}, {"interpolation", "LINEAR"}});
      channels.push_back(
          {{"sampler", samplers.size() - 1}, {"target", {{"node", s}, {"path", t.path}}}});
    }
  }
  if (name.empty()) name = std::filesystem::path(path).stem().string();
  doc["animations"] =
      json::array({{{"name", name}, {"samplers", samplers}, {"channels", channels}}});
  doc["nodes"] = nodes;
  doc["scenes"] = json::array({{{"nodes", roots}}});
  doc["scene"] = 0;
  std::vector<uint8_t>& data = bin.bin();
  while (data.size() % 4 != 0) data.push_back(0);
  doc["buffers"] = json::array({{{"byteLength", data.size()}}});
  std::string text = doc.dump();
  while (text.size() % 4 != 0) text.push_back(' ');
  std::vector<uint8_t> glb;
  auto u32 = [&glb](uint32_t v) {
    for (int i = 0; i < 4; ++i) glb.push_back(static_cast<uint8_t>(v >> (8 * i)));
  };
  u32(0x46546C67);  // "glTF"
  u32(2);
  u32(static_cast<uint32_t>(12 + 8 + text.size() + 8 + data.size()));
  u32(static_cast<uint32_t>(text.size()));
  u32(0x4E4F534A);  // "JSON"
  glb.insert(glb.end(), text.begin(), text.end());
  u32(static_cast<uint32_t>(data.size()));
  u32(0x004E4942);  // "BIN\0"
  glb.insert(glb.end(), data.begin(), data.end());
  const std::string tmp = out + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(glb.data()), static_cast<std::streamsize>(glb.size()));
    if (!f) {
      std::fprintf(stderr, "posecast: cannot write %s\n", tmp.c_str());
      return 1;
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, out, ec);
  if (ec) {
    std::fprintf(stderr, "posecast: cannot rename %s: %s\n", tmp.c_str(), ec.message().c_str());
    return 1;
  }
  std::fprintf(stderr, "wrote %s: %d keys over %.3f s, %d nodes, %d joints%s\n", out.c_str(), count,
               static_cast<double>(times.back() - times.front()), slots, sk.num_joints(),
               take.truncated_lines > 0 ? " (the take's unfinished last line was skipped)" : "");
  return 0;
}

}  // namespace

void AddTake(CommandLine& cl, CLI::App& parent) {
  CLI::App& takes = cl.Add(parent, "take", "recorded takes: export as a glTF clip, replay",
                           Usage{"posecast take",
                                 "usage: posecast take export TAKE --out clip.glb [--name NAME]\n"
                                 "       posecast take replay TAKE [--json]"});
  constexpr const char* kTake = "a take recorded by posecastd --take-dir (*.take)";

  struct ExportOptions {
    std::string file, out, name;
  };
  auto ex = std::make_shared<ExportOptions>();
  CLI::App& export_cmd =
      cl.Add(takes, "export", "the take's poses as one glTF animation on its rig (GLB)",
             Usage{"posecast take export",
                   "usage: posecast take export TAKE --out clip.glb [--name NAME]"},
             [ex] { return Export(ex->file, ex->out, ex->name); });
  export_cmd.add_option("TAKE", ex->file, kTake)->required()->type_name("");
  export_cmd.add_option("--out", ex->out, "the .glb to write")->required()->type_name("clip.glb");
  export_cmd.add_option("--name", ex->name, "the animation's name (default: the take's file name)")
      ->type_name("NAME");

  struct ReplayOptions {
    std::string file;
    bool json = false;
  };
  auto replay = std::make_shared<ReplayOptions>();
  CLI::App& replay_cmd =
      cl.Add(takes, "replay",
             "re-runs the take's inputs and compares every pose hash (exit 1 on a mismatch)",
             Usage{"posecast take replay", "usage: posecast take replay TAKE [--json]"},
             [replay] { return Replay(replay->file, replay->json); });
  replay_cmd.add_option("TAKE", replay->file, kTake)->required()->type_name("");
  replay_cmd.add_flag("--json", replay->json, "one JSON line per tick on stdout");
}

}  // namespace posecast::cli
