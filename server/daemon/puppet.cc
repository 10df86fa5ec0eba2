#include "server/daemon/puppet.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <glm/gtc/quaternion.hpp>
#include <map>

#include "server/daemon/engine.h"

namespace posecast::daemon {
namespace {

using graph::ValueType;

// IK target slots (GraphInstance::FindTarget / SetTarget / ClearTarget, GRAPH_API.md) through
// templates, so this file builds whether or not the graph has them yet.
template <typename G>
int FindTargetSlot(const G& g, std::string_view name) {
  if constexpr (requires { g.FindTarget(name); }) {
    return g.FindTarget(name);
  } else {
    return -2;  // this build has no IK target slots
  }
}
template <typename G>
void SetTargetSlot(G& g, int slot, const glm::vec3& p, float weight) {
  if constexpr (requires { g.SetTarget(slot, p, weight); }) g.SetTarget(slot, p, weight);
}
template <typename G>
void ClearTargetSlot(G& g, int slot) {
  if constexpr (requires { g.ClearTarget(slot); }) g.ClearTarget(slot);
}

std::string Place(std::string_view label, const BindingConfig& b, std::string_view key) {
  std::string out(label);
  out += ": ";
  out += b.where;
  if (!key.empty()) {
    out += '.';
    out += key;
  }
  out += ": ";
  return out;
}

// The pad value of a control: axes -1..1 (triggers 0..1); buttons 0/1.
float ReadAxis(const ControlRef& c, const input::PadSnapshot& pad) {
  switch (c.kind) {
    case ControlRef::Kind::kPadAxis:
      return pad.pad.axes[static_cast<size_t>(c.index)];
    case ControlRef::Kind::kUsage: {
      const input::RawControl* raw = pad.FindRaw(c.name);
      if (raw == nullptr) return 0.0f;
      return raw->is_axis ? raw->axis : (raw->raw != 0 ? 1.0f : 0.0f);
    }
    default:
      return 0.0f;
  }
}

bool ReadButton(const ControlRef& c, const input::PadSnapshot& pad) {
  switch (c.kind) {
    case ControlRef::Kind::kPadButton:
      return (pad.pad.buttons >> c.index) & 1u;
    case ControlRef::Kind::kRawButton:
      return (pad.raw_buttons_lo >> (c.index - 1)) & 1u;
    case ControlRef::Kind::kHat: {
      const int d = pad.hats[0];
      if (d < 0 || d > 7) return false;
      // 8-way hat: 0 up, clockwise; a diagonal counts for both neighbours.
      const int centre = c.index * 2;
      const int diff = (d - centre + 8) % 8;
      return diff == 0 || diff == 1 || diff == 7;
    }
    case ControlRef::Kind::kUsage: {
      const input::RawControl* raw = pad.FindRaw(c.name);
      if (raw == nullptr) return false;
      return raw->is_axis ? raw->axis > 0.5f : raw->raw != 0;
    }
    default:
      return false;
  }
}

bool IsTrigger(const ControlRef& c) {
  return c.kind == ControlRef::Kind::kPadAxis &&
         (c.index == static_cast<int>(input::PadAxis::kLeftTrigger) ||
          c.index == static_cast<int>(input::PadAxis::kRightTrigger));
}

// Invert, deadzone (rescaled so the output still reaches 1), response exponent.
float Shape(float v, const BindingConfig& b) {
  if (!std::isfinite(v)) v = 0.0f;
  v = std::clamp(b.invert ? -v : v, -1.0f, 1.0f);
  const float m = std::fabs(v);
  if (m <= b.deadzone) return 0.0f;
  const float r = (m - b.deadzone) / (1.0f - b.deadzone);
  const float shaped = b.exponent == 1.0f ? r : std::pow(r, b.exponent);
  return v < 0 ? -shaped : shaped;
}

float Smooth(float& state, float v, float smoothing, float dt) {
  if (smoothing <= 0.0f) return state = v;
  const float alpha = 1.0f - std::exp(-dt / smoothing);
  state += (v - state) * alpha;
  return state;
}

bool SameValue(const graph::Value& a, const graph::Value& b) {
  return a.x == b.x && a.y == b.y && a.z == b.z && a.i == b.i;
}

void WriteParam(ResolvedBinding& rb, const graph::Value& v, graph::GraphInstance& instance,
                TakeWriter* take, int64_t tick) {
  if (rb.has_written && SameValue(rb.written, v)) return;  // writes only on change
  rb.has_written = true;
  rb.written = v;
  instance.SetParam(rb.param, v);
  if (take != nullptr) {
    TakeWrite w;
    w.kind = TakeWrite::Kind::kSet;
    w.index = rb.param;
    w.value = v;
    take->Write(tick, w);
  }
}

}  // namespace

bool ResolveBindings(const EntityInputConfig& input, const graph::GraphDef& graph,
                     const graph::GraphInstance& graph_probe, std::string_view label,
                     std::vector<ResolvedBinding>* out, std::vector<std::string>* problems) {
  const size_t before = problems->size();
  const anim::Skeleton& skeleton = graph.rig->skeleton;
  for (const BindingConfig& b : input.bindings) {
    ResolvedBinding rb;
    rb.config = b;
    switch (b.kind) {
      case BindingConfig::Kind::kAxis:
      case BindingConfig::Kind::kButton: {
        rb.param = graph.FindParam(b.param);
        if (rb.param < 0) {
          problems->push_back(Place(label, b, "param") + "unknown parameter '" + b.param + "'");
          continue;
        }
        const graph::ParamDef& def = graph.params[static_cast<size_t>(rb.param)];
        rb.param_type = def.signature.type;
        const bool number = rb.param_type == ValueType::kFloat || rb.param_type == ValueType::kInt;
        if (b.kind == BindingConfig::Kind::kAxis) {
          if (!number) {
            problems->push_back(Place(label, b, "param") + "an axis drives a float or int " +
                                "parameter; '" + b.param + "' is " +
                                std::string(graph::ToString(rb.param_type)));
            continue;
          }
          if (b.has_range) {
            rb.lo = b.range[0];
            rb.hi = b.range[1];
          } else if (def.has_range) {
            rb.lo = def.min;
            rb.hi = def.max;
          } else {
            rb.lo = IsTrigger(b.control) ? 0.0f : -1.0f;
            rb.hi = 1.0f;
          }
        } else if (!number && rb.param_type != ValueType::kBool &&
                   rb.param_type != ValueType::kTrigger) {
          problems->push_back(Place(label, b, "param") + "a button drives a trigger, bool, " +
                              "float or int parameter; '" + b.param + "' is " +
                              std::string(graph::ToString(rb.param_type)));
          continue;
        }
        break;
      }
      case BindingConfig::Kind::kJoint: {
        for (int s = 0; s < skeleton.num_slots(); ++s) {
          if (skeleton.names[static_cast<size_t>(s)] == b.joint) rb.joint = s;
        }
        if (rb.joint < 0) {
          problems->push_back(Place(label, b, "joint") + "unknown joint '" + b.joint +
                              "' in the rig of graph '" + graph.source_label + "'");
          continue;
        }
        // Rest rotation in the binding's space: the stick offsets the joint from its rest.
        glm::quat q = skeleton.rest_pose[static_cast<size_t>(rb.joint)].rotation;
        if (b.model_space) {
          for (int p = skeleton.parents[static_cast<size_t>(rb.joint)]; p >= 0;
               p = skeleton.parents[static_cast<size_t>(p)]) {
            q = skeleton.rest_pose[static_cast<size_t>(p)].rotation * q;
          }
        }
        rb.rest = glm::normalize(q);
        break;
      }
      case BindingConfig::Kind::kTarget: {
        rb.target = FindTargetSlot(graph_probe, b.target);
        if (rb.target == -2) {
          problems->push_back(Place(label, b, "target") + "this build's graphs have no IK " +
                              "target slots (GraphInstance::SetTarget)");
          continue;
        }
        if (rb.target < 0) {
          problems->push_back(Place(label, b, "target") + "graph '" + graph.source_label +
                              "' declares no target slot '" + b.target + "'");
          continue;
        }
        break;
      }
    }
    out->push_back(std::move(rb));
  }
  return problems->size() == before;
}

void ApplyBindings(std::span<ResolvedBinding> bindings, const input::PadSnapshot& pad, float dt,
                   graph::GraphInstance& instance, TakeWriter* take, int64_t tick) {
  for (ResolvedBinding& rb : bindings) {
    const BindingConfig& b = rb.config;
    if (!pad.connected) {
      // Authored motion takes over again; parameters keep their last values.
      if (rb.active) {
        TakeWrite w;
        w.index = b.kind == BindingConfig::Kind::kJoint ? rb.joint : rb.target;
        if (b.kind == BindingConfig::Kind::kJoint) {
          instance.ClearJointOverride(rb.joint);
          w.kind = TakeWrite::Kind::kClearJoint;
        } else {
          ClearTargetSlot(instance, rb.target);
          w.kind = TakeWrite::Kind::kClearTarget;
        }
        if (take != nullptr) take->Write(tick, w);
        rb.active = false;
      }
      rb.pressed = false;
      continue;
    }
    switch (b.kind) {
      case BindingConfig::Kind::kAxis: {
        const float v = Smooth(rb.smoothed[0], Shape(ReadAxis(b.control, pad), b), b.smoothing, dt);
        // Sticks span -1..1 onto [lo, hi]; triggers 0..1.
        const float u = IsTrigger(b.control) ? v : (v + 1.0f) * 0.5f;
        const float out = rb.lo + (rb.hi - rb.lo) * u;
        graph::Value value;
        if (rb.param_type == ValueType::kInt)
          value.i = static_cast<int32_t>(std::lround(out));
        else
          value.x = out;
        WriteParam(rb, value, instance, take, tick);
        break;
      }
      case BindingConfig::Kind::kButton: {
        const bool down = ReadButton(b.control, pad);
        const bool edge = down && !rb.pressed;
        rb.pressed = down;
        if (rb.param_type == ValueType::kTrigger) {
          if (edge) {
            instance.Fire(rb.param);
            if (take != nullptr) {
              TakeWrite w;
              w.kind = TakeWrite::Kind::kFire;
              w.index = rb.param;
              take->Write(tick, w);
            }
          }
          break;
        }
        graph::Value value;
        if (rb.param_type == ValueType::kBool)
          value.i = down ? 1 : 0;
        else if (rb.param_type == ValueType::kInt)
          value.i = static_cast<int32_t>(std::lround(down ? b.pressed : b.released));
        else
          value.x = down ? b.pressed : b.released;
        WriteParam(rb, value, instance, take, tick);
        break;
      }
      case BindingConfig::Kind::kJoint:
      case BindingConfig::Kind::kTarget: {
        const float h = Smooth(rb.smoothed[0], Shape(ReadAxis(b.axes[0], pad), b), b.smoothing, dt);
        const float v = Smooth(rb.smoothed[1], Shape(ReadAxis(b.axes[1], pad), b), b.smoothing, dt);
        TakeWrite w;
        if (b.kind == BindingConfig::Kind::kJoint) {
          // Stick right = yaw right (about -Y), stick up (-1 in HID) = pitch up (about -X).
          const glm::quat yaw = glm::angleAxis(glm::radians(b.yaw * h), glm::vec3(0, -1, 0));
          const glm::quat pitch = glm::angleAxis(glm::radians(b.pitch * v), glm::vec3(1, 0, 0));
          graph::JointOverride o;
          o.rotation = b.model_space ? yaw * pitch * rb.rest : rb.rest * yaw * pitch;
          o.model_space = b.model_space;
          o.weight = b.weight;
          if (rb.active && rb.smoothed_out[0] == h && rb.smoothed_out[1] == v) break;  // unchanged
          instance.SetJointOverride(rb.joint, o);
          w.kind = TakeWrite::Kind::kJoint;
          w.index = rb.joint;
          w.joint = o;
        } else {
          const glm::vec3 p(b.origin[0] + b.offset[0] * h, b.origin[1] - b.offset[1] * v,
                            b.origin[2]);
          if (rb.active && rb.smoothed_out[0] == h && rb.smoothed_out[1] == v) break;  // unchanged
          SetTargetSlot(instance, rb.target, p, b.weight);
          w.kind = TakeWrite::Kind::kTarget;
          w.index = rb.target;
          w.target = p;
          w.weight = b.weight;
        }
        rb.active = true;
        rb.smoothed_out[0] = h;
        rb.smoothed_out[1] = v;
        if (take != nullptr) take->Write(tick, w);
        break;
      }
    }
  }
}

struct Puppet::Bound {
  uint32_t entity_id = 0;
  std::string name;
  int slot = -1;  // hub slot, -1 without bindings
  std::vector<ResolvedBinding> bindings;
  input::PadSnapshot pad;  // scratch copy (no allocation: fixed arrays)
  uint64_t last_reports = 0, last_generation = 0;
  bool last_connected = false;
  int64_t last_tick = -1;
  // Takes.
  std::unique_ptr<TakeWriter> take;
  TakeHeader header;  // filled at Create, snapshot added when the take starts
  bool take_started = false;
};

Puppet::~Puppet() = default;

bool Puppet::NeedsInput(const DaemonConfig& config) {
  for (const EntityConfig& e : config.entities) {
    if (!e.input.bindings.empty()) return true;
  }
  return false;
}

std::unique_ptr<Puppet> Puppet::Create(const DaemonConfig& config, Engine& engine,
                                       input::InputHub* hub, PuppetOptions options,
                                       std::vector<std::string>* problems) {
  std::unique_ptr<Puppet> puppet(new Puppet());
  puppet->engine_ = &engine;
  puppet->hub_ = hub;
  puppet->period_ns_ = engine.period_ns();
  const std::shared_ptr<const Catalog> catalog = engine.catalog();
  bool any_record = false;
  for (const EntityConfig& e : config.entities) any_record = any_record || e.input.record;
  std::map<std::string, int> slots;  // selector text -> hub slot
  const size_t before = problems->size();
  for (const EntityConfig& e : config.entities) {
    const bool driven = !e.input.bindings.empty() ||
                        std::find(options.also_driven.begin(), options.also_driven.end(), e.id) !=
                            options.also_driven.end();
    const bool record = !options.take_dir.empty() &&
                        (e.input.record || (!any_record && options.record_all && driven));
    if (e.input.bindings.empty() && !record) continue;
    const CatalogEntity* ce = nullptr;
    for (const CatalogEntity& c : catalog->entities) {
      if (c.name == e.id) ce = &c;
    }
    if (ce == nullptr) continue;  // not created (the engine logged why)
    auto bound = std::make_unique<Bound>();
    bound->entity_id = ce->id;
    bound->name = e.id;
    graph::GraphInstance probe(ce->def);
    if (!ResolveBindings(e.input, *ce->def, probe, options.label, &bound->bindings, problems)) {
      continue;
    }
    if (!bound->bindings.empty() && hub != nullptr && options.slots != nullptr) {
      const auto it = options.slots->find(e.input.controller);
      bound->slot = it == options.slots->end() ? -1 : it->second;
    } else if (!bound->bindings.empty() && hub != nullptr) {
      auto [it, fresh] = slots.try_emplace(e.input.controller, -1);
      if (fresh) {
        input::DeviceSelector selector;
        std::string why;
        input::DeviceSelector::Parse(e.input.controller, selector, why);  // checked at parse
        it->second = hub->AddSlot(selector);
      }
      bound->slot = it->second;
    }
    if (record) {
      std::string error;
      std::error_code ec;
      std::filesystem::create_directories(options.take_dir, ec);
      const auto now = std::chrono::system_clock::now();
      const std::time_t t = std::chrono::system_clock::to_time_t(now);
      std::tm tm{};
      gmtime_r(&t, &tm);
      char stamp[32];
      std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &tm);
      // A restart within the same second gets "-2", "-3", ... (Open never overwrites).
      for (int n = 1; n <= 100 && bound->take == nullptr; ++n) {
        std::string suffix;
        if (n > 1) suffix.append("-").append(std::to_string(n));
        const std::filesystem::path file =
            options.take_dir / (e.id + "-" + stamp + suffix + ".take");
        if (std::filesystem::exists(file, ec)) continue;
        bound->take = TakeWriter::Open(file, ce->def->rig->skeleton.num_slots(), &error);
      }
      if (bound->take == nullptr) {
        problems->push_back(error);
        continue;
      }
      TakeHeader& h = bound->header;
      h.entity = e.id;
      h.graph = ce->graph;
      h.graph_path = "default";
      h.graph_label = ce->def->source_label;
      for (const GraphConfig& g : config.graphs) {
        if (g.name == ce->graph) h.graph_path = std::filesystem::absolute(g.path).string();
      }
      h.rig = ce->rig;
      h.rig_path = "default";
      for (const RigConfig& r : config.rigs) {
        if (r.name == ce->rig) {
          h.rig_path = r.path == "default" ? r.path : std::filesystem::absolute(r.path).string();
        }
      }
      h.tick_rate = engine.tick_rate_hz();
      for (const graph::ParamDef& p : ce->def->params) h.params.push_back(p.signature.name);
      h.slots = ce->def->rig->skeleton.names;
    }
    puppet->bound_.push_back(std::move(bound));
  }
  if (problems->size() != before) return nullptr;
  return puppet;
}

