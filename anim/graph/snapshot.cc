// GraphInstance::Snapshot / Restore: the layout is documented in anim/graph/snapshot.h. The
// decoder treats its input as untrusted: every read is bounds-checked, every index and number
// is validated against the graph before anything in the instance changes.
#include "anim/graph/snapshot.h"

#include <cmath>
#include <cstring>
#include <string>
#include <string_view>

#include "anim/graph/graph_instance.h"

namespace posecast::graph {
namespace {

// Phases and times beyond this are refused: far past any real session, and they keep every
// later floor()/cast in the clip-time code well inside integer range.
constexpr double kMaxTime = 1e12;
constexpr int64_t kMaxTick = int64_t{1} << 53;

class Fnv {
 public:
  void Bytes(const void* data, size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) hash_ = (hash_ ^ p[i]) * 0x100000001b3ull;
  }
  void U64(uint64_t v) {
    unsigned char b[8];
    for (int i = 0; i < 8; ++i) b[i] = static_cast<unsigned char>(v >> (8 * i));
    Bytes(b, 8);
  }
  void I64(int64_t v) { U64(static_cast<uint64_t>(v)); }
  void F64(double v) {
    uint64_t bits;
    std::memcpy(&bits, &v, 8);
    U64(bits);
  }
  void Str(std::string_view s) {
    U64(s.size());
    Bytes(s.data(), s.size());
  }
  uint64_t value() const { return hash_; }

 private:
  uint64_t hash_ = 0xcbf29ce484222325ull;
};

class Writer {
 public:
  explicit Writer(std::string* out) : out_(out) {}
  void Raw(const void* data, size_t n) { out_->append(static_cast<const char*>(data), n); }
  void U(uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) out_->push_back(static_cast<char>(v >> (8 * i) & 0xFF));
  }
  void U32(uint32_t v) { U(v, 4); }
  void U64(uint64_t v) { U(v, 8); }
  void I16(int16_t v) { U(static_cast<uint16_t>(v), 2); }
  void I32(int32_t v) { U(static_cast<uint32_t>(v), 4); }
  void I64(int64_t v) { U(static_cast<uint64_t>(v), 8); }
  void F32(float v) {
    uint32_t bits;
    std::memcpy(&bits, &v, 4);
    U32(bits);
  }
  void F64(double v) {
    uint64_t bits;
    std::memcpy(&bits, &v, 8);
    U64(bits);
  }

 private:
  std::string* out_;
};

class Reader {
 public:
  explicit Reader(std::string_view bytes) : bytes_(bytes) {}
  bool ok() const { return ok_; }
  size_t offset() const { return pos_; }
  bool at_end() const { return pos_ == bytes_.size(); }
  uint64_t U(int bytes) {
    if (!ok_ || bytes_.size() - pos_ < static_cast<size_t>(bytes)) {
      ok_ = false;
      return 0;
    }
    uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) {
      v |= uint64_t{static_cast<unsigned char>(bytes_[pos_ + i])} << (8 * i);
    }
    pos_ += bytes;
    return v;
  }
  bool Magic() {
    if (bytes_.size() < 4 || std::memcmp(bytes_.data(), kSnapshotMagic, 4) != 0) return false;
    pos_ = 4;
    return true;
  }
  uint32_t U32() { return static_cast<uint32_t>(U(4)); }
  uint64_t U64() { return U(8); }
  int16_t I16() { return static_cast<int16_t>(static_cast<uint16_t>(U(2))); }
  int32_t I32() { return static_cast<int32_t>(U32()); }
  int64_t I64() { return static_cast<int64_t>(U64()); }
  float F32() {
    const uint32_t bits = U32();
    float v;
    std::memcpy(&v, &bits, 4);
    return v;
  }
  double F64() {
    const uint64_t bits = U64();
    double v;
    std::memcpy(&v, &bits, 8);
    return v;
  }

 private:
  std::string_view bytes_;
  size_t pos_ = 0;
  bool ok_ = true;
};

void WriteValue(Writer& w, const Value& v) {
  w.F32(v.x);
  w.F32(v.y);
  w.F32(v.z);
  w.I32(v.i);
}

