#include "anim/graph/graph_loader.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "anim/graph/blend_space.h"
#include "anim/graph/loader_internal.h"

namespace posecast::graph {

int GraphDef::FindParam(std::string_view name) const {
  for (size_t i = 0; i < params.size(); ++i) {
    if (params[i].signature.name == name) return static_cast<int>(i);
  }
  return -1;
}

namespace internal {

void Loader::Run(const toml::table& root) {
  CheckKeys(root,
            {"format", "rig", "tick_hz", "max_transitions_per_tick", "params", "clips", "masks",
             "layers", "machines", "override_mask", "ik", "channels", "root_motion"},
            "", problems_);
  if (auto format = ReadString(root, "format", "", problems_, false)) {
    if (*format != "posecast-graph/1") {
      problems_.Add("format", "unsupported format '" + *format + "' (expected posecast-graph/1)");
    }
  }
  ReadString(root, "rig", "", problems_, true);
  if (auto hz = ReadNumber(root, "tick_hz", "", problems_, false, 10, 240)) {
    def_->tick_hz = static_cast<int>(*hz);
    if (*hz != def_->tick_hz) problems_.Add("tick_hz", "must be a whole number");
  }
  def_->dt = 1.0 / def_->tick_hz;
  if (auto n = ReadNumber(root, "max_transitions_per_tick", "", problems_, false, 1,
                          kMaxTransitionsPerTickLimit)) {
    def_->max_transitions_per_tick = static_cast<int>(*n);
  }
  ReadParams(root);
  ReadClips(root);
  ReadMasks(root);
  if (auto mask = ReadString(root, "override_mask", "", problems_, false)) {
    auto found = masks_.find(*mask);
    if (found == masks_.end()) {
      problems_.Add("override_mask", "unknown mask '" + *mask + "'");
    } else {
      def_->override_mask = found->second;
    }
  }
  ReadChannels(root);
  ReadRootMotion(root);
  // Machines are named first so layers and nested states can refer to any of them.
  if (const toml::node* node = root.get("machines")) {
    if (const toml::table* machines = node->as_table()) {
      for (auto&& [key, value] : *machines) {
        MachineDef machine;
        machine.name = std::string(key.str());
        def_->machines.push_back(std::move(machine));
      }
      for (size_t i = 0; i < def_->machines.size(); ++i) {
        const std::string where = Join("machines", def_->machines[i].name);
        if (const toml::table* t = machines->get(def_->machines[i].name)->as_table()) {
          ReadMachineStates(*t, static_cast<int>(i), where);
        } else {
          problems_.Add(where, "must be a table");
        }
      }
      for (size_t i = 0; i < def_->machines.size(); ++i) {
        const std::string where = Join("machines", def_->machines[i].name);
        if (const toml::table* t = machines->get(def_->machines[i].name)->as_table()) {
          ReadTransitions(*t, static_cast<int>(i), where);
        }
      }
    } else {
      problems_.Add("machines", "must be a table");
    }
  }
  ReadLayers(root);
  BuildMachineSlots();
  ReadIk(root);
  CheckUnused();
}

void Loader::ReadParams(const toml::table& root) {
  const toml::node* node = root.get("params");
  if (node == nullptr) return;
  const toml::table* params = node->as_table();
  if (params == nullptr) {
    problems_.Add("params", "must be a table");
    return;
  }
  int triggers = 0;
  for (auto&& [key, value] : *params) {
    const std::string where = Join("params", key.str());
    ParamDef param;
    param.signature.name = std::string(key.str());
    const toml::table* t = value.as_table();
    if (t == nullptr) {
      problems_.Add(where, "must be a table");
      continue;
    }
    CheckKeys(*t, {"type", "default", "range", "smooth_seconds", "values", "ttl_ticks"}, where,
              problems_);
    const std::optional<std::string> type = ReadString(*t, "type", where, problems_, true);
    if (!type) continue;
    static const std::map<std::string, ValueType> kTypes = {
        {"float", ValueType::kFloat}, {"int", ValueType::kInt},   {"bool", ValueType::kBool},
        {"enum", ValueType::kEnum},   {"vec2", ValueType::kVec2}, {"trigger", ValueType::kTrigger},
        {"vec3", ValueType::kVec3}};
    auto found = kTypes.find(*type);
    if (found == kTypes.end()) {
      problems_.Add(Join(where, "type"),
                    "unknown type '" + *type + "' (float, int, bool, enum, vec2, vec3, trigger)");
      continue;
    }
    param.signature.type = found->second;
    ReadParamBody(*t, where, param);
    if (param.signature.type == ValueType::kTrigger) {
      if (triggers == kMaxTriggers) {
        problems_.Add(where, "more than 64 triggers");
      }
      param.signature.trigger_bit = triggers++ % kMaxTriggers;
    }
    def_->params.push_back(std::move(param));
  }
  for (const ParamDef& p : def_->params) signatures_.push_back(p.signature);
  param_used_.assign(def_->params.size(), false);
}

void Loader::ReadParamBody(const toml::table& t, const std::string& where, ParamDef& param) {
  const ValueType type = param.signature.type;
  const bool numeric = type == ValueType::kFloat || type == ValueType::kInt ||
                       type == ValueType::kVec2 || type == ValueType::kVec3;
  auto forbid = [&](std::string_view key, bool allowed) {
    if (!allowed && t.get(key) != nullptr) {
      problems_.Add(Join(where, key),
                    "not allowed for a " + std::string(ToString(type)) + " parameter");
    }
  };
  forbid("range", numeric);
  forbid("smooth_seconds",
         type == ValueType::kFloat || type == ValueType::kVec2 || type == ValueType::kVec3);
  forbid("values", type == ValueType::kEnum);
  forbid("ttl_ticks", type == ValueType::kTrigger);
  forbid("default", type != ValueType::kTrigger);
  if (const toml::node* range = t.get("range"); range != nullptr && numeric) {
    const toml::array* a = range->as_array();
    std::optional<double> lo, hi;
    if (a != nullptr && a->size() == 2) {
      lo = NodeNumber(*a->get(0));
      hi = NodeNumber(*a->get(1));
    }
    if (!lo || !hi || !std::isfinite(*lo) || !std::isfinite(*hi) || *lo > *hi ||
        std::fabs(*lo) > 1e9 || std::fabs(*hi) > 1e9) {
      problems_.Add(Join(where, "range"), "must be [min, max] with min <= max");
    } else {
      param.has_range = true;
      param.min = static_cast<float>(*lo);
      param.max = static_cast<float>(*hi);
    }
  }
  if (auto s = ReadNumber(t, "smooth_seconds", where, problems_, false, 0, 60)) {
    param.smooth_seconds = static_cast<float>(*s);
  }
  if (auto ttl = ReadNumber(t, "ttl_ticks", where, problems_, false, 1, 100000)) {
    param.ttl_ticks = static_cast<int>(*ttl);
  } else if (type == ValueType::kTrigger) {
    param.ttl_ticks = kDefaultTriggerTtl;
  }
  if (type == ValueType::kEnum) {
    const toml::node* values = t.get("values");
    const toml::array* a = values != nullptr ? values->as_array() : nullptr;
    if (a == nullptr || a->empty()) {
      problems_.Add(Join(where, "values"), "an enum needs a non-empty array of strings");
    } else {
      for (size_t i = 0; i < a->size(); ++i) {
        const auto* s = a->get(i)->as_string();
        if (s == nullptr) {
          problems_.Add(Index(Join(where, "values"), i), "must be a string");
          continue;
        }
        auto& list = param.signature.enum_values;
        if (std::find(list.begin(), list.end(), s->get()) != list.end()) {
          problems_.Add(Index(Join(where, "values"), i), "duplicate value '" + s->get() + "'");
        }
        list.push_back(s->get());
      }
    }
  }
  ReadDefault(t, where, param);
  param.smooth_alpha = param.smooth_seconds > 0.0f
                           ? static_cast<float>(1.0 - std::exp2(-def_->dt / param.smooth_seconds))
                           : 1.0f;
}

void Loader::ReadDefault(const toml::table& t, const std::string& where, ParamDef& param) {
  const toml::node* node = t.get("default");
  const std::string at = Join(where, "default");
  Value& v = param.default_value;
  auto in_range = [&](double x) {
    if (param.has_range && (x < param.min || x > param.max)) {
      problems_.Add(at, "default " + FormatNumber(x) + " outside range [" +
                            FormatNumber(param.min) + ", " + FormatNumber(param.max) + "]");
    }
  };
  switch (param.signature.type) {
    case ValueType::kFloat:
      if (node != nullptr) {
        std::optional<double> x = NodeNumber(*node);
        if (!x || !std::isfinite(*x) || std::fabs(*x) > 1e9) {
          problems_.Add(at, "must be a finite number");
        } else {
          v.x = static_cast<float>(*x);
          in_range(*x);
        }
      } else if (param.has_range) {
        v.x = std::clamp(0.0f, param.min, param.max);
      }
      break;
    case ValueType::kInt:
      if (node != nullptr) {
        const auto* i = node->as_integer();
        if (i == nullptr || i->get() > 1000000000 || i->get() < -1000000000) {
          problems_.Add(at, "must be an integer");
        } else {
          v.i = static_cast<int32_t>(i->get());
          in_range(static_cast<double>(v.i));
        }
      }
      break;
    case ValueType::kBool:
      if (node != nullptr) {
        if (const auto* b = node->as_boolean()) {
          v.i = b->get() ? 1 : 0;
        } else {
          problems_.Add(at, "must be true or false");
        }
      }
      break;
    case ValueType::kEnum:
      if (node != nullptr) {
        const auto* s = node->as_string();
        const auto& values = param.signature.enum_values;
        auto it = s != nullptr ? std::find(values.begin(), values.end(), s->get()) : values.end();
        if (it == values.end()) {
          problems_.Add(at, "must be one of the enum's values");
        } else {
          v.i = static_cast<int32_t>(it - values.begin());
        }
      }
      break;
    case ValueType::kVec2:
    case ValueType::kVec3:
      if (node != nullptr) {
        const bool three = param.signature.type == ValueType::kVec3;
        const size_t n = three ? 3 : 2;
        const toml::array* a = node->as_array();
        std::optional<double> c[3];
        bool ok = a != nullptr && a->size() == n;
        for (size_t k = 0; ok && k < n; ++k) {
          c[k] = NodeNumber(*a->get(k));
          ok = c[k] && std::isfinite(*c[k]) && std::fabs(*c[k]) <= 1e9;
        }
        if (!ok) {
          problems_.Add(at, three ? "must be [x, y, z]" : "must be [x, y]");
        } else {
          v.x = static_cast<float>(*c[0]);
          v.y = static_cast<float>(*c[1]);
          if (three) v.z = static_cast<float>(*c[2]);
          for (size_t k = 0; k < n; ++k) in_range(*c[k]);
        }
      }
      break;
    case ValueType::kTrigger:
      break;
  }
}

void Loader::ReadClips(const toml::table& root) {
  const toml::node* node = root.get("clips");
  if (node == nullptr) return;
  const toml::table* clips = node->as_table();
  if (clips == nullptr) {
    problems_.Add("clips", "must be a table");
    return;
  }
  int event_source = 0;
  for (auto&& [key, value] : *clips) {
    const std::string where = Join("clips", key.str());
    ClipDef clip;
    clip.name = std::string(key.str());
    clip_index_[clip.name] = static_cast<int>(def_->clips.size());
    const toml::table* t = value.as_table();
    if (t == nullptr) {
      problems_.Add(where, "must be a table");
      def_->clips.push_back(std::move(clip));
      continue;
    }
    CheckKeys(*t,
              {"source", "index", "speed", "loop", "cycle_offset", "sync_markers", "events",
               "root_speed"},
              where, problems_);
    ReadClipBody(*t, where, clip, event_source);
    def_->clips.push_back(std::move(clip));
  }
}

void Loader::ReadClipBody(const toml::table& t, const std::string& where, ClipDef& clip,
                          int& event_source) {
  const auto source = ReadString(t, "source", where, problems_, false);
  const auto index = ReadNumber(t, "index", where, problems_, false, 0, 1e6);
  clip.rig_clip = -1;
  const auto& rig_clips = rig_->clips;
  if (source && index) {
    problems_.Add(where, "give either source (glTF name) or index, not both");
  } else if (source) {
    for (size_t i = 0; i < rig_clips.size(); ++i) {
      if (rig_clips[i].name == *source) {
        clip.rig_clip = static_cast<int>(i);
        break;
      }
    }
    if (clip.rig_clip < 0) {
      problems_.Add(Join(where, "source"), "unknown clip '" + *source + "' in the rig");
    }
  } else if (index) {
    if (*index != std::floor(*index) || *index >= static_cast<double>(rig_clips.size())) {
      problems_.Add(Join(where, "index"), "unknown clip index " + FormatNumber(*index) +
                                              " (the rig has " + std::to_string(rig_clips.size()) +
                                              ")");
    } else {
      clip.rig_clip = static_cast<int>(*index);
    }
  } else {
    problems_.Add(where, "missing source (glTF animation name) or index");
  }
  if (clip.rig_clip >= 0) {
    const anim::Clip& c = rig_clips[clip.rig_clip];
    clip.duration = c.duration();
    clip.start_time = c.start_time;
    if (!(clip.duration > 0.0)) {
      problems_.Add(where, "clip '" + c.name + "' has zero length");
    }
  }
  if (auto v = ReadNumber(t, "root_speed", where, problems_, false, 0.0, 1e3)) {
    clip.root_speed = static_cast<float>(*v);
  }
  if (auto speed = ReadNumber(t, "speed", where, problems_, false, 1e-3, 1e3)) {
    clip.speed = static_cast<float>(*speed);
  }
  if (auto loop = ReadString(t, "loop", where, problems_, false)) {
    if (*loop == "once")
      clip.loop = LoopMode::kOnce;
    else if (*loop == "repeat")
      clip.loop = LoopMode::kRepeat;
    else if (*loop == "pingpong")
      clip.loop = LoopMode::kPingPong;
    else
      problems_.Add(Join(where, "loop"), "unknown loop '" + *loop + "' (once, repeat, pingpong)");
  }
  if (auto offset = ReadNumber(t, "cycle_offset", where, problems_, false, 0, 0.999999)) {
    clip.cycle_offset = *offset;
  }
  if (const toml::node* markers = t.get("sync_markers")) {
    const toml::array* a = markers->as_array();
    if (a == nullptr) {
      problems_.Add(Join(where, "sync_markers"), "must be an array of normalised times");
    } else {
      for (size_t i = 0; i < a->size(); ++i) {
        std::optional<double> m = NodeNumber(*a->get(i));
        if (!m || !(*m >= 0.0 && *m < 1.0) ||
            (!clip.sync_markers.empty() && *m <= clip.sync_markers.back())) {
          problems_.Add(Index(Join(where, "sync_markers"), i),
                        "markers must be strictly increasing normalised times in [0, 1)");
          break;
        }
        clip.sync_markers.push_back(*m);
      }
    }
  }
  if (const toml::node* events = t.get("events")) {
    const toml::array* a = events->as_array();
    if (a == nullptr) {
      problems_.Add(Join(where, "events"), "must be an array of {name, at}");
      return;
    }
    for (size_t i = 0; i < a->size(); ++i) {
      const std::string at = Index(Join(where, "events"), i);
      const toml::table* e = a->get(i)->as_table();
      if (e == nullptr) {
        problems_.Add(at, "must be a table {name, at}");
        continue;
      }
      CheckKeys(*e, {"name", "at"}, at, problems_);
      EventDef event;
      auto name = ReadString(*e, "name", at, problems_, true);
      auto time = ReadNumber(*e, "at", at, problems_, true, 0.0, 1.0);
      if (!name || !time) continue;
      event.name = *name;
      event.at = *time;
      event.source = event_source++;
      clip.events.push_back(std::move(event));
    }
  }
}

void Loader::ReadMasks(const toml::table& root) {
  const toml::node* node = root.get("masks");
  if (node == nullptr) return;
  const toml::table* masks = node->as_table();
  if (masks == nullptr) {
    problems_.Add("masks", "must be a table");
    return;
  }
  const anim::Skeleton& skeleton = rig_->skeleton;
  const int slots = skeleton.num_slots();
  for (auto&& [key, value] : *masks) {
    const std::string where = Join("masks", key.str());
    std::vector<float> weights(slots, 1.0f);
    const toml::table* t = value.as_table();
    if (t == nullptr) {
      problems_.Add(where, "must be a table");
      continue;
    }
    CheckKeys(*t, {"include", "exclude", "weights"}, where, problems_);
    const toml::node* include = t->get("include");
    if (include != nullptr) std::fill(weights.begin(), weights.end(), 0.0f);
    for (std::string_view list : {"include", "exclude"}) {
      const toml::node* entries = t->get(list);
      if (entries == nullptr) continue;
      const toml::array* a = entries->as_array();
      if (a == nullptr) {
        problems_.Add(Join(where, list), "must be an array of joints or {joint, taper}");
        continue;
      }
      for (size_t i = 0; i < a->size(); ++i) {
        const std::string at = Index(Join(where, list), i);
        std::optional<std::string> joint;
        int taper = 0;
        if (const auto* s = a->get(i)->as_string()) {
          joint = s->get();
        } else if (const toml::table* e = a->get(i)->as_table()) {
          CheckKeys(*e, {"joint", "taper"}, at, problems_);
          joint = ReadString(*e, "joint", at, problems_, true);
          if (auto d = ReadNumber(*e, "taper", at, problems_, false, 0, 64)) {
            taper = static_cast<int>(*d);
          }
        } else {
          problems_.Add(at, "must be a joint name or {joint, taper}");
        }
        if (!joint) continue;
        const int root_slot = FindJoint(*joint);
        if (root_slot < 0) {
          problems_.Add(at, "unknown joint '" + *joint + "'");
          continue;
        }
        ApplySubtree(root_slot, taper, list == "include", weights);
      }
    }
    if (const toml::node* explicit_weights = t->get("weights")) {
      const toml::table* w = explicit_weights->as_table();
      if (w == nullptr) {
        problems_.Add(Join(where, "weights"), "must be a table of joint = weight");
      } else {
        for (auto&& [joint, weight] : *w) {
          const std::string at = Join(Join(where, "weights"), joint.str());
          const int slot = FindJoint(joint.str());
          std::optional<double> x = NodeNumber(weight);
          if (slot < 0) problems_.Add(at, "unknown joint '" + std::string(joint.str()) + "'");
          if (!x || !(*x >= 0.0 && *x <= 1.0)) problems_.Add(at, "weight must be in [0, 1]");
          if (slot >= 0 && x && *x >= 0.0 && *x <= 1.0) weights[slot] = static_cast<float>(*x);
        }
      }
    }
    masks_[std::string(key.str())] = std::move(weights);
  }
}

int Loader::FindJoint(std::string_view name) const {
  const auto& names = rig_->skeleton.names;
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<int>(i);
  }
  return -1;
}

// Subtree weights by depth d below the root (root d = 0): taper 0 gives 1 for the whole subtree;
// taper n ramps (d + 1) / (n + 1) until it reaches 1. Include raises weights to at least that,
// exclude lowers them by it.
void Loader::ApplySubtree(int root_slot, int taper, bool include, std::vector<float>& weights) {
  const auto& parents = rig_->skeleton.parents;
  std::vector<int> depth(parents.size(), -1);
  depth[root_slot] = 0;
  for (size_t s = root_slot; s < parents.size(); ++s) {
    if (static_cast<int>(s) != root_slot) {
      const int p = parents[s];
      if (p < 0 || depth[p] < 0) continue;
      depth[s] = depth[p] + 1;
    }
    const float ramp =
        taper == 0 ? 1.0f : std::min(1.0f, static_cast<float>(depth[s] + 1) / (taper + 1));
    weights[s] = include ? std::max(weights[s], ramp) : std::min(weights[s], 1.0f - ramp);
  }
}

}  // namespace internal

