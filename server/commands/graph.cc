// `posecast graph check|show|run`: validate a graph file, print the default graph, or run a
// graph for N ticks printing one JSON line per tick (formats are relied on outside the project).
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "anim/graph/default_graph.h"
#include "anim/graph/graph_instance.h"
#include "anim/graph/graph_rig.h"
#include "client/cli/values.h"
#include "server/commands/commands.h"

namespace posecast::cli {
namespace {

using graph::LoadResult;

LoadResult LoadNamedGraph(std::string_view file, std::string_view rig_override) {
  if (file == "default") {
    return graph::LoadGraphWithRig(graph::DefaultGraphToml(), "default.graph.toml",
                                   std::filesystem::current_path(), rig_override);
  }
  return graph::LoadGraphFile(std::filesystem::path(file), rig_override);
}

int Check(const std::string& file, const std::string& rig) {
  const LoadResult result = LoadNamedGraph(file, rig);
  for (const std::string& problem : result.problems) std::printf("%s\n", problem.c_str());
  if (result.graph == nullptr) return 1;
  std::printf("%s: ok\n", file == "default" ? "default.graph.toml"
                                            : std::filesystem::path(file).filename().c_str());
  return 0;
}

struct InputLine {
  int64_t tick = 0;
  int line = 0;
  nlohmann::json set;
  nlohmann::json target;  // IK target slots: name -> [x, y, z], [x, y, z, weight] or null (clear)
  std::vector<std::string> fire;
};

bool ReadInputs(const std::string& path, std::vector<InputLine>* inputs) {
  std::ifstream in(path);
  if (!in) {
    std::fprintf(stderr, "posecast graph run: cannot read %s\n", path.c_str());
    return false;
  }
  std::string text;
  int line_number = 0;
  while (std::getline(in, text)) {
    ++line_number;
    if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    const auto fail = [&](const char* why) {
      std::fprintf(stderr, "%s:%d: %s\n", path.c_str(), line_number, why);
      return false;
    };
    if (j.is_discarded() || !j.is_object()) return fail("not a JSON object");
    if (!j.contains("tick") || !j["tick"].is_number_integer() || j["tick"].get<int64_t>() < 0) {
      return fail("needs \"tick\": a non-negative integer");
    }
    InputLine input;
    input.tick = j["tick"].get<int64_t>();
    input.line = line_number;
    if (j.contains("set")) {
      if (!j["set"].is_object()) return fail("\"set\" must be an object");
      input.set = j["set"];
    }
    if (j.contains("target")) {
      if (!j["target"].is_object()) return fail("\"target\" must be an object");
      input.target = j["target"];
    }
    if (j.contains("fire")) {
      if (!j["fire"].is_array()) return fail("\"fire\" must be an array of trigger names");
      for (const auto& name : j["fire"]) {
        if (!name.is_string()) return fail("\"fire\" must be an array of trigger names");
        input.fire.push_back(name.get<std::string>());
      }
    }
    for (const auto& [key, value] : j.items()) {
      if (key != "tick" && key != "set" && key != "fire" && key != "target") {
        return fail("unknown key");
      }
    }
    inputs->push_back(std::move(input));
  }
  std::stable_sort(inputs->begin(), inputs->end(),
                   [](const InputLine& a, const InputLine& b) { return a.tick < b.tick; });
  return true;
}

// Applies one input line; problems are warnings on stderr (the run goes on).
void ApplyInput(const InputLine& input, graph::GraphInstance& instance) {
  const graph::GraphDef& def = instance.graph();
  auto warn = [&](const std::string& name, const char* what) {
    std::fprintf(stderr, "warning: inputs line %d (tick %" PRId64 "): '%s': %s\n", input.line,
                 input.tick, name.c_str(), what);
  };
  for (const auto& [name, value] : input.set.items()) {
    const int param = def.FindParam(name);
    if (param < 0) {
      warn(name, "unknown parameter, ignored");
      continue;
    }
    const graph::ParamDef& p = def.params[param];
    graph::Value v;
    bool typed = true;
    switch (p.signature.type) {
      case graph::ValueType::kFloat:
        typed = value.is_number();
        if (typed) v.x = value.get<float>();
        break;
      case graph::ValueType::kInt:
        typed = value.is_number_integer();
        if (typed) {
          const int64_t i = value.get<int64_t>();
          v.i = static_cast<int32_t>(std::clamp<int64_t>(i, INT32_MIN, INT32_MAX));
        }
        break;
      case graph::ValueType::kBool:
        typed = value.is_boolean();
        if (typed) v.i = value.get<bool>() ? 1 : 0;
        break;
      case graph::ValueType::kEnum: {
        typed = false;
        if (value.is_string()) {
          const auto& values = p.signature.enum_values;
          auto it = std::find(values.begin(), values.end(), value.get<std::string>());
          if (it != values.end()) {
            v.i = static_cast<int32_t>(it - values.begin());
            typed = true;
          }
        }
        break;
      }
      case graph::ValueType::kVec2:
        typed =
            value.is_array() && value.size() == 2 && value[0].is_number() && value[1].is_number();
        if (typed) {
          v.x = value[0].get<float>();
          v.y = value[1].get<float>();
        }
        break;
      case graph::ValueType::kVec3:
        typed = value.is_array() && value.size() == 3 && value[0].is_number() &&
                value[1].is_number() && value[2].is_number();
        if (typed) {
          v.x = value[0].get<float>();
          v.y = value[1].get<float>();
          v.z = value[2].get<float>();
        }
        break;
      case graph::ValueType::kTrigger:
        warn(name, "is a trigger: use \"fire\", ignored");
        continue;
    }
    if (!typed) {
      warn(name, "value has the wrong type, ignored");
      continue;
    }
    if (instance.SetParam(param, v) == graph::SetStatus::kClamped) {
      warn(name, "value outside the parameter's range, clamped");
    }
  }
  for (const std::string& name : input.fire) {
    if (instance.Fire(def.FindParam(name)) != graph::SetStatus::kOk) {
      warn(name, "not a trigger, ignored");
    }
  }
  for (const auto& [name, value] : input.target.items()) {
    const int slot = instance.FindTarget(name);
    if (slot < 0) {
      warn(name, "unknown IK target slot, ignored");
      continue;
    }
    if (value.is_null()) {
      instance.ClearTarget(slot);
      continue;
    }
    bool typed = value.is_array() && (value.size() == 3 || value.size() == 4);
    for (size_t k = 0; typed && k < value.size(); ++k) typed = value[k].is_number();
    if (!typed) {
      warn(name, "target must be [x, y, z], [x, y, z, weight] or null, ignored");
      continue;
    }
    const glm::vec3 point(value[0].get<float>(), value[1].get<float>(), value[2].get<float>());
    const float weight = value.size() == 4 ? value[3].get<float>() : 1.0f;
    const graph::SetStatus status = instance.SetTarget(slot, point, weight);
    if (status == graph::SetStatus::kClamped) warn(name, "target or weight clamped");
    if (status == graph::SetStatus::kWrongType) warn(name, "target not finite, ignored");
  }
}

double Rounded(double v) { return std::round(v * 1e6) / 1e6; }

std::string TickLine(const graph::GraphInstance& instance) {
  const graph::GraphDef& def = instance.graph();
  nlohmann::ordered_json line;
  line["tick"] = instance.tick();
  nlohmann::ordered_json layers = nlohmann::ordered_json::array();
  for (size_t l = 0; l < def.layers.size(); ++l) {
    const graph::LayerReport report = instance.layer_report(static_cast<int>(l));
    nlohmann::ordered_json layer;
    layer["name"] = def.layers[l].name;
    layer["weight"] = Rounded(report.weight);
    nlohmann::ordered_json states = nlohmann::ordered_json::array();
    for (const graph::ReportedState& s : report.states) {
      states.push_back({{"name", *s.name}, {"weight", Rounded(s.weight)}});
    }
    layer["states"] = std::move(states);
    layers.push_back(std::move(layer));
  }
  line["layers"] = std::move(layers);
  nlohmann::ordered_json started = nlohmann::ordered_json::array();
  nlohmann::ordered_json finished = nlohmann::ordered_json::array();
  for (const std::string* name : instance.started()) started.push_back(*name);
  for (const std::string* name : instance.finished()) finished.push_back(*name);
  line["transitions"] = {{"started", std::move(started)}, {"finished", std::move(finished)}};
  nlohmann::ordered_json events = nlohmann::ordered_json::array();
  for (const graph::GraphEvent& e : instance.events()) {
    events.push_back({{"name", *e.name}, {"tick", e.tick}, {"sub_tick", Rounded(e.sub_tick)}});
  }
  line["events"] = std::move(events);
  char hash[17];
  std::snprintf(hash, sizeof hash, "%016" PRIx64, instance.PoseHash());
  line["pose_hash"] = hash;
  // Root motion this tick (entity frame) and the placement accumulated from the start (world):
  // metres and radians (anim/README.md, "Root motion").
  const anim::RootDelta& d = instance.root_motion();
  const anim::RootPlacement& p = instance.placement();
  line["root_motion"] = {Rounded(d.translation.x), Rounded(d.translation.y),
                         Rounded(d.translation.z), Rounded(d.yaw)};
  line["placement"] = {Rounded(p.position.x), Rounded(p.position.y), Rounded(p.position.z),
                       Rounded(p.yaw)};
  return line.dump();
}

struct RunOptions {
  std::string file, rig, inputs_path;
  int64_t ticks = -1;
  int64_t snapshot_at = -1;    // snapshot after this tick (--snapshot-at)
  bool restore_fresh = false;  // --restore: continue in a new instance restored from it
};

int Run(const RunOptions& o) {
  const int64_t ticks = o.ticks, snapshot_at = o.snapshot_at;
  const bool restore_fresh = o.restore_fresh;
  const std::string& inputs_path = o.inputs_path;
  std::vector<InputLine> inputs;
  if (!inputs_path.empty() && !ReadInputs(inputs_path, &inputs)) return 1;
  const LoadResult result = LoadNamedGraph(o.file, o.rig);
  if (result.graph == nullptr) {
    for (const std::string& problem : result.problems)
      std::fprintf(stderr, "%s\n", problem.c_str());
    return 1;
  }
  auto instance = std::make_unique<graph::GraphInstance>(result.graph);
  size_t next_input = 0;
  for (int64_t tick = 0; tick < ticks; ++tick) {
    while (next_input < inputs.size() && inputs[next_input].tick <= tick) {
      ApplyInput(inputs[next_input++], *instance);
    }
    instance->Tick();
    std::printf("%s\n", TickLine(*instance).c_str());
    if (tick == snapshot_at) {
      // Without --restore the snapshot goes back into the same instance (a decode check).
      const std::string bytes = instance->Snapshot();
      if (restore_fresh) instance = std::make_unique<graph::GraphInstance>(result.graph);
      std::string error;
      if (!instance->Restore(bytes, &error)) {
        std::fprintf(stderr, "posecast graph run: %s\n", error.c_str());
        return 1;
      }
    }
  }
  return 0;
}

}  // namespace

void AddGraph(CommandLine& cl, CLI::App& parent) {
  CLI::App& graphs = cl.Add(
      parent, "graph", "animation state machines: validate, print, run",
      Usage{"posecast graph",
            "usage: posecast graph check FILE|default [--rig PATH]\n"
            "       posecast graph show default\n"
            "       posecast graph run FILE|default --ticks N [--inputs F.jsonl] [--rig PATH]\n"
            "                              [--snapshot-at K [--restore]]"});
  constexpr const char* kFile = "a graph file (.graph.toml), or `default` (the default graph)";
  constexpr const char* kRig =
      "bind to this rig instead of the graph's own (a glTF file or default)";

  auto check = std::make_shared<RunOptions>();
  CLI::App& check_cmd =
      cl.Add(graphs, "check", "validates a graph file; prints every problem",
             Usage{"posecast graph check", "usage: posecast graph check FILE|default [--rig PATH]"},
             [check] { return Check(check->file, check->rig); });
  check_cmd.add_option("FILE", check->file, kFile)->required()->type_name("");
  check_cmd.add_option("--rig", check->rig, kRig)->type_name("PATH");

  auto shown = std::make_shared<std::string>();
  CLI::App& show_cmd = cl.Add(
      graphs, "show", "prints the default graph's TOML",
      Usage{"posecast graph show", "usage: posecast graph show default"}, [&cl, shown] {
        if (*shown != "default") {
          return cl.Fail(cl.selected(), "expected default, got '" + *shown + "'");
        }
        std::fwrite(graph::DefaultGraphToml().data(), 1, graph::DefaultGraphToml().size(), stdout);
        return 0;
      });
  show_cmd.add_option("NAME", *shown, "`default`")->required()->type_name("");

  auto run = std::make_shared<RunOptions>();
  CLI::App& run_cmd = cl.Add(
      graphs, "run", "runs a graph for N ticks, one JSON line per tick",
      Usage{"posecast graph run",
            "usage: posecast graph run FILE|default --ticks N [--inputs F.jsonl] [--rig PATH]\n"
            "                          [--snapshot-at K [--restore]]"},
      [run] { return Run(*run); });
  run_cmd.add_option("FILE", run->file, kFile)->required()->type_name("");
  AddCount(run_cmd, "--ticks", &run->ticks, 0, 100000000, "ticks to run")->required();
  run_cmd
      .add_option("--inputs", run->inputs_path,
                  "JSON lines: {\"tick\": T, \"set\": {...}, \"fire\": [...], "
                  "\"target\": {...}}")
      ->type_name("F.jsonl");
  run_cmd.add_option("--rig", run->rig, kRig)->type_name("PATH");
  CLI::Option* snapshot = AddCount(run_cmd, "--snapshot-at", &run->snapshot_at, 0, 100000000,
                                   "snapshot after tick K and restore it (into the same instance)")
                              ->type_name("K");
  run_cmd
      .add_flag("--restore", run->restore_fresh,
                "restore the snapshot into a fresh instance and continue there")
      ->needs(snapshot);
}

}  // namespace posecast::cli
