#include "protocol/palette_codec.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

#include "protocol/compact_coding.h"
#include "protocol/model_codec.h"

namespace posecast::protocol {

namespace {

using compact::Predict;
using compact::PredictionAges;
using compact::ReadFloatBits;
using compact::SameBits;
using compact::WriteFloatBits;

constexpr uint8_t kFlagCompact = 0x01;
constexpr uint8_t kFlagPiece = 0x02;
constexpr int kBaselineShift = 2;
constexpr uint8_t kFlagReserved = 0xF0;
constexpr uint32_t kMaxPayloadBytes = 1u << 20;
constexpr uint32_t kMaxAge = 65535;
constexpr int kPayloadLengthReserve = 3;  // varint bytes reserved for payloads < 2^21

size_t VarintSize(uint32_t v) {
  return v < (1u << 7) ? 1 : v < (1u << 14) ? 2 : v < (1u << 21) ? 3 : v < (1u << 28) ? 4 : 5;
}

size_t PutVarint(uint8_t* out, uint32_t v) {
  size_t n = 0;
  while (v >= 0x80u) {
    out[n++] = static_cast<uint8_t>(v | 0x80u);
    v >>= 7;
  }
  out[n++] = static_cast<uint8_t>(v);
  return n;
}

void ToAffine(const glm::mat4& m, float out[12]) {
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 3; ++r) out[c * 3 + r] = m[c][r];
  }
}

glm::mat4 FromAffine(const float in[12]) {
  glm::mat4 m(1.0f);
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 3; ++r) m[c][r] = in[c * 3 + r];
  }
  return m;
}

struct JointPrediction {
  bool rotation_valid = false;  // prediction's dropped index
  uint8_t rotation_index = 0;
  int64_t rotation[3] = {0, 0, 0};
  int64_t translation[3] = {0, 0, 0};
  int64_t scale[3] = {0, 0, 0};
};

JointPrediction PredictJoint(const RigCodec& rig, int j, const Baselines& base,
                             const PredictionAges& ages) {
  JointPrediction p;
  const QuantizedJoint& a = base.a != nullptr ? base.a->joints[j] : rig.bind_reference[j];
  const QuantizedJoint* b = base.a != nullptr && base.b != nullptr ? &base.b->joints[j] : nullptr;
  p.rotation_index = a.rotation_index;
  const bool b_rotation = b != nullptr && b->rotation_index == a.rotation_index;
  for (int k = 0; k < 3; ++k) {
    p.rotation[k] = Predict(a.rotation[k], b_rotation ? &b->rotation[k] : nullptr, ages);
    p.translation[k] = Predict(a.translation[k], b ? &b->translation[k] : nullptr, ages);
    p.scale[k] = Predict(a.scale[k], b ? &b->scale[k] : nullptr, ages);
  }
  return p;
}

// Only the scale part of PredictJoint (the block's scale-present bit needs nothing else).
bool ScaleDiffers(const RigCodec& rig, int j, const QuantizedJoint& q, const Baselines& base,
                  const PredictionAges& ages) {
  const QuantizedJoint& a = base.a != nullptr ? base.a->joints[j] : rig.bind_reference[j];
  const QuantizedJoint* b = base.a != nullptr && base.b != nullptr ? &base.b->joints[j] : nullptr;
  for (int k = 0; k < 3; ++k) {
    if (q.scale[k] != Predict(a.scale[k], b ? &b->scale[k] : nullptr, ages)) return true;
  }
  return false;
}

bool Residuals(const int32_t value[3], const int64_t pred[3], int64_t out[3]) {
  for (int k = 0; k < 3; ++k) {
    out[k] = static_cast<int64_t>(value[k]) - pred[k];
    if (out[k] < INT32_MIN || out[k] > INT32_MAX) return false;
  }
  return true;
}

int GroupWidth(const int64_t r[3], uint32_t z[3]) {
  uint32_t any = 0;
  for (int k = 0; k < 3; ++k) {
    z[k] = ZigZag(static_cast<int32_t>(r[k]));
    any |= z[k];
  }
  return std::bit_width(any);
}

// Three zig-zag values of `width` bits each, after their width has been written.
bool WriteValues(BitWriter& w, const uint32_t z[3], int width) {
  for (int k = 0; k < 3; ++k) {
    if (!w.Bits(z[k], width)) return false;
  }
  return true;
}