Value ReadValue(Reader& r) {
  Value v;
  v.x = r.F32();
  v.y = r.F32();
  v.z = r.F32();
  v.i = r.I32();
  return v;
}

// A value SetParam could have produced (or smoothing between two such values).
bool ValidValue(const ParamDef& p, const Value& v) {
  auto in_range = [&](float f) {
    return std::isfinite(f) && (!p.has_range || (f >= p.min && f <= p.max));
  };
  switch (p.signature.type) {
    case ValueType::kFloat:
      return in_range(v.x);
    case ValueType::kVec2:
      return in_range(v.x) && in_range(v.y) && v.z == 0.0f;
    case ValueType::kVec3:
      return in_range(v.x) && in_range(v.y) && in_range(v.z);
    case ValueType::kInt:
      return !p.has_range || (v.i >= p.min && v.i <= p.max);
    case ValueType::kBool:
      return v.i == 0 || v.i == 1;
    case ValueType::kEnum:
      return v.i >= 0 && v.i < static_cast<int>(p.signature.enum_values.size());
    case ValueType::kTrigger:
      return true;
  }
  return false;
}

bool FiniteTime(double t) { return std::isfinite(t) && std::fabs(t) <= kMaxTime; }

// --- Joint overrides and inertialization (version 3) ---------------------------------------

void WriteTransformTR(Writer& w, const anim::Transform& t) {
  w.F32(t.translation.x);
  w.F32(t.translation.y);
  w.F32(t.translation.z);
  w.F32(t.rotation.w);
  w.F32(t.rotation.x);
  w.F32(t.rotation.y);
  w.F32(t.rotation.z);
}

// Translation within 1e9 and a unit rotation (up to kUnitRotationTolerance); scale is not
// stored (the inertialization never reads it) and comes back as 1.
bool ReadTransformTR(Reader& r, anim::Transform* t) {
  for (int c = 0; c < 3; ++c) t->translation[c] = r.F32();
  t->rotation.w = r.F32();
  t->rotation.x = r.F32();
  t->rotation.y = r.F32();
  t->rotation.z = r.F32();
  t->scale = glm::vec3(1.0f);
  for (int c = 0; c < 3; ++c) {
    if (!std::isfinite(t->translation[c]) || std::fabs(t->translation[c]) > 1e9f) return false;
  }
  return anim::IsUnitRotation(t->rotation);
}

void WriteVec3(Writer& w, const glm::vec3& v) {
  w.F32(v.x);
  w.F32(v.y);
  w.F32(v.z);
}

bool ReadVec3(Reader& r, glm::vec3* v, float limit) {
  for (int c = 0; c < 3; ++c) (*v)[c] = r.F32();
  for (int c = 0; c < 3; ++c) {
    if (!std::isfinite((*v)[c]) || std::fabs((*v)[c]) > limit) return false;
  }
  return true;
}

void WriteInertState(Writer& w, const std::vector<JointOverride>& overrides,
                     const std::vector<uint8_t>& set, const std::vector<InertialState>& inertial) {
  w.U32(static_cast<uint32_t>(overrides.size()));
  for (size_t s = 0; s < overrides.size(); ++s) {
    w.U(set[s], 1);
    if (set[s] == 0) continue;
    const JointOverride& o = overrides[s];
    w.F32(o.rotation.w);
    w.F32(o.rotation.x);
    w.F32(o.rotation.y);
    w.F32(o.rotation.z);
    WriteVec3(w, o.translation);
    w.U(o.has_translation ? 1 : 0, 1);
    w.U(o.model_space ? 1 : 0, 1);
    w.F32(o.weight);
  }
  w.U32(static_cast<uint32_t>(inertial.size()));
  for (const InertialState& st : inertial) {
    w.U(st.phase, 1);
    w.I16(st.transition);
    w.I64(st.fire_tick);
    w.I64(st.out_tick[0]);
    w.I64(st.out_tick[1]);
    w.I64(st.target_tick);
    w.F64(st.duration);
    w.F64(st.elapsed);
    w.F64(st.length);
    w.F64(st.tau);
    for (int k = 0; k < 2; ++k) {
      if (st.out_tick[k] < 0) continue;
      for (const anim::Transform& t : st.out[k]) WriteTransformTR(w, t);
    }
    if (st.phase == InertialState::kExtrapolating) {
      for (const anim::Transform& t : st.target) WriteTransformTR(w, t);
    }
    if (st.phase == InertialState::kDecaying) {
      for (size_t i = 0; i < st.x0.size(); ++i) {
        WriteVec3(w, st.x0[i]);
        WriteVec3(w, st.v0[i]);
      }
    }
  }
}