void Puppet::OnInput(int64_t tick, int advance) {
  for (auto& bp : bound_) {
    Bound& b = *bp;
    graph::GraphInstance* instance = engine_->mutable_instance(b.entity_id);
    if (instance == nullptr) continue;  // removed by a reload
    TakeWriter* take = b.take.get();
    if (take != nullptr && !b.take_started) {
      // The take starts here: the state as of now (commands and wander of this tick applied),
      // then every later input. One allocation when a take starts, never again.
      b.header.start_tick = tick;
      b.header.snapshot = instance->Snapshot();
      take->Begin(std::move(b.header));
      b.take_started = true;
    }
    if (b.slot < 0) continue;
    if (!hub_->Latest(b.slot, b.pad)) continue;
    const float dt = static_cast<float>(b.last_tick < 0 ? advance : tick - b.last_tick) *
                     static_cast<float>(period_ns_) * 1e-9f;
    b.last_tick = tick;
    const bool fresh = b.pad.reports != b.last_reports || b.pad.generation != b.last_generation ||
                       b.pad.connected != b.last_connected;
    if (fresh) {
      if (b.pad.connected && b.pad.reports > 0 &&
          (b.pad.reports != b.last_reports || b.pad.generation != b.last_generation)) {
        applied_report_ns_.store(b.pad.last_report_ns, std::memory_order_relaxed);
        applied_reports_.store(b.pad.reports, std::memory_order_relaxed);
        applied_tick_.store(tick, std::memory_order_release);
      }
      b.last_reports = b.pad.reports;
      b.last_generation = b.pad.generation;
      b.last_connected = b.pad.connected;
      if (take != nullptr) {
        TakePad p;
        p.connected = b.pad.connected;
        p.reports = b.pad.reports;
        std::copy(b.pad.pad.axes.begin(), b.pad.pad.axes.end(), p.axes);
        p.buttons = b.pad.pad.buttons;
        take->Pad(tick, p);
      }
    }
    ApplyBindings(b.bindings, b.pad, dt, *instance, take, tick);
  }
}