bool ReadValues(BitReader& r, uint32_t width, int64_t out[3]) {
  uint32_t any = 0;
  for (int k = 0; k < 3; ++k) {
    uint32_t z = 0;
    if (!r.Bits(z, static_cast<int>(width))) return false;
    any |= z;
    out[k] = UnZigZag(z);
  }
  // The width must be the smallest that holds the values (one encoding per value).
  if (static_cast<uint32_t>(std::bit_width(any)) != width) return r.Fail(WireError::kOutOfRange);
  return true;
}

// Translation / scale group: 1 bit nonzero; then gamma(width) and three values.
bool WriteGroup(BitWriter& w, const int64_t r[3]) {
  uint32_t z[3];
  const int width = GroupWidth(r, z);
  if (width == 0) return w.Bits(0, 1);
  return w.Bits(1, 1) && w.Gamma(static_cast<uint32_t>(width)) && WriteValues(w, z, width);
}

bool ReadGroup(BitReader& r, int64_t out[3]) {
  uint32_t nonzero = 0;
  if (!r.Bits(nonzero, 1)) return false;
  if (nonzero == 0) {
    out[0] = out[1] = out[2] = 0;
    return true;
  }
  uint32_t width = 0;
  if (!r.Gamma(width, 5)) return false;
  if (width > 32) return r.Fail(WireError::kOutOfRange);
  return ReadValues(r, width, out);
}

// Rotation group: gamma(code). code 1: zero residual; code 2 + k (k 0..31): three values in
// Exp-Golomb order k; code 34: escape for a new dropped-component index (2 bits), followed by
// the group's own code (PROTOCOL.md §7.4).
constexpr uint32_t kRotationEscape = 34;

bool Apply(const int64_t pred[3], const int64_t res[3], int32_t limit, int32_t out[3]) {
  for (int k = 0; k < 3; ++k) {
    const int64_t v = pred[k] + res[k];
    if (v < -limit || v > limit) return false;
    out[k] = static_cast<int32_t>(v);
  }
  return true;
}

// Writes header fields before the payload; returns bytes or 0 when `out` is too small.
size_t WriteHeader(std::span<uint8_t> out, uint32_t entity_id, uint8_t flags, JointRange range,
                   bool piece, uint32_t age_a, uint32_t gap_b, int baseline_count) {
  uint8_t tmp[5 + 1 + 4 + 3 + 3];
  size_t n = PutVarint(tmp, entity_id);
  tmp[n++] = flags;
  if (piece) {
    tmp[n++] = static_cast<uint8_t>(range.first);
    tmp[n++] = static_cast<uint8_t>(range.first >> 8);
    tmp[n++] = static_cast<uint8_t>(range.count);
    tmp[n++] = static_cast<uint8_t>(range.count >> 8);
  }
  if (baseline_count >= 1) n += PutVarint(tmp + n, age_a);
  if (baseline_count >= 2) n += PutVarint(tmp + n, gap_b);
  if (n > out.size()) return 0;
  std::memcpy(out.data(), tmp, n);
  return n;
}

// Moves a payload written at header + kPayloadLengthReserve down behind its real length varint.
bool FinishBlock(std::span<uint8_t> out, size_t header, size_t payload, size_t& written) {
  if (payload >= (1u << 21)) return false;
  const size_t len_bytes = VarintSize(static_cast<uint32_t>(payload));
  std::memmove(out.data() + header + len_bytes, out.data() + header + kPayloadLengthReserve,
               payload);
  PutVarint(out.data() + header, static_cast<uint32_t>(payload));
  written = header + len_bytes + payload;
  return true;
}

bool ResolveRange(const RigCodec& rig, JointRange in, JointRange& out, bool& piece) {
  const int n = rig.num_joints();
  if (in.count == 0) {
    if (in.first != 0) return false;
    out = {0, static_cast<uint16_t>(n)};
    piece = false;
    return true;
  }
  if (in.first + in.count > n) return false;
  out = in;
  piece = !(in.first == 0 && in.count == n);
  return true;
}

}  // namespace

void QuantizedPose::Resize(const RigCodec& rig) {
  joints.assign(static_cast<size_t>(rig.num_joints()), QuantizedJoint{});
  morph_weights.assign(static_cast<size_t>(rig.num_morph_weights), 0.0f);
}