// Decodes into *overrides, *set and *inertial (already sized like the instance's); on failure
// returns false with *why set.
bool ReadInertState(Reader& r, const GraphDef& g, const std::vector<int>& inertial_index,
                    int64_t next_tick, std::vector<JointOverride>* overrides,
                    std::vector<uint8_t>* set, std::vector<InertialState>* inertial,
                    std::string* why) {
  auto bad = [&](const std::string& text) {
    *why = r.ok() ? text : "truncated at byte " + std::to_string(r.offset());
    return false;
  };
  const uint32_t num_overrides = r.U32();
  if (!r.ok() || num_overrides != overrides->size()) {
    return bad("joint override count does not match the rig");
  }
  for (uint32_t s = 0; s < num_overrides; ++s) {
    const std::string where = "joint override " + std::to_string(s) + ": ";
    const uint64_t flag = r.U(1);
    if (!r.ok() || flag > 1) return bad(where + "bad set flag");
    (*set)[s] = static_cast<uint8_t>(flag);
    JointOverride& o = (*overrides)[s];
    o = JointOverride{};
    if (flag == 0) continue;
    o.rotation.w = r.F32();
    o.rotation.x = r.F32();
    o.rotation.y = r.F32();
    o.rotation.z = r.F32();
    const bool translation_ok = ReadVec3(r, &o.translation, 1e30f);
    const uint64_t has_translation = r.U(1), model_space = r.U(1);
    o.weight = r.F32();
    if (!r.ok()) return bad("");
    if (!anim::IsUnitRotation(o.rotation)) return bad(where + "rotation is not a unit quaternion");
    if (!translation_ok) return bad(where + "translation not finite");
    if (has_translation > 1 || model_space > 1) return bad(where + "bad flags");
    if (!(o.weight >= 0.0f && o.weight <= 1.0f)) return bad(where + "weight out of [0, 1]");
    o.has_translation = has_translation != 0;
    o.model_space = model_space != 0;
  }
  const uint32_t num_inertial = r.U32();
  if (!r.ok() || num_inertial != inertial->size()) {
    return bad("inertialization count does not match the graph");
  }
  uint32_t index = 0;
  for (size_t slot = 0; slot < inertial_index.size(); ++slot) {
    if (inertial_index[slot] < 0) continue;
    InertialState& st = (*inertial)[index++];
    const MachineDef& machine = g.machines[g.machine_slots[slot].machine];
    const std::string where = "inertialization of machine slot " + std::to_string(slot) + ": ";
    const uint64_t phase = r.U(1);
    st.transition = r.I16();
    st.fire_tick = r.I64();
    st.out_tick[0] = r.I64();
    st.out_tick[1] = r.I64();
    st.target_tick = r.I64();
    st.duration = r.F64();
    st.elapsed = r.F64();
    st.length = r.F64();
    st.tau = r.F64();
    if (!r.ok()) return bad("");
    if (phase > InertialState::kDecaying) return bad(where + "bad phase");
    st.phase = static_cast<uint8_t>(phase);
    const bool idle = st.phase == InertialState::kIdle;
    if (idle ? st.transition != -1
             : (st.transition < 0 ||
                st.transition >= static_cast<int>(machine.transitions.size()) ||
                machine.transitions[st.transition].mode != TransitionMode::kInertialize)) {
      return bad(where + "bad transition " + std::to_string(st.transition));
    }
    auto tick_ok = [&](int64_t t) { return t >= -1 && t < next_tick; };
    if (!tick_ok(st.fire_tick) || !tick_ok(st.out_tick[0]) || !tick_ok(st.out_tick[1]) ||
        !tick_ok(st.target_tick) || (st.out_tick[0] < 0 && st.out_tick[1] >= 0) ||
        (st.out_tick[1] >= 0 && st.out_tick[1] >= st.out_tick[0])) {
      return bad(where + "bad ticks");
    }
    if (!FiniteTime(st.duration) || !FiniteTime(st.elapsed) || !FiniteTime(st.length) ||
        !FiniteTime(st.tau) || st.duration < 0.0 || st.elapsed < 0.0 || st.length < 0.0 ||
        st.tau < 0.0 || (st.phase == InertialState::kDecaying && !(st.length > 0.0))) {
      return bad(where + "time out of range");
    }
    for (int k = 0; k < 2; ++k) {
      if (st.out_tick[k] < 0) continue;
      for (anim::Transform& t : st.out[k]) {
        if (!ReadTransformTR(r, &t) || !r.ok()) return bad(where + "bad output pose");
      }
    }
    if (st.phase == InertialState::kExtrapolating) {
      if (st.target_tick < 0) return bad(where + "bad ticks");
      for (anim::Transform& t : st.target) {
        if (!ReadTransformTR(r, &t) || !r.ok()) return bad(where + "bad target pose");
      }
    }
    if (st.phase == InertialState::kDecaying) {
      for (size_t i = 0; i < st.x0.size(); ++i) {
        if (!ReadVec3(r, &st.x0[i], 1e9f) || !ReadVec3(r, &st.v0[i], 1e9f)) {
          return bad(where + "bad offset");
        }
      }
    }
    if (!r.ok()) return bad("");
    st.request_tick = -1;
    st.request_transition = -1;
    st.eval_tick = -1;
    st.root_eval_tick = -1;
  }
  return r.ok() || bad("");
}

