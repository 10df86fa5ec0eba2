#include "protocol/rig_codec.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/quaternion.hpp>

namespace posecast::protocol {

namespace {

float MaxColumnNorm(const glm::mat4& m) {
  return std::max(
      {glm::length(glm::vec3(m[0])), glm::length(glm::vec3(m[1])), glm::length(glm::vec3(m[2]))});
}

bool AllFinite(const glm::mat4& m) {
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) {
      if (!std::isfinite(m[c][r])) return false;
    }
  }
  return true;
}

bool Fail(std::string* error, const std::string& what) {
  if (error != nullptr) *error = what;
  return false;
}

}  // namespace

WireError RigCodec::Finalize() {
  const size_t n = parents.size();
  if (n == 0 || n > static_cast<size_t>(kMaxJoints)) return WireError::kInvalidRig;
  if (inverse_binds.size() != n || rotation_steps.size() != n || translation_steps.size() != n ||
      scale_steps.size() != n || order.size() != n || bind_reference.size() != n) {
    return WireError::kInvalidRig;
  }
  if (num_morph_weights < 0 || num_morph_weights > kMaxMorphWeights) return WireError::kInvalidRig;
  if (!lever_arms.empty() && lever_arms.size() != n) return WireError::kInvalidRig;
  // order must be a permutation in which every parent comes before its children.
  std::vector<int> position(n, -1);
  for (size_t i = 0; i < n; ++i) {
    const uint16_t j = order[i];
    if (j >= n || position[j] != -1) return WireError::kInvalidRig;
    position[j] = static_cast<int>(i);
  }
  for (size_t j = 0; j < n; ++j) {
    const int16_t p = parents[j];
    if (p < -1 || p >= static_cast<int>(n)) return WireError::kInvalidRig;
    if (p >= 0 && position[p] >= position[j]) return WireError::kInvalidRig;
    const float steps[3] = {rotation_steps[j], translation_steps[j], scale_steps[j]};
    for (float s : steps) {
      if (!std::isfinite(s) || !(s > 0.0f) || s > 1e6f) return WireError::kInvalidRig;
    }
    if (rotation_steps[j] > 0.5f) return WireError::kInvalidRig;
    if (!InRange(bind_reference[j])) return WireError::kInvalidRig;
  }
  binds.resize(n);
  for (size_t j = 0; j < n; ++j) {
    const glm::mat4& ib = inverse_binds[j];
    if (!AllFinite(ib) || ib[0][3] != 0.0f || ib[1][3] != 0.0f || ib[2][3] != 0.0f ||
        ib[3][3] != 1.0f) {
      return WireError::kInvalidRig;
    }
    const glm::dmat4 d(ib);
    const double det = glm::determinant(glm::dmat3(d));
    if (!std::isfinite(det) || std::fabs(det) < 1e-30) return WireError::kInvalidRig;
    binds[j] = glm::mat4(glm::inverse(d));
    binds[j][0][3] = binds[j][1][3] = binds[j][2][3] = 0.0f;
    binds[j][3][3] = 1.0f;
  }
  return WireError::kNone;
}

float ToleranceForSize(float size_h, const glm::mat4& mesh_world) {
  const float scale = std::max(MaxColumnNorm(mesh_world), 1e-30f);
  return 0.95f * 1e-4f * size_h / scale;
}