WireError WriteCompactBlock(const RigCodec& rig, uint32_t entity_id, const QuantizedPose& current,
                            Baselines base, JointRange range_in, std::span<uint8_t> out,
                            size_t& written) {
  JointRange range;
  bool piece = false;
  if (!ResolveRange(rig, range_in, range, piece)) return WireError::kRigMismatch;
  if (current.joints.size() != rig.parents.size()) return WireError::kRigMismatch;
  if (base.a == nullptr) base.b = nullptr;
  const int baseline_count = base.a == nullptr ? 0 : base.b == nullptr ? 1 : 2;
  uint32_t age_a = 0;
  uint32_t gap_b = 0;
  if (base.a != nullptr) {
    if (base.a->joints.size() != current.joints.size()) return WireError::kRigMismatch;
    age_a = current.tick - base.a->tick;
    if (age_a < 1 || age_a > kMaxAge) return WireError::kOutOfRange;
  }
  if (base.b != nullptr) {
    if (base.b->joints.size() != current.joints.size()) return WireError::kRigMismatch;
    gap_b = base.a->tick - base.b->tick;
    if (gap_b < 1 || gap_b > kMaxAge) return WireError::kOutOfRange;
  }
  const uint8_t flags = static_cast<uint8_t>(kFlagCompact | (piece ? kFlagPiece : 0) |
                                             (baseline_count << kBaselineShift));
  const size_t header =
      WriteHeader(out, entity_id, flags, range, piece, age_a, gap_b, baseline_count);
  if (header == 0 || out.size() < header + kPayloadLengthReserve) return WireError::kBufferFull;
  BitWriter w(out.subspan(header + kPayloadLengthReserve));
  if (range.first == 0) {
    const bool have_a = base.a != nullptr;
    WriteModel(w, current.model, have_a ? base.a->model : nullptr,
               base.b != nullptr ? base.b->model : nullptr, PredictionAges(age_a, gap_b));
    for (size_t k = 0; k < current.morph_weights.size(); ++k) {
      const bool changed = !have_a || !SameBits(current.morph_weights[k], base.a->morph_weights[k]);
      if (have_a) w.Bits(changed ? 1 : 0, 1);
      if (changed) WriteFloatBits(w, current.morph_weights[k]);
    }
  }
  // One bit per block: does any joint's scale differ from its prediction?
  const PredictionAges ages(age_a, gap_b);
  bool scale_present = false;
  for (int i = range.first; i < range.first + range.count && !scale_present; ++i) {
    const int j = rig.order[i];
    scale_present = ScaleDiffers(rig, j, current.joints[j], base, ages);
  }
  w.Bits(scale_present ? 1 : 0, 1);
  for (int i = range.first; i < range.first + range.count; ++i) {
    const int j = rig.order[i];
    const QuantizedJoint& q = current.joints[j];
    const JointPrediction pred = PredictJoint(rig, j, base, ages);
    const bool same_index = q.rotation_index == pred.rotation_index;
    static constexpr int64_t kZero[3] = {0, 0, 0};
    int64_t rot[3], trans[3], scale[3];
    if (!Residuals(q.rotation, same_index ? pred.rotation : kZero, rot) ||
        !Residuals(q.translation, pred.translation, trans) ||
        !Residuals(q.scale, pred.scale, scale)) {
      return WireError::kNotRepresentable;
    }
    const bool unchanged = same_index && rot[0] == 0 && rot[1] == 0 && rot[2] == 0 &&
                           trans[0] == 0 && trans[1] == 0 && trans[2] == 0 && scale[0] == 0 &&
                           scale[1] == 0 && scale[2] == 0;
    if (!w.Bits(unchanged ? 0 : 1, 1)) break;
    if (unchanged) continue;
    uint32_t z[3];
    GroupWidth(rot, z);
    if (!same_index) {
      w.Gamma(kRotationEscape);
      w.Bits(q.rotation_index, 2);
    }
    compact::WriteOrderGroup(w, z);
    WriteGroup(w, trans);
    if (scale_present) WriteGroup(w, scale);
  }
  if (w.error() != WireError::kNone) return w.error();
  if (!FinishBlock(out, header, w.Finish(), written)) return WireError::kBufferFull;
  return WireError::kNone;
}

int RawJointsPerBlock(const RigCodec& rig, size_t max_block_bytes, bool with_model) {
  // Worst-case header: 5 (id) + 1 (flags) + 4 (range) + 3 (payload length).
  const size_t fixed = 13 + (with_model ? 48 + 4 * static_cast<size_t>(rig.num_morph_weights) : 0);
  if (max_block_bytes <= fixed) return 0;
  return static_cast<int>(std::min<size_t>((max_block_bytes - fixed) / 48, rig.parents.size()));
}