// --- Root motion (version 4) -----------------------------------------------------------------

void WriteDelta(Writer& w, const anim::RootDelta& d) {
  WriteVec3(w, d.translation);
  w.F32(d.yaw);
}

bool ReadDelta(Reader& r, anim::RootDelta* d) {
  const bool ok = ReadVec3(r, &d->translation, 1e9f);
  d->yaw = r.F32();
  return ok && std::isfinite(d->yaw) && std::fabs(d->yaw) <= 1e9f;
}

void WriteRootMotion(Writer& w, const anim::RootPlacement& placement,
                     const std::vector<InertialState>& inertial) {
  for (int c = 0; c < 3; ++c) w.F64(placement.position[c]);
  w.F64(placement.yaw);
  for (const InertialState& st : inertial) {
    WriteDelta(w, st.root_velocity);
    WriteDelta(w, st.root_offset);
  }
}

// Placement: finite, |coordinates| within 1e12, yaw in [-pi, pi]; root velocities finite.
bool ReadRootMotion(Reader& r, anim::RootPlacement* placement, std::vector<InertialState>* inertial,
                    std::string* why) {
  bool position_ok = true;
  for (int c = 0; c < 3; ++c) {
    placement->position[c] = r.F64();
    position_ok = position_ok && FiniteTime(placement->position[c]);
  }
  placement->yaw = r.F64();
  if (!r.ok()) {
    *why = "truncated at byte " + std::to_string(r.offset());
    return false;
  }
  if (!position_ok || !(std::fabs(placement->yaw) <= 3.14159266)) {
    *why = "placement out of range";
    return false;
  }
  for (size_t i = 0; i < inertial->size(); ++i) {
    InertialState& st = (*inertial)[i];
    const bool ok = ReadDelta(r, &st.root_velocity) && ReadDelta(r, &st.root_offset);
    if (!r.ok()) {
      *why = "truncated at byte " + std::to_string(r.offset());
      return false;
    }
    if (!ok) {
      *why = "root motion of inertialization " + std::to_string(i) + " out of range";
      return false;
    }
  }
  return true;
}

}  // namespace