void Puppet::OnEvaluated(int64_t tick, int advance) {
  for (auto& bp : bound_) {
    Bound& b = *bp;
    if (b.take == nullptr || !b.take_started) continue;
    graph::GraphInstance* instance = engine_->mutable_instance(b.entity_id);
    if (instance == nullptr) continue;
    b.take->Pose(tick, advance, instance->PoseHash(), instance->local_pose());
  }
}

void Puppet::OnApplied(int64_t tick, uint32_t entity_id, const TakeWrite& write) {
  for (auto& bp : bound_) {
    Bound& b = *bp;
    // Inputs before the take's snapshot are inside it.
    if (b.entity_id == entity_id && b.take != nullptr && b.take_started) {
      b.take->Write(tick, write);
    }
  }
}

void Puppet::OnCommand(int64_t tick, const Command& c) {
  TakeWrite w;
  w.index = c.param;
  switch (c.kind) {
    case Command::Kind::kSetParam:
      w.kind = TakeWrite::Kind::kSet;
      w.value = c.value;
      break;
    case Command::Kind::kFire:
      w.kind = TakeWrite::Kind::kFire;
      break;
    case Command::Kind::kSetJointOverride:
      w.kind = TakeWrite::Kind::kJoint;
      w.joint.rotation = c.rotation;
      w.joint.translation = c.translation;
      w.joint.has_translation = c.has_translation;
      w.joint.model_space = c.model_space;
      w.joint.weight = c.weight;
      break;
    case Command::Kind::kClearJointOverride:
      w.kind = TakeWrite::Kind::kClearJoint;
      break;
    case Command::Kind::kSetTarget:
      w.kind = TakeWrite::Kind::kTarget;
      w.target = c.target;
      w.weight = c.weight;
      break;
    case Command::Kind::kClearTarget:
      w.kind = TakeWrite::Kind::kClearTarget;
      break;
    default:
      return;  // not an entity input
  }
  OnApplied(tick, c.entity_id, w);
}

std::vector<std::filesystem::path> Puppet::take_files() const {
  std::vector<std::filesystem::path> files;
  for (const auto& b : bound_) {
    if (b->take != nullptr) files.push_back(b->take->path());
  }
  return files;
}

Puppet::Applied Puppet::last_applied() const {
  Applied a;
  a.tick = applied_tick_.load(std::memory_order_acquire);
  a.report_ns = applied_report_ns_.load(std::memory_order_relaxed);
  a.reports = applied_reports_.load(std::memory_order_relaxed);
  return a;
}

}  // namespace posecast::daemon
