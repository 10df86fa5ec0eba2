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
  w.I32(v.i);
}

Value ReadValue(Reader& r) {
  Value v;
  v.x = r.F32();
  v.y = r.F32();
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
      return in_range(v.x) && in_range(v.y);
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
  if (version != kSnapshotVersion) {
    return fail("version " + std::to_string(version) + " is not supported (expected " +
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
  return true;
}

}  // namespace posecast::graph