uint64_t GraphIdentityHash(const GraphDef& g) {
  Fnv h;
  h.I64(g.tick_hz);
  h.I64(g.max_transitions_per_tick);
  h.U64(g.params.size());
  for (const ParamDef& p : g.params) {
    h.Str(p.signature.name);
    h.I64(static_cast<int>(p.signature.type));
    h.I64(p.signature.trigger_bit);
    h.U64(p.signature.enum_values.size());
  }
  h.U64(g.clips.size());
  for (const ClipDef& c : g.clips) {
    h.Str(c.name);
    h.F64(c.duration);
  }
  h.U64(g.machines.size());
  for (const MachineDef& m : g.machines) {
    h.Str(m.name);
    h.U64(m.states.size());
    for (const StateDef& s : m.states) h.Str(s.name);
    h.U64(m.transitions.size());
    for (const TransitionDef& t : m.transitions) h.Str(t.name);
  }
  h.U64(g.machine_slots.size());
  for (const MachineSlotDef& s : g.machine_slots) {
    h.I64(s.machine);
    h.I64(s.parent_slot);
  }
  h.U64(g.layers.size());
  for (const LayerDef& l : g.layers) h.Str(l.name);
  const anim::Skeleton& skeleton = g.rig->skeleton;
  h.U64(skeleton.names.size());
  for (const std::string& name : skeleton.names) h.Str(name);
  for (int parent : skeleton.parents) h.I64(parent);
  h.I64(skeleton.num_joints());
  h.U64(g.ik.size());
  for (const IkNodeDef& n : g.ik) {
    h.Str(n.name);
    h.I64(static_cast<int>(n.kind));
    h.I64(n.slot);
    h.U64(n.joints.size());
    for (int j : n.joints) h.I64(j);
  }
  h.U64(g.target_slots.size());
  for (const std::string& name : g.target_slots) h.Str(name);
  return h.value();
}

std::string GraphInstance::Snapshot() const {
  std::string out;
  Writer w(&out);
  w.Raw(kSnapshotMagic, 4);
  w.U32(kSnapshotVersion);
  w.U64(GraphIdentityHash(*graph_));
  w.I64(next_tick_);
  w.U32(static_cast<uint32_t>(values_.size()));
  for (size_t i = 0; i < values_.size(); ++i) {
    WriteValue(w, values_[i]);
    WriteValue(w, targets_[i]);
  }
  w.U64(pending_triggers_);
  for (int bit = 0; bit < kMaxTriggers; ++bit) w.I32(trigger_age_[bit]);
  w.U32(static_cast<uint32_t>(machines_.size()));
  for (const MachineState& m : machines_) {
    w.I32(m.count);
    w.I64(m.last_tick);
    for (int i = 0; i < m.count; ++i) {
      const ActiveState& a = m.stack[i];
      w.I16(a.state);
      w.I16(a.transition);
      w.F64(a.elapsed);
      w.F64(a.phase);
      w.F64(a.fade_elapsed);
      w.F64(a.fade_duration);
      w.F32(a.fade_weight);
    }
  }
  w.U32(static_cast<uint32_t>(target_slots_.size()));
  for (const TargetSlot& t : target_slots_) {
    w.U(t.set, 1);
    w.F32(t.target.x);
    w.F32(t.target.y);
    w.F32(t.target.z);
    w.F32(t.weight);
  }
  w.U32(static_cast<uint32_t>(ik_warm_.size()));
  for (const glm::quat& q : ik_warm_) {
    w.F32(q.w);
    w.F32(q.x);
    w.F32(q.y);
    w.F32(q.z);
  }
  WriteInertState(w, overrides_, override_set_, inertial_);
  WriteRootMotion(w, placement_, inertial_);
  return out;
}

