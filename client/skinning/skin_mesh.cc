#include "client/skinning/skin_mesh.h"

#include <algorithm>
#include <cmath>

namespace posecast::skinning {
namespace {

bool Finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

}  // namespace

std::string SkinMesh::Finalize() {
  min_palette_size_ = 0;
  const size_t n = positions.size();
  if (!normals.empty() && normals.size() != n) return "normals: count differs from positions";
  if (num_sets < 0 || num_targets < 0) return "negative set or target count";
  const size_t skin_entries = n * static_cast<size_t>(num_sets);
  if (joints.size() != skin_entries || weights.size() != skin_entries) {
    return "joints/weights: expected " + std::to_string(skin_entries) + " entries (" +
           std::to_string(num_sets) + " sets)";
  }
  const size_t target_entries = n * static_cast<size_t>(num_targets);
  if (target_positions.size() != target_entries || target_normals.size() != target_entries) {
    return "morph targets: expected " + std::to_string(target_entries) + " entries";
  }
  if (indices.size() % 3 != 0) return "indices: not a whole number of triangles";
  for (uint32_t i : indices) {
    if (i >= n) return "indices: vertex " + std::to_string(i) + " out of range";
  }
  for (const glm::vec3& p : positions) {
    if (!Finite(p)) return "positions: not finite";
  }
  for (const glm::vec3& p : normals) {
    if (!Finite(p)) return "normals: not finite";
  }
  for (size_t i = 0; i < target_entries; ++i) {
    if (!Finite(target_positions[i]) || !Finite(target_normals[i])) return "morph targets: not finite";
  }
  uint32_t max_joint = 0;
  bool any = false;
  for (size_t i = 0; i < skin_entries; ++i) {
    for (int k = 0; k < 4; ++k) {
      if (!std::isfinite(weights[i][k]) || weights[i][k] < 0.0f) return "weights: negative or not finite";
      max_joint = std::max(max_joint, joints[i][k]);
      any = true;
    }
  }
  if (any && max_joint >= (1u << 24)) return "joints: index " + std::to_string(max_joint) + " too large";
  min_palette_size_ = any ? static_cast<int>(max_joint) + 1 : 0;
  return {};
}

}  // namespace posecast::skinning
