// A skinned mesh as the skinning code sees it: mesh-local bind-pose vertices, every
// JOINTS_n/WEIGHTS_n set, and morph target deltas. GLM only; built once at load.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace posecast::skinning {

struct SkinMesh {
  std::vector<glm::vec3> positions;  // mesh-local, bind pose
  std::vector<glm::vec3> normals;    // empty, or one per vertex
  // Skin sets, vertex-major: entry v * num_sets + s is set s (JOINTS_s / WEIGHTS_s) of vertex v.
  int num_sets = 0;
  std::vector<std::array<uint32_t, 4>> joints;
  std::vector<glm::vec4> weights;
  // Morph targets, target-major: entry t * num_vertices() + v. A target without positions (or
  // normals) holds zeros there, so every target has num_vertices() entries in both arrays.
  int num_targets = 0;
  std::vector<glm::vec3> target_positions;
  std::vector<glm::vec3> target_normals;
  std::vector<uint32_t> indices;  // triangles

  int num_vertices() const { return static_cast<int>(positions.size()); }
  // 1 + the largest joint index any set refers to (0 without skin sets).
  int min_palette_size() const { return min_palette_size_; }

  // Checks array sizes, finite values, index ranges and joint indices; derives
  // min_palette_size(). Returns an empty string when consistent, else the first problem.
  std::string Finalize();

 private:
  int min_palette_size_ = 0;
};

}  // namespace posecast::skinning