bool GraphInstance::Restore(std::string_view bytes, std::string* error) {
  const GraphDef& g = *graph_;
  Reader r(bytes);
  auto fail = [&](const std::string& why) {
    *error = "snapshot: " + why;
    return false;
  };
  auto truncated = [&] { return fail("truncated at byte " + std::to_string(r.offset())); };
  if (!r.Magic()) return fail("not a graph snapshot (bad magic)");
  const uint32_t version = r.U32();
  if (!r.ok()) return truncated();
  if (version != kSnapshotVersion && version != kSnapshotVersionNoRootMotion) {
    return fail("version " + std::to_string(version) + " is not supported (expected " +
                std::to_string(kSnapshotVersionNoRootMotion) + " or " +
                std::to_string(kSnapshotVersion) + ")");
  }
  const uint64_t identity = r.U64();
  if (!r.ok()) return truncated();
  if (identity != GraphIdentityHash(g)) {
    return fail("taken from a different graph or rig than '" + g.source_label + "'");
  }
  const int64_t next_tick = r.I64();
  if (!r.ok()) return truncated();
  if (next_tick < 0 || next_tick > kMaxTick) {
    return fail("tick " + std::to_string(next_tick) + " out of range");
  }
  const uint32_t num_params = r.U32();
  if (!r.ok()) return truncated();
  if (num_params != g.params.size()) return fail("parameter count does not match the graph");
  // Decode into copies; the instance changes only once everything has been checked.
  std::vector<Value> values(num_params), targets(num_params);
  for (uint32_t i = 0; i < num_params; ++i) {
    values[i] = ReadValue(r);
    targets[i] = ReadValue(r);
    if (!r.ok()) return truncated();
    const ParamDef& p = g.params[i];
    if (!ValidValue(p, values[i]) || !ValidValue(p, targets[i])) {
      return fail("parameter '" + p.signature.name + "': value out of its type or range");
    }
  }
  uint64_t declared_triggers = 0;
  for (const ParamDef& p : g.params) {
    if (p.signature.type == ValueType::kTrigger)
      declared_triggers |= uint64_t{1} << p.signature.trigger_bit;
  }
  const uint64_t pending = r.U64();
  std::vector<int32_t> ages(kMaxTriggers);
  for (int bit = 0; bit < kMaxTriggers; ++bit) ages[bit] = r.I32();
  if (!r.ok()) return truncated();
  if ((pending & ~declared_triggers) != 0) return fail("pending trigger bit not declared");
  for (int bit = 0; bit < kMaxTriggers; ++bit) {
    if (ages[bit] < 0) return fail("negative trigger age");
  }
  const uint32_t num_slots = r.U32();
  if (!r.ok()) return truncated();
  if (num_slots != g.machine_slots.size()) return fail("machine count does not match the graph");
  std::vector<MachineState> machines(num_slots);
  for (uint32_t slot = 0; slot < num_slots; ++slot) {
    const MachineSlotDef& slot_def = g.machine_slots[slot];
    const MachineDef& machine = g.machines[slot_def.machine];
    MachineState& m = machines[slot];
    const std::string where = "machine slot " + std::to_string(slot) + ": ";
    m.count = r.I32();
    m.last_tick = r.I64();
    if (!r.ok()) return truncated();
    if (m.count < 0 || m.count > kMaxActiveStates) return fail(where + "bad stack depth");
    if (slot_def.parent_slot < 0 && m.count == 0) return fail(where + "root machine is empty");
    if (m.last_tick < -1 || m.last_tick >= next_tick) return fail(where + "bad last tick");
    for (int i = 0; i < m.count; ++i) {
      ActiveState& a = m.stack[i];
      a.state = r.I16();
      a.transition = r.I16();
      a.elapsed = r.F64();
      a.phase = r.F64();
      a.fade_elapsed = r.F64();
      a.fade_duration = r.F64();
      a.fade_weight = r.F32();
      if (!r.ok()) return truncated();
      if (a.state < 0 || a.state >= static_cast<int>(machine.states.size())) {
        return fail(where + "unknown state " + std::to_string(a.state));
      }
      if (a.transition < -1 || a.transition >= static_cast<int>(machine.transitions.size())) {
        return fail(where + "unknown transition " + std::to_string(a.transition));
      }
      if (!FiniteTime(a.elapsed) || !FiniteTime(a.phase) || !FiniteTime(a.fade_elapsed) ||
          !FiniteTime(a.fade_duration) || a.fade_elapsed < 0.0 || a.fade_duration < 0.0 ||
          !(a.fade_weight >= 0.0f && a.fade_weight <= 1.0f)) {
        return fail(where + "time or fade out of range");
      }
      if (a.transition < 0 && a.fade_weight < 1.0f) {
        return fail(where + "a state entered without a transition cannot be fading in");
      }
    }
  }
  // IK target slots (values SetTarget could produce) and chain warm starts (unit quaternions).
  const uint32_t num_targets = r.U32();
  if (!r.ok()) return truncated();
  if (num_targets != g.target_slots.size()) return fail("IK target count does not match the graph");
  std::vector<TargetSlot> target_slots(num_targets);
  for (uint32_t i = 0; i < num_targets; ++i) {
    TargetSlot& t = target_slots[i];
    t.set = static_cast<uint8_t>(r.U(1));
    t.target.x = r.F32();
    t.target.y = r.F32();
    t.target.z = r.F32();
    t.weight = r.F32();
    if (!r.ok()) return truncated();
    const std::string where = "IK target '" + g.target_slots[i] + "': ";
    if (t.set > 1) return fail(where + "bad set flag");
    for (int c = 0; c < 3; ++c) {
      if (!std::isfinite(t.target[c]) || std::fabs(t.target[c]) > 1e5f)
        return fail(where + "target out of range");
    }
    if (!(t.weight >= 0.0f && t.weight <= 1.0f)) return fail(where + "weight out of [0, 1]");
    if (t.set == 0 && (t.weight != 0.0f || t.target != glm::vec3(0.0f)))
      return fail(where + "values of a slot that is not set");
  }
  const uint32_t num_warm = r.U32();
  if (!r.ok()) return truncated();
  if (num_warm != static_cast<uint32_t>(g.ik_warm_quats))
    return fail("IK warm-start count does not match the graph");
  std::vector<glm::quat> warm(num_warm);
  for (uint32_t i = 0; i < num_warm; ++i) {
    glm::quat& q = warm[i];
    q.w = r.F32();
    q.x = r.F32();
    q.y = r.F32();
    q.z = r.F32();
    if (!r.ok()) return truncated();
    const float len2 = glm::dot(q, q);
    if (!std::isfinite(len2) || std::fabs(len2 - 1.0f) > 1e-3f)
      return fail("IK warm start " + std::to_string(i) + " is not a unit quaternion");
  }
  std::vector<JointOverride> overrides = overrides_;
  std::vector<uint8_t> override_set = override_set_;
  std::vector<InertialState> inertial = inertial_;
  std::string why;
  if (!ReadInertState(r, g, inertial_index_, next_tick, &overrides, &override_set, &inertial,
                      &why)) {
    return fail(why);
  }
  // Version 3 has no root motion: the placement starts at the origin, no velocity to keep.
  anim::RootPlacement placement;
  for (InertialState& st : inertial) st.root_velocity = st.root_offset = anim::RootDelta{};
  if (version >= 4 && !ReadRootMotion(r, &placement, &inertial, &why)) return fail(why);
  if (!r.at_end()) return fail("trailing bytes at " + std::to_string(r.offset()));
  // Every nested machine that an active state plays must have a state of its own.
  for (uint32_t slot = 0; slot < num_slots; ++slot) {
    const MachineState& m = machines[slot];
    for (int i = 0; i < m.count; ++i) {
      const int child = g.machine_slots[slot].child_slot[m.stack[i].state];
      if (child >= 0 && machines[child].count == 0) {
        return fail("machine slot " + std::to_string(child) + " is played but empty");
      }
    }
  }
  next_tick_ = next_tick;
  values_ = std::move(values);
  targets_ = std::move(targets);
  pending_triggers_ = pending;
  trigger_age_ = std::move(ages);
  machines_ = std::move(machines);
  target_slots_ = std::move(target_slots);
  ik_warm_ = std::move(warm);
  overrides_ = std::move(overrides);
  override_set_ = std::move(override_set);
  inertial_ = std::move(inertial);
  placement_ = placement;
  return true;
}

}  // namespace posecast::graph