bool ReadRigName(std::string_view text, std::string_view label, std::string* rig,
                 std::vector<std::string>* problems) {
  internal::Problems found(label);
  try {
    toml::table root = toml::parse(text, std::string_view(label));
    if (auto name = internal::ReadString(root, "rig", "", found, true)) {
      *rig = *name;
    }
  } catch (const toml::parse_error& error) {
    found.Add("line " + std::to_string(error.source().begin.line), error.description());
  }
  problems->insert(problems->end(), found.list().begin(), found.list().end());
  return found.empty();
}

LoadResult LoadGraph(std::string_view text, std::string_view label,
                     std::shared_ptr<const Rig> rig) {
  LoadResult result;
  internal::Problems problems(label);
  if (rig == nullptr) {
    problems.Add("rig", "no rig loaded");
    result.problems = std::move(problems.list());
    return result;
  }
  toml::table root;
  try {
    root = toml::parse(text, std::string_view(label));
  } catch (const toml::parse_error& error) {
    problems.Add("line " + std::to_string(error.source().begin.line), error.description());
    result.problems = std::move(problems.list());
    return result;
  }
  auto def = std::make_shared<GraphDef>();
  def->source_label = std::string(label);
  def->rig = rig;
  internal::Loader loader(def.get(), rig.get(), problems);
  loader.Run(root);
  result.problems = std::move(problems.list());
  if (result.problems.empty()) result.graph = std::move(def);
  return result;
}

}  // namespace posecast::graph
