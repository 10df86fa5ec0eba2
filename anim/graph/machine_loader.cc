// Machines, states, transitions and layers of a graph file (see loader_internal.h).
#include <algorithm>
#include <cmath>
#include <deque>

#include "anim/blending_job.h"
#include "anim/graph/blend_space.h"
#include "anim/graph/loader_internal.h"

namespace posecast::graph::internal {

bool Loader::CompileExpression(std::string_view text, const std::string& where, Expression& out) {
  std::string error;
  if (!out.Compile(text, signatures_, &error, &param_used_)) {
    problems_.Add(where, error);
    return false;
  }
  return true;
}

int Loader::FindMachine(std::string_view name) const {
  for (size_t i = 0; i < def_->machines.size(); ++i) {
    if (def_->machines[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

void Loader::ReadMachineStates(const toml::table& t, int machine, const std::string& where) {
  CheckKeys(t, {"entry", "states", "transitions"}, where, problems_);
  MachineDef& m = def_->machines[machine];
  const toml::node* states_node = t.get("states");
  const toml::table* states = states_node != nullptr ? states_node->as_table() : nullptr;
  if (states == nullptr || states->empty()) {
    problems_.Add(Join(where, "states"), "a machine needs a table of at least one state");
    return;
  }
  for (auto&& [key, value] : *states) {
    const std::string at = Join(Join(where, "states"), key.str());
    StateDef state;
    state.name = std::string(key.str());
    if (state.name.find_first_of("/@*") != std::string::npos || state.name.empty()) {
      problems_.Add(at, "state names may not contain '/', '@' or '*'");
    }
    if (const toml::table* s = value.as_table()) {
      CheckKeys(*s, {"clip", "blend1d", "blend2d", "machine", "speed", "tags", "match_speed"}, at,
                problems_);
      ReadMotion(*s, at, state);
      if (auto speed = ReadNumber(*s, "speed", at, problems_, false, 1e-3, 1e3)) {
        state.speed = static_cast<float>(*speed);
      }
      if (auto match = ReadString(*s, "match_speed", at, problems_, false)) {
        const std::string w = Join(at, "match_speed");
        if (def_->root_motion.source == RootMotionDef::Source::kNone) {
          problems_.Add(w, "needs [root_motion]");
        } else if (state.motion.kind != MotionKind::kClip &&
                   state.motion.kind != MotionKind::kBlend1D &&
                   state.motion.kind != MotionKind::kBlend2D) {
          problems_.Add(w, "only for a clip or a blend space");
        } else if (CompileExpression(*match, w, state.match_speed) &&
                   state.match_speed.type() != ValueType::kFloat &&
                   state.match_speed.type() != ValueType::kInt) {
          problems_.Add(w, "must be a float expression, got " +
                               std::string(ToString(state.match_speed.type())));
        }
      }
      if (const toml::node* tags = s->get("tags")) {
        const toml::array* a = tags->as_array();
        for (size_t i = 0; a != nullptr && i < a->size(); ++i) {
          if (const auto* tag = a->get(i)->as_string())
            state.tags.push_back(tag->get());
          else
            problems_.Add(Index(Join(at, "tags"), i), "must be a string");
        }
        if (a == nullptr) problems_.Add(Join(at, "tags"), "must be an array of strings");
      }
    } else {
      problems_.Add(at, "must be a table");
    }
    m.states.push_back(std::move(state));
  }
  if (auto entry = ReadString(t, "entry", where, problems_, true)) {
    auto it = std::find_if(m.states.begin(), m.states.end(),
                           [&](const StateDef& s) { return s.name == *entry; });
    if (it == m.states.end()) {
      problems_.Add(Join(where, "entry"), "unknown state '" + *entry + "'");
    } else {
      m.entry = static_cast<int>(it - m.states.begin());
    }
  }
}

void Loader::ReadMotion(const toml::table& t, const std::string& where, StateDef& state) {
  int kinds = 0;
  Motion& motion = state.motion;
  if (auto clip = ReadString(t, "clip", where, problems_, false)) {
    ++kinds;
    auto it = clip_index_.find(*clip);
    if (it == clip_index_.end()) {
      problems_.Add(Join(where, "clip"), "unknown clip '" + *clip + "'");
    } else {
      motion.kind = MotionKind::kClip;
      motion.clip = it->second;
      motion.loops = def_->clips[it->second].loop != LoopMode::kOnce;
    }
  }
  for (const bool two_d : {false, true}) {
    const char* key = two_d ? "blend2d" : "blend1d";
    if (const toml::node* node = t.get(key)) {
      ++kinds;
      if (const toml::table* b = node->as_table()) {
        ReadBlendSpace(*b, Join(where, key), two_d, motion);
      } else {
        problems_.Add(Join(where, key), "must be a table {by, samples}");
      }
    }
  }
  if (auto machine = ReadString(t, "machine", where, problems_, false)) {
    ++kinds;
    const int index = FindMachine(*machine);
    if (index < 0) {
      problems_.Add(Join(where, "machine"), "unknown machine '" + *machine + "'");
    } else {
      motion.kind = MotionKind::kMachine;
      motion.machine = index;
    }
  }
  if (kinds > 1) problems_.Add(where, "give at most one of clip, blend1d, blend2d, machine");
}

void Loader::ReadBlendSpace(const toml::table& t, const std::string& where, bool two_d,
                            Motion& motion) {
  CheckKeys(t, {"by", "samples"}, where, problems_);
  const ValueType want = two_d ? ValueType::kVec2 : ValueType::kFloat;
  if (auto by = ReadString(t, "by", where, problems_, true)) {
    if (CompileExpression(*by, Join(where, "by"), motion.axis)) {
      const ValueType got = motion.axis.type();
      if (got != want && !(!two_d && got == ValueType::kInt)) {
        problems_.Add(Join(where, "by"), "must be a " + std::string(ToString(want)) +
                                             " expression, got " + std::string(ToString(got)));
      }
    }
  }
  const toml::node* node = t.get("samples");
  const toml::array* samples = node != nullptr ? node->as_array() : nullptr;
  const size_t needed = two_d ? 3 : 2;
  if (samples == nullptr || samples->size() < needed) {
    problems_.Add(Join(where, "samples"),
                  "needs an array of at least " + std::to_string(needed) + " {clip, at}");
    return;
  }
  if (samples->size() > static_cast<size_t>(anim::kMaxBlendLayers)) {
    problems_.Add(Join(where, "samples"),
                  "more than " + std::to_string(anim::kMaxBlendLayers) + " samples");
    return;
  }
  bool ok = true;
  for (size_t i = 0; i < samples->size(); ++i) {
    const std::string at = Index(Join(where, "samples"), i);
    const toml::table* s = samples->get(i)->as_table();
    if (s == nullptr) {
      problems_.Add(at, "must be a table {clip, at}");
      ok = false;
      continue;
    }
    CheckKeys(*s, {"clip", "at"}, at, problems_);
    BlendSample sample;
    if (auto clip = ReadString(*s, "clip", at, problems_, true)) {
      auto it = clip_index_.find(*clip);
      if (it == clip_index_.end()) {
        problems_.Add(Join(at, "clip"), "unknown clip '" + *clip + "'");
        ok = false;
      } else {
        sample.clip = it->second;
      }
    } else {
      ok = false;
    }
    if (!two_d) {
      if (auto x = ReadNumber(*s, "at", at, problems_, true, -1e6, 1e6)) {
        sample.at[0] = static_cast<float>(*x);
      } else {
        ok = false;
      }
    } else {
      const toml::node* pos = s->get("at");
      const toml::array* a = pos != nullptr ? pos->as_array() : nullptr;
      std::optional<double> x, y;
      if (a != nullptr && a->size() == 2) {
        x = NodeNumber(*a->get(0));
        y = NodeNumber(*a->get(1));
      }
      if (!x || !y || !(std::fabs(*x) <= 1e6) || !(std::fabs(*y) <= 1e6)) {
        problems_.Add(Join(at, "at"), "must be [x, y]");
        ok = false;
      } else {
        sample.at[0] = static_cast<float>(*x);
        sample.at[1] = static_cast<float>(*y);
      }
    }
    motion.samples.push_back(sample);
  }
  if (!ok) return;
  motion.kind = two_d ? MotionKind::kBlend2D : MotionKind::kBlend1D;
  motion.loops = false;
  size_t markers = def_->clips[motion.samples[0].clip].sync_markers.size();
  motion.marker_sync = markers > 0;
  for (const BlendSample& s : motion.samples) {
    const ClipDef& clip = def_->clips[s.clip];
    motion.loops = motion.loops || clip.loop != LoopMode::kOnce;
    motion.marker_sync = motion.marker_sync && clip.sync_markers.size() == markers;
  }
  if (!two_d) {
    std::stable_sort(motion.samples.begin(), motion.samples.end(),
                     [](const BlendSample& a, const BlendSample& b) { return a.at[0] < b.at[0]; });
    for (size_t i = 1; i < motion.samples.size(); ++i) {
      if (motion.samples[i].at[0] == motion.samples[i - 1].at[0]) {
        problems_.Add(Join(where, "samples"),
                      "two samples at the same position " + FormatNumber(motion.samples[i].at[0]));
      }
    }
    return;
  }
  std::vector<Point2> points;
  for (const BlendSample& s : motion.samples) points.push_back({s.at[0], s.at[1]});
  for (size_t i = 0; i < points.size(); ++i) {
    for (size_t j = 0; j < i; ++j) {
      if (points[i].x == points[j].x && points[i].y == points[j].y) {
        problems_.Add(Join(where, "samples"), "samples " + std::to_string(j) + " and " +
                                                  std::to_string(i) + " are at the same position");
        return;
      }
    }
  }
  motion.triangles = Triangulate(points);
  if (motion.triangles.empty()) {
    problems_.Add(Join(where, "samples"), "all samples are collinear: no triangle to blend on");
  }
}

void Loader::ReadTransitions(const toml::table& t, int machine, const std::string& where) {
  MachineDef& m = def_->machines[machine];
  if (const toml::node* node = t.get("transitions")) {
    const toml::array* a = node->as_array();
    if (a == nullptr) {
      problems_.Add(Join(where, "transitions"), "must be an array of tables ([[...transitions]])");
      return;
    }
    for (size_t i = 0; i < a->size(); ++i) {
      const std::string at = Index(Join(where, "transitions"), i);
      const toml::table* tt = a->get(i)->as_table();
      if (tt == nullptr) {
        problems_.Add(at, "must be a table");
        continue;
      }
      TransitionDef transition;
      transition.declaration = static_cast<int>(i);
      transition.from.assign(m.states.size(), false);
      ReadTransition(*tt, machine, at, transition);
      m.transitions.push_back(std::move(transition));
    }
  }
  std::stable_sort(
      m.transitions.begin(), m.transitions.end(),
      [](const TransitionDef& a, const TransitionDef& b) { return a.priority > b.priority; });
  CheckReachable(machine, where);
}

void Loader::ReadTransition(const toml::table& t, int machine, const std::string& where,
                            TransitionDef& tr) {
  const MachineDef& m = def_->machines[machine];
  CheckKeys(t,
            {"name", "from", "to", "when", "exit_time_normalized", "exit_time_seconds",
             "duration_seconds", "curve", "interrupt", "priority", "mode"},
            where, problems_);
  std::string to_name;
  if (auto to = ReadString(t, "to", where, problems_, true)) {
    to_name = *to;
    auto it = std::find_if(m.states.begin(), m.states.end(),
                           [&](const StateDef& s) { return s.name == *to; });
    if (it == m.states.end()) {
      problems_.Add(Join(where, "to"), "unknown state '" + *to + "'");
      tr.to = -1;
    } else {
      tr.to = static_cast<int>(it - m.states.begin());
    }
  } else {
    tr.to = -1;
  }
  std::string from_text;
  if (const toml::node* from = t.get("from")) {
    if (const auto* s = from->as_string()) from_text = s->get();
    if (const auto* a = from->as_array();
        a != nullptr && a->size() == 1 && a->get(0)->is_string()) {
      from_text = a->get(0)->as_string()->get();
    }
    ResolveFrom(*from, machine, Join(where, "from"), tr);
  } else {
    problems_.Add(Join(where, "from"), "missing (a state, [states], \"@tag\" or \"*\")");
  }
  if (tr.to >= 0 && !from_text.empty() && from_text == to_name) tr.from_explicit_self = true;
  tr.name = from_text.empty() ? "[...]->" + to_name : from_text + "->" + to_name;
  if (auto name = ReadString(t, "name", where, problems_, false)) tr.name = *name;
  if (auto when = ReadString(t, "when", where, problems_, false)) {
    if (CompileExpression(*when, Join(where, "when"), tr.when) &&
        tr.when.type() != ValueType::kBool) {
      problems_.Add(Join(where, "when"),
                    "must be a bool expression, got " + std::string(ToString(tr.when.type())));
    }
  }
  if (auto e = ReadNumber(t, "exit_time_normalized", where, problems_, false, 0, 1e6)) {
    tr.exit_normalized = *e;
  }
  if (auto e = ReadNumber(t, "exit_time_seconds", where, problems_, false, 0, 1e6)) {
    tr.exit_seconds = *e;
  }
  if (tr.exit_normalized >= 0 && tr.exit_seconds >= 0) {
    problems_.Add(where, "give exit_time_normalized or exit_time_seconds, not both");
  }
  if (t.get("when") == nullptr && tr.exit_normalized < 0 && tr.exit_seconds < 0) {
    problems_.Add(where, "needs a condition (when) or an exit time");
  }
  if (auto d = ReadNumber(t, "duration_seconds", where, problems_, false, 0, 600)) {
    tr.duration = *d;
  }
  if (auto curve = ReadString(t, "curve", where, problems_, false)) {
    if (*curve == "linear")
      tr.curve = Curve::kLinear;
    else if (*curve == "smoothstep")
      tr.curve = Curve::kSmoothStep;
    else if (*curve == "ease_in")
      tr.curve = Curve::kEaseIn;
    else if (*curve == "ease_out")
      tr.curve = Curve::kEaseOut;
    else
      problems_.Add(Join(where, "curve"),
                    "unknown curve '" + *curve + "' (linear, smoothstep, ease_in, ease_out)");
  }
  if (auto mode = ReadString(t, "mode", where, problems_, false)) {
    if (*mode == "crossfade")
      tr.mode = TransitionMode::kCrossfade;
    else if (*mode == "inertialize")
      tr.mode = TransitionMode::kInertialize;
    else
      problems_.Add(Join(where, "mode"), "unknown mode '" + *mode + "' (crossfade, inertialize)");
  }
  if (auto policy = ReadString(t, "interrupt", where, problems_, false)) {
    if (*policy == "none")
      tr.interrupt = Interrupt::kNone;
    else if (*policy == "any")
      tr.interrupt = Interrupt::kAny;
    else if (*policy == "higher_priority")
      tr.interrupt = Interrupt::kHigherPriority;
    else
      problems_.Add(Join(where, "interrupt"),
                    "unknown policy '" + *policy + "' (none, any, higher_priority)");
  }
  if (auto p = ReadNumber(t, "priority", where, problems_, false, -1000000, 1000000)) {
    tr.priority = static_cast<int>(*p);
  }
  CheckExitTime(tr, machine, where);
}

bool Loader::ResolveFrom(const toml::node& node, int machine, const std::string& where,
                         TransitionDef& tr) {
  const MachineDef& m = def_->machines[machine];
  std::vector<std::string> names;
  if (const auto* s = node.as_string()) {
    names.push_back(s->get());
  } else if (const toml::array* a = node.as_array()) {
    for (size_t i = 0; i < a->size(); ++i) {
      if (const auto* s = a->get(i)->as_string())
        names.push_back(s->get());
      else
        problems_.Add(Index(where, i), "must be a string");
    }
  } else {
    problems_.Add(where, "must be a state, [states], \"@tag\" or \"*\"");
    return false;
  }
  bool ok = true;
  for (const std::string& name : names) {
    bool matched = false;
    for (size_t s = 0; s < m.states.size(); ++s) {
      const StateDef& state = m.states[s];
      bool match = name == "*" || state.name == name;
      if (name.size() > 1 && name[0] == '@') {
        match = std::find(state.tags.begin(), state.tags.end(), name.substr(1)) != state.tags.end();
      }
      if (match) {
        tr.from[s] = true;
        matched = true;
      }
    }
    if (!matched) {
      problems_.Add(where, name[0] == '@' ? "no state has tag '" + name.substr(1) + "'"
                                          : "unknown state '" + name + "'");
      ok = false;
    }
  }
  return ok;
}

// Exit times past the end of a non-looping motion can never be reached by the clip itself.
void Loader::CheckExitTime(const TransitionDef& tr, int machine, const std::string& where) {
  const MachineDef& m = def_->machines[machine];
  for (size_t s = 0; s < m.states.size(); ++s) {
    if (!tr.from[s]) continue;
    const StateDef& state = m.states[s];
    const Motion& motion = state.motion;
    if (tr.exit_normalized >= 0 &&
        (motion.kind == MotionKind::kMachine || motion.kind == MotionKind::kEmpty)) {
      problems_.Add(Join(where, "exit_time_normalized"),
                    "state '" + state.name + "' has no clip, so no normalised time");
    }
    if (motion.loops) continue;
    if (tr.exit_normalized > 1.0) {
      problems_.Add(Join(where, "exit_time_normalized"),
                    FormatNumber(tr.exit_normalized) + " is past the end of state '" + state.name +
                        "' (its motion does not loop)");
    }
    if (tr.exit_seconds >= 0 && motion.kind == MotionKind::kClip) {
      const ClipDef& clip = def_->clips[motion.clip];
      const double length = clip.duration / (clip.speed * state.speed);
      if (tr.exit_seconds > length + 1e-9) {
        problems_.Add(Join(where, "exit_time_seconds"),
                      FormatNumber(tr.exit_seconds) + " s is past the end of clip '" + clip.name +
                          "' (" + FormatNumber(length) + " s at this speed)");
      }
    }
  }
}

void Loader::CheckReachable(int machine, const std::string& where) {
  const MachineDef& m = def_->machines[machine];
  if (m.states.empty()) return;
  std::vector<bool> seen(m.states.size(), false);
  std::deque<int> queue{m.entry};
  seen[m.entry] = true;
  while (!queue.empty()) {
    const int s = queue.front();
    queue.pop_front();
    for (const TransitionDef& tr : m.transitions) {
      if (tr.to >= 0 && tr.from[s] && !seen[tr.to]) {
        seen[tr.to] = true;
        queue.push_back(tr.to);
      }
    }
  }
  for (size_t s = 0; s < m.states.size(); ++s) {
    if (!seen[s]) {
      problems_.Add(Join(Join(where, "states"), m.states[s].name),
                    "unreachable from entry state '" + m.states[m.entry].name + "'");
    }
  }
}

void Loader::ReadLayers(const toml::table& root) {
  const toml::node* node = root.get("layers");
  const toml::array* layers = node != nullptr ? node->as_array() : nullptr;
  if (layers == nullptr || layers->empty()) {
    problems_.Add("layers", "needs at least one layer ([[layers]])");
    return;
  }
  for (size_t i = 0; i < layers->size(); ++i) {
    const std::string where = Index("layers", i);
    const toml::table* t = layers->get(i)->as_table();
    if (t == nullptr) {
      problems_.Add(where, "must be a table");
      continue;
    }
    CheckKeys(*t, {"name", "machine", "blend", "weight", "mask"}, where, problems_);
    LayerDef layer;
    if (auto name = ReadString(*t, "name", where, problems_, true)) layer.name = *name;
    for (const LayerDef& other : def_->layers) {
      if (!layer.name.empty() && other.name == layer.name) {
        problems_.Add(Join(where, "name"), "duplicate layer name '" + layer.name + "'");
      }
    }
    layer.machine = -1;
    if (auto machine = ReadString(*t, "machine", where, problems_, true)) {
      layer.machine = FindMachine(*machine);
      if (layer.machine < 0)
        problems_.Add(Join(where, "machine"), "unknown machine '" + *machine + "'");
    }
    if (auto blend = ReadString(*t, "blend", where, problems_, false)) {
      if (*blend == "additive")
        layer.additive = true;
      else if (*blend != "override")
        problems_.Add(Join(where, "blend"), "must be override or additive");
    }
    if (i == 0 && layer.additive)
      problems_.Add(Join(where, "blend"), "the first layer cannot be additive");
    layer.weight.SetConstant(1.0f);
    if (const toml::node* weight = t->get("weight")) {
      if (auto x = NodeNumber(*weight)) {
        if (!(*x >= 0.0 && *x <= 1.0))
          problems_.Add(Join(where, "weight"), "must be in [0, 1]");
        else
          layer.weight.SetConstant(static_cast<float>(*x));
      } else if (const auto* s = weight->as_string()) {
        if (CompileExpression(s->get(), Join(where, "weight"), layer.weight) &&
            layer.weight.type() != ValueType::kFloat && layer.weight.type() != ValueType::kInt) {
          problems_.Add(Join(where, "weight"), "must be a float expression, got " +
                                                   std::string(ToString(layer.weight.type())));
        }
      } else {
        problems_.Add(Join(where, "weight"), "must be a number in [0, 1] or an expression");
      }
    }
    if (auto mask = ReadString(*t, "mask", where, problems_, false)) {
      auto it = masks_.find(*mask);
      if (it == masks_.end())
        problems_.Add(Join(where, "mask"), "unknown mask '" + *mask + "'");
      else
        layer.mask = it->second;
    }
    def_->layers.push_back(std::move(layer));
  }
}

int Loader::AddMachineSlot(int machine, int parent, int layer, const std::string& prefix,
                           std::vector<int>& path, const std::string& where) {
  if (std::find(path.begin(), path.end(), machine) != path.end()) {
    std::string cycle;
    for (int m : path) cycle += def_->machines[m].name + " -> ";
    problems_.Add(where, "machines nest in a cycle: " + cycle + def_->machines[machine].name);
    return -1;
  }
  if (static_cast<int>(def_->machine_slots.size()) >= kMaxMachineSlots) {
    problems_.Add(where, "more than 256 nested machine instances");
    return -1;
  }
  machine_used_[machine] = true;
  const int slot = static_cast<int>(def_->machine_slots.size());
  MachineSlotDef def;
  def.machine = machine;
  def.parent_slot = parent;
  def.child_slot.assign(def_->machines[machine].states.size(), -1);
  def.layer = layer;
  for (const StateDef& state : def_->machines[machine].states) {
    def.state_labels.push_back(prefix + state.name);
  }
  for (const TransitionDef& tr : def_->machines[machine].transitions) {
    def.transition_labels.push_back(def_->layers[layer].name + ":" + prefix + tr.name);
  }
  def_->machine_slots.push_back(def);
  path.push_back(machine);
  const MachineDef& m = def_->machines[machine];
  for (size_t s = 0; s < m.states.size(); ++s) {
    if (m.states[s].motion.kind != MotionKind::kMachine) continue;
    const int child =
        AddMachineSlot(m.states[s].motion.machine, slot, layer, prefix + m.states[s].name + "/",
                       path, "machines." + m.name + ".states." + m.states[s].name + ".machine");
    if (child < 0) break;
    def_->machine_slots[slot].child_slot[s] = child;
  }
  path.pop_back();
  // Each active entry reports one leaf, or all of its nested machine's leaves.
  int widest = 1;
  for (int child : def_->machine_slots[slot].child_slot) {
    if (child >= 0) widest = std::max(widest, def_->machine_slots[child].report_capacity);
  }
  def_->machine_slots[slot].report_capacity = std::min(256, kMaxActiveStates * widest);
  return slot;
}

// Scratch poses needed to evaluate a machine: one for the crossfade input, plus the most any of
// its states needs (blend spaces sample each clip into its own buffer).
int Loader::PoseBuffersFor(int machine, int depth) const {
  // Only called once the slot tree was built without a cycle, so depth is bounded by it.
  if (depth > kMaxMachineSlots) return 0;
  int most = 0;
  for (const StateDef& s : def_->machines[machine].states) {
    int need = 0;
    if (s.motion.kind == MotionKind::kBlend1D || s.motion.kind == MotionKind::kBlend2D) {
      need = static_cast<int>(s.motion.samples.size());
    } else if (s.motion.kind == MotionKind::kMachine) {
      need = PoseBuffersFor(s.motion.machine, depth + 1);
    }
    most = std::max(most, need);
  }
  return 1 + most;
}

void Loader::BuildMachineSlots() {
  machine_used_.assign(def_->machines.size(), false);
  int most = 0;
  for (size_t i = 0; i < def_->layers.size(); ++i) {
    if (def_->layers[i].machine < 0) continue;  // already reported
    std::vector<int> path;
    const int slot = AddMachineSlot(def_->layers[i].machine, -1, static_cast<int>(i), "", path,
                                    Index("layers", i) + ".machine");
    def_->layer_slot.push_back(slot);
    if (slot < 0) return;
  }
  if (!problems_.empty()) return;  // a nesting cycle would make the walk below unbounded
  for (const LayerDef& layer : def_->layers) {
    most = std::max(most, PoseBuffersFor(layer.machine, 0));
  }
  // The accumulated output and the current layer's pose, plus the deepest machine's scratch.
  def_->pose_buffers = 2 + most;
}

void Loader::CheckUnused() {
  for (size_t i = 0; i < param_used_.size(); ++i) {
    if (!param_used_[i]) {
      problems_.Add(
          Join("params", def_->params[i].signature.name),
          "parameter '" + def_->params[i].signature.name + "' is declared but never used");
    }
  }
  for (size_t i = 0; i < machine_used_.size(); ++i) {
    if (!machine_used_[i]) {
      problems_.Add(Join("machines", def_->machines[i].name),
                    "machine '" + def_->machines[i].name + "' is not used by any layer or state");
    }
  }
}

}  // namespace posecast::graph::internal