WireError WriteRawBlock(const RigCodec& rig, uint32_t entity_id, const PoseInput& in,
                        JointRange range_in, std::span<uint8_t> out, size_t& written) {
  JointRange range;
  bool piece = false;
  if (!ResolveRange(rig, range_in, range, piece)) return WireError::kRigMismatch;
  if (in.palette.size() != rig.parents.size() ||
      in.morph_weights.size() != static_cast<size_t>(rig.num_morph_weights)) {
    return WireError::kRigMismatch;
  }
  const uint8_t flags = piece ? kFlagPiece : 0;
  const size_t header = WriteHeader(out, entity_id, flags, range, piece, 0, 0, 0);
  if (header == 0 || out.size() < header + kPayloadLengthReserve) return WireError::kBufferFull;
  ByteWriter w(out.subspan(header + kPayloadLengthReserve));
  float m[12];
  if (range.first == 0) {
    ToAffine(in.model, m);
    for (float& f : m) w.Float(f);
    for (float f : in.morph_weights) w.Float(f);
  }
  for (int j = range.first; j < range.first + range.count; ++j) {
    ToAffine(in.palette[j], m);
    for (float& f : m) w.Float(f);
  }
  if (w.error() == WireError::kNotFinite) return WireError::kNotRepresentable;
  if (w.error() != WireError::kNone) return w.error();
  if (!FinishBlock(out, header, w.size(), written)) return WireError::kBufferFull;
  return WireError::kNone;
}

bool ReadBlockHeader(ByteReader& r, BlockHeader& h) {
  BlockHeader t;
  uint8_t flags = 0;
  if (!r.Varint(t.entity_id, 0xFFFFFFFFu) || !r.Uint<uint8_t>(flags, 0, 0xFF)) return false;
  if ((flags & kFlagReserved) != 0) return r.Fail(WireError::kOutOfRange);
  t.encoding = (flags & kFlagCompact) != 0 ? Encoding::kCompact : Encoding::kRaw;
  t.piece = (flags & kFlagPiece) != 0;
  t.baseline_count = static_cast<uint8_t>((flags >> kBaselineShift) & 3);
  if (t.baseline_count == 3) return r.Fail(WireError::kOutOfRange);
  if (t.encoding == Encoding::kRaw && t.baseline_count != 0) {
    return r.Fail(WireError::kOutOfRange);
  }
  if (t.piece) {
    if (!r.Uint<uint16_t>(t.range.first, 0, kMaxJoints - 1) ||
        !r.Uint<uint16_t>(t.range.count, 1, kMaxJoints)) {
      return false;
    }
  }
  if (t.baseline_count >= 1 && !r.Varint(t.age_a, kMaxAge)) return false;
  if (t.baseline_count >= 2 && !r.Varint(t.gap_b, kMaxAge)) return false;
  if ((t.baseline_count >= 1 && t.age_a == 0) || (t.baseline_count >= 2 && t.gap_b == 0)) {
    return r.Fail(WireError::kOutOfRange);
  }
  uint32_t length = 0;
  if (!r.Varint(length, kMaxPayloadBytes) || !r.View(t.payload, length)) return false;
  h = t;
  return true;
}

namespace {

// The block's joint range resolved against the rig; false when it does not fit.
bool BlockRange(const RigCodec& rig, const BlockHeader& h, JointRange& range) {
  const int n = rig.num_joints();
  if (!h.piece) {
    range = {0, static_cast<uint16_t>(n)};
    return true;
  }
  if (h.range.first + h.range.count > n || (h.range.first == 0 && h.range.count == n)) {
    return false;
  }
  range = h.range;
  return true;
}

}  // namespace