WireError BuildRigCodec(const RigSource& src, RigCodec& out, std::string* error) {
  out = RigCodec{};
  const size_t num_slots = src.slot_parents.size();
  const size_t n = src.joint_slots.size();
  auto invalid = [&](const std::string& what) {
    Fail(error, what);
    return WireError::kInvalidRig;
  };
  if (n == 0 || n > static_cast<size_t>(kMaxJoints)) return invalid("joint count out of range");
  if (src.inverse_binds.size() != n) return invalid("inverse bind count != joint count");
  if (src.vertex_joints.size() != src.positions.size() ||
      src.vertex_weights.size() != src.positions.size()) {
    return invalid("vertex attribute counts differ");
  }
  if (!std::isfinite(src.tolerance) || !(src.tolerance > 0.0f)) {
    return invalid("tolerance must be positive");
  }
  if (src.num_morph_weights < 0 || src.num_morph_weights > kMaxMorphWeights) {
    return invalid("morph weight count out of range");
  }
  for (size_t i = 0; i < num_slots; ++i) {
    if (src.slot_parents[i] >= static_cast<int>(i) || src.slot_parents[i] < -1) {
      return invalid("slot parents not parents-first at slot " + std::to_string(i));
    }
  }
  std::vector<int> joint_of_slot(num_slots, -1);
  for (size_t j = 0; j < n; ++j) {
    const int16_t s = src.joint_slots[j];
    if (s < 0 || static_cast<size_t>(s) >= num_slots) return invalid("joint slot out of range");
    if (joint_of_slot[s] != -1) return invalid("two joints share slot " + std::to_string(s));
    joint_of_slot[s] = static_cast<int>(j);
  }
  out.parents.assign(n, -1);
  std::vector<int> depth(n, 0);
  for (size_t j = 0; j < n; ++j) {
    int s = src.slot_parents[src.joint_slots[j]];
    while (s >= 0 && joint_of_slot[s] < 0) s = src.slot_parents[s];
    out.parents[j] = static_cast<int16_t>(s >= 0 ? joint_of_slot[s] : -1);
  }
  // Slots are parents-first, so a joint's depth follows from its parent's once slots are walked
  // in order.
  std::vector<int> slot_depth(num_slots, 0);
  for (size_t i = 0; i < num_slots; ++i) {
    const int p = src.slot_parents[i];
    slot_depth[i] = p >= 0 ? slot_depth[p] + 1 : 0;
  }
  out.order.resize(n);
  for (size_t j = 0; j < n; ++j) out.order[j] = static_cast<uint16_t>(j);
  std::stable_sort(out.order.begin(), out.order.end(), [&](uint16_t a, uint16_t b) {
    return slot_depth[src.joint_slots[a]] < slot_depth[src.joint_slots[b]];
  });
  out.inverse_binds.assign(src.inverse_binds.begin(), src.inverse_binds.end());
  out.num_morph_weights = src.num_morph_weights;
  out.tolerance = src.tolerance;
  // Provisional steps so Finalize can derive the binds; replaced below.
  out.rotation_steps.assign(n, 0.01f);
  out.translation_steps.assign(n, 0.01f);
  out.scale_steps.assign(n, 0.01f);
  out.bind_reference.assign(n, QuantizedJoint{});
  if (out.Finalize() != WireError::kNone) return invalid("inverse binds not invertible affine");

  // Lever arms: vertices in each influencing joint's bind-local space, and child joints.
  out.lever_arms.assign(n, 0.0f);
  for (size_t v = 0; v < src.positions.size(); ++v) {
    const glm::vec4 p(src.positions[v], 1.0f);
    for (int k = 0; k < 4; ++k) {
      if (!(src.vertex_weights[v][k] > 0.0f)) continue;
      const uint16_t j = src.vertex_joints[v][k];
      if (j >= n) return invalid("vertex " + std::to_string(v) + " names joint out of range");
      const float d = glm::length(glm::vec3(out.inverse_binds[j] * p));
      out.lever_arms[j] = std::max(out.lever_arms[j], d);
    }
  }
  for (size_t c = 0; c < n; ++c) {
    const int p = out.parents[c];
    if (p < 0) continue;
    const float d = glm::length(glm::vec3(out.inverse_binds[p] * out.binds[c][3]));
    out.lever_arms[p] = std::max(out.lever_arms[p], d);
  }
  // Steps (PROTOCOL.md §7.3): the tolerance is split 60% rotation, 30% translation, 10% scale.
  // Closed-loop quantisation keeps each joint's error its own, so no chain-depth factor.
  const float tol = src.tolerance;
  for (size_t j = 0; j < n; ++j) {
    const int p = out.parents[j];
    const float parent_scale = p >= 0 ? MaxColumnNorm(out.binds[p]) : 1.0f;
    const glm::mat4 relative = p >= 0 ? out.inverse_binds[p] * out.binds[j] : out.binds[j];
    const float own_scale = std::max(MaxColumnNorm(relative), 1e-6f);
    const float lever = std::max(out.lever_arms[j], 100.0f * tol);
    out.translation_steps[j] = 2.0f * 0.30f * tol / (std::sqrt(3.0f) * parent_scale);
    out.rotation_steps[j] = std::min(0.05f, 0.6f * tol / (3.0f * parent_scale * own_scale * lever));
    out.scale_steps[j] = 2.0f * 0.10f * tol / (std::sqrt(3.0f) * parent_scale * lever);
  }
  for (size_t j = 0; j < n; ++j) {
    const int p = out.parents[j];
    const glm::dmat4 relative = p >= 0 ? glm::dmat4(out.inverse_binds[p]) * glm::dmat4(out.binds[j])
                                       : glm::dmat4(out.binds[j]);
    if (!QuantizeJoint(out, static_cast<int>(j), relative, -1, out.bind_reference[j])) {
      return invalid("bind pose of joint " + std::to_string(j) + " not quantisable");
    }
  }
  if (out.Finalize() != WireError::kNone) return invalid("derived quantisation steps invalid");
  return WireError::kNone;
}

}  // namespace posecast::protocol

