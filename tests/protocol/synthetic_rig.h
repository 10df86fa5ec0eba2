// A synthetic skinned rig and motion for codec tests: a humanoid-like tree (spine, arms with
// hands, legs) with vertices scattered around each joint, animated by smooth sinusoids. Poses
// are computed here with plain FK so the codec tests depend on nothing but protocol/.
#pragma once

#include <cmath>
#include <cstdint>
#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>
#include <vector>

#include "protocol/rig_codec.h"

namespace posecast::protocol::testing {

struct SyntheticRig {
  std::vector<int16_t> parents;    // slot parents (slots == joints here)
  std::vector<glm::vec3> offsets;  // rest local translation
  std::vector<glm::mat4> inverse_binds;
  std::vector<glm::vec3> positions;  // mesh-space bind positions
  std::vector<glm::u16vec4> vertex_joints;
  std::vector<glm::vec4> vertex_weights;
  float size_h = 0.0f;
  RigCodec codec;

  int num_joints() const { return static_cast<int>(parents.size()); }

  // Local rotation of joint j at time t (seconds): a few rad/s on limbs, subtle elsewhere.
  glm::quat LocalRotation(int j, double t) const {
    const double f = 1.0 + 0.13 * j;
    const double amp = j == 0 ? 0.2 : 0.6;
    const float a = static_cast<float>(amp * std::sin(6.283185307179586 * f * t * 0.8 + j));
    const float b = static_cast<float>(0.3 * amp * std::sin(6.283185307179586 * 2.1 * t + 0.5 * j));
    return glm::angleAxis(a, glm::normalize(glm::vec3(1.0f, 0.2f * j, 0.1f))) *
           glm::angleAxis(b, glm::vec3(0.0f, 0.0f, 1.0f));
  }

  // Mesh-space joint matrices (X_j) at time t; the root also translates.
  void Pose(double t, std::vector<glm::mat4>& joints) const {
    joints.resize(parents.size());
    for (size_t j = 0; j < parents.size(); ++j) {
      glm::mat4 local = glm::mat4_cast(LocalRotation(static_cast<int>(j), t));
      glm::vec3 offset = offsets[j];
      if (j == 0) offset += glm::vec3(0.05f * std::sin(7.0 * t), 0.03f * std::sin(3.0 * t), 0.0f);
      local[3] = glm::vec4(offset, 1.0f);
      joints[j] = parents[j] >= 0 ? joints[parents[j]] * local : local;
    }
  }

  void Palette(double t, std::vector<glm::mat4>& palette) const {
    std::vector<glm::mat4> joints;
    Pose(t, joints);
    palette.resize(joints.size());
    for (size_t j = 0; j < joints.size(); ++j) palette[j] = joints[j] * inverse_binds[j];
  }

  // Linear-blend skinned vertices for a palette.
  void Skin(const std::vector<glm::mat4>& palette, std::vector<glm::vec3>& out) const {
    out.resize(positions.size());
    for (size_t v = 0; v < positions.size(); ++v) {
      glm::vec4 sum(0.0f);
      for (int k = 0; k < 4; ++k) {
        sum += vertex_weights[v][k] * (palette[vertex_joints[v][k]] * glm::vec4(positions[v], 1));
      }
      out[v] = glm::vec3(sum);
    }
  }
};

// Builds the rig: 1 root, 4-joint spine + head, two 4-joint arms, two 4-joint legs (22 joints),
// height about 1.7 (metres); 12 vertices per joint, each weighted to the joint and its parent.
inline SyntheticRig MakeSyntheticRig() {
  SyntheticRig rig;
  auto add = [&](int parent, glm::vec3 offset) {
    rig.parents.push_back(static_cast<int16_t>(parent));
    rig.offsets.push_back(offset);
    return static_cast<int>(rig.parents.size()) - 1;
  };
  const int root = add(-1, {0.0f, 0.95f, 0.0f});
  int spine = root;
  for (int i = 0; i < 4; ++i) spine = add(spine, {0.0f, 0.12f, 0.0f});
  add(spine, {0.0f, 0.15f, 0.0f});  // head
  for (float side : {-1.0f, 1.0f}) {
    int arm = add(spine, {side * 0.18f, 0.0f, 0.0f});
    for (int i = 0; i < 3; ++i) arm = add(arm, {side * 0.26f, 0.0f, 0.0f});
    int leg = add(root, {side * 0.1f, -0.05f, 0.0f});
    for (int i = 0; i < 3; ++i) leg = add(leg, {0.0f, -0.28f, 0.0f});
  }
  const int n = rig.num_joints();
  std::vector<glm::mat4> bind(n);
  for (int j = 0; j < n; ++j) {
    glm::mat4 local(1.0f);
    local[3] = glm::vec4(rig.offsets[j], 1.0f);
    bind[j] = rig.parents[j] >= 0 ? bind[rig.parents[j]] * local : local;
    rig.inverse_binds.push_back(glm::inverse(bind[j]));
  }
  glm::vec3 lo(1e9f), hi(-1e9f);
  for (int j = 0; j < n; ++j) {
    for (int k = 0; k < 12; ++k) {
      const float a = 0.5236f * k;
      const glm::vec3 p = glm::vec3(bind[j][3]) +
                          glm::vec3(0.06f * std::cos(a), 0.04f * (k % 3), 0.06f * std::sin(a));
      rig.positions.push_back(p);
      const int parent = rig.parents[j] >= 0 ? rig.parents[j] : j;
      rig.vertex_joints.push_back(glm::u16vec4(j, parent, 0, 0));
      rig.vertex_weights.push_back(glm::vec4(0.7f, 0.3f, 0.0f, 0.0f));
      lo = glm::min(lo, p);
      hi = glm::max(hi, p);
    }
  }
  rig.size_h = glm::length(hi - lo);
  std::vector<int16_t> joint_slots(n);
  for (int j = 0; j < n; ++j) joint_slots[j] = static_cast<int16_t>(j);
  RigSource src;
  src.slot_parents = rig.parents;
  src.joint_slots = joint_slots;
  src.inverse_binds = rig.inverse_binds;
  src.positions = rig.positions;
  src.vertex_joints = rig.vertex_joints;
  src.vertex_weights = rig.vertex_weights;
  src.tolerance = ToleranceForSize(rig.size_h, glm::mat4(1.0f));
  BuildRigCodec(src, rig.codec);
  return rig;
}

}  // namespace posecast::protocol::testing