WireError DecodeCompactBlock(const RigCodec& rig, const BlockHeader& h, uint32_t frame_tick,
                             Baselines base, QuantizedPose& out) {
  JointRange range;
  if (h.encoding != Encoding::kCompact || !BlockRange(rig, h, range)) {
    return WireError::kRigMismatch;
  }
  const size_t n = rig.parents.size();
  if (out.joints.size() != n ||
      out.morph_weights.size() != static_cast<size_t>(rig.num_morph_weights)) {
    return WireError::kRigMismatch;
  }
  if (h.baseline_count >= 1) {
    if (base.a == nullptr || base.a->tick != frame_tick - h.age_a || base.a->joints.size() != n) {
      return WireError::kMissingBaseline;
    }
  } else {
    base.a = nullptr;
  }
  if (h.baseline_count >= 2) {
    if (base.b == nullptr || base.b->tick != frame_tick - h.age_a - h.gap_b ||
        base.b->joints.size() != n) {
      return WireError::kMissingBaseline;
    }
  } else {
    base.b = nullptr;
  }
  BitReader r(h.payload);
  if (range.first == 0) {
    if (!ReadModel(r, base.a != nullptr ? base.a->model : nullptr,
                   base.b != nullptr ? base.b->model : nullptr, PredictionAges(h.age_a, h.gap_b),
                   out.model)) {
      return r.error();
    }
    for (size_t k = 0; k < out.morph_weights.size(); ++k) {
      uint32_t c = 1;
      if (base.a != nullptr && !r.Bits(c, 1)) return r.error();
      if (c != 0) {
        if (!ReadFloatBits(r, out.morph_weights[k])) return r.error();
      } else {
        out.morph_weights[k] = base.a->morph_weights[k];
      }
    }
  }
  uint32_t scale_present = 0;
  if (!r.Bits(scale_present, 1)) return r.error();
  const PredictionAges ages(h.age_a, h.gap_b);
  for (int i = range.first; i < range.first + range.count; ++i) {
    const int j = rig.order[i];
    const JointPrediction pred = PredictJoint(rig, j, base, ages);
    QuantizedJoint& q = out.joints[j];
    uint32_t changed = 0;
    if (!r.Bits(changed, 1)) return r.error();
    int64_t rot[3] = {0, 0, 0}, trans[3] = {0, 0, 0}, scale[3] = {0, 0, 0};
    bool same_index = true;
    q.rotation_index = pred.rotation_index;
    if (changed != 0) {
      uint32_t code = 0;
      if (!r.Gamma(code, 5)) return r.error();
      if (code == kRotationEscape) {
        uint32_t index = 0;
        if (!r.Bits(index, 2)) return r.error();
        // A new index equal to the prediction's must have been coded without the escape.
        if (index == pred.rotation_index) return WireError::kOutOfRange;
        q.rotation_index = static_cast<uint8_t>(index);
        same_index = false;
        if (!r.Gamma(code, 5)) return r.error();
      }
      if (code > 33) return WireError::kOutOfRange;
      if (!compact::ReadOrderValues(r, code, rot)) return r.error();
      if (!ReadGroup(r, trans)) return r.error();
      if (scale_present != 0 && !ReadGroup(r, scale)) return r.error();
      if (same_index && rot[0] == 0 && rot[1] == 0 && rot[2] == 0 && trans[0] == 0 &&
          trans[1] == 0 && trans[2] == 0 && scale[0] == 0 && scale[1] == 0 && scale[2] == 0) {
        return WireError::kOutOfRange;  // an unchanged joint has exactly one encoding
      }
    }
    static constexpr int64_t kZero[3] = {0, 0, 0};
    if (!Apply(same_index ? pred.rotation : kZero, rot, kMaxRotationInt, q.rotation) ||
        !Apply(pred.translation, trans, kMaxLinearInt, q.translation) ||
        !Apply(pred.scale, scale, kMaxLinearInt, q.scale)) {
      return WireError::kOutOfRange;
    }
  }
  if (!r.FinishExact()) return r.error();
  out.tick = frame_tick;
  return WireError::kNone;
}

WireError DecodeRawBlock(const RigCodec& rig, const BlockHeader& h, std::span<glm::mat4> palette,
                         glm::mat4& model, std::span<float> morph_weights) {
  JointRange range;
  if (h.encoding != Encoding::kRaw || !BlockRange(rig, h, range)) return WireError::kRigMismatch;
  if (palette.size() != rig.parents.size() ||
      morph_weights.size() != static_cast<size_t>(rig.num_morph_weights)) {
    return WireError::kRigMismatch;
  }
  const size_t expected = (range.first == 0 ? 48 + 4 * morph_weights.size() : 0) +
                          48 * static_cast<size_t>(range.count);
  if (h.payload.size() < expected) return WireError::kTruncated;
  if (h.payload.size() > expected) return WireError::kTrailingBytes;
  // Validate every float before writing anything.
  for (size_t off = 0; off < expected; off += 4) {
    uint32_t u;
    std::memcpy(&u, h.payload.data() + off, 4);
    if (!std::isfinite(std::bit_cast<float>(u))) return WireError::kNotFinite;
  }
  ByteReader r(h.payload);
  float m[12];
  if (range.first == 0) {
    for (float& f : m) r.Float(f);
    model = FromAffine(m);
    for (float& f : morph_weights) r.Float(f);
  }
  for (int j = range.first; j < range.first + range.count; ++j) {
    for (float& f : m) r.Float(f);
    palette[j] = FromAffine(m);
  }
  return r.error();
}

}  // namespace posecast::protocol