namespace posecast::protocol {

bool InRange(const QuantizedJoint& q) {
  if (q.rotation_index > 3) return false;
  for (int k = 0; k < 3; ++k) {
    if (q.rotation[k] < -kMaxRotationInt || q.rotation[k] > kMaxRotationInt) return false;
    if (q.translation[k] < -kMaxLinearInt || q.translation[k] > kMaxLinearInt) return false;
    if (q.scale[k] < -kMaxLinearInt || q.scale[k] > kMaxLinearInt) return false;
  }
  return true;
}

bool operator==(const QuantizedJoint& a, const QuantizedJoint& b) {
  if (a.rotation_index != b.rotation_index) return false;
  for (int k = 0; k < 3; ++k) {
    if (a.rotation[k] != b.rotation[k] || a.translation[k] != b.translation[k] ||
        a.scale[k] != b.scale[k]) {
      return false;
    }
  }
  return true;
}

namespace {

bool RoundToInt(double value, int32_t limit, int32_t& out) {
  if (!std::isfinite(value)) return false;
  const double r = std::nearbyint(value);
  if (r < -static_cast<double>(limit) || r > static_cast<double>(limit)) return false;
  out = static_cast<int32_t>(r);
  return true;
}

}  // namespace

bool QuantizeJoint(const RigCodec& rig, int j, const glm::dmat4& r, int preferred_index,
                   QuantizedJoint& out) {
  glm::dvec3 col[3] = {glm::dvec3(r[0]), glm::dvec3(r[1]), glm::dvec3(r[2])};
  double s[3] = {glm::length(col[0]), glm::length(col[1]), glm::length(col[2])};
  for (double v : s) {
    if (!std::isfinite(v) || !(v > 1e-12)) return false;
  }
  if (glm::determinant(glm::dmat3(col[0], col[1], col[2])) < 0.0) s[0] = -s[0];
  const glm::dmat3 rot(col[0] / s[0], col[1] / s[1], col[2] / s[2]);
  const glm::dquat q = glm::normalize(glm::quat_cast(rot));
  double c[4] = {q.x, q.y, q.z, q.w};
  int index = 0;
  for (int k = 1; k < 4; ++k) {
    if (std::fabs(c[k]) > std::fabs(c[index])) index = k;
  }
  if (preferred_index >= 0 && preferred_index < 4 && std::fabs(c[preferred_index]) >= 0.5) {
    index = preferred_index;
  }
  const double sign = c[index] < 0.0 ? -1.0 : 1.0;
  out.rotation_index = static_cast<uint8_t>(index);
  const double rot_step = rig.rotation_steps[j];
  for (int k = 0, m = 0; k < 4; ++k) {
    if (k == index) continue;
    if (!RoundToInt(sign * c[k] / rot_step, kMaxRotationInt, out.rotation[m++])) return false;
  }
  for (int k = 0; k < 3; ++k) {
    if (!RoundToInt(r[3][k] / rig.translation_steps[j], kMaxLinearInt, out.translation[k])) {
      return false;
    }
    if (!RoundToInt((s[k] - 1.0) / rig.scale_steps[j], kMaxLinearInt, out.scale[k])) return false;
  }
  return true;
}

glm::mat4 DequantizeJoint(const RigCodec& rig, int j, const QuantizedJoint& q) {
  const float rot_step = rig.rotation_steps[j];
  float c[4];
  float sum = 0.0f;
  for (int k = 0, m = 0; k < 4; ++k) {
    if (k == q.rotation_index) continue;
    c[k] = static_cast<float>(q.rotation[m++]) * rot_step;
    sum += c[k] * c[k];
  }
  c[q.rotation_index] = std::sqrt(std::max(0.0f, 1.0f - sum));
  const float norm = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2] + c[3] * c[3]);
  const glm::quat rotation(c[3] / norm, c[0] / norm, c[1] / norm, c[2] / norm);  // (w, x, y, z)
  const glm::mat3 rot = glm::mat3_cast(rotation);
  glm::mat4 m(1.0f);
  for (int k = 0; k < 3; ++k) {
    const float scale = 1.0f + static_cast<float>(q.scale[k]) * rig.scale_steps[j];
    m[k] = glm::vec4(rot[k] * scale, 0.0f);
    m[3][k] = static_cast<float>(q.translation[k]) * rig.translation_steps[j];
  }
  return m;
}

}  // namespace posecast::protocol
