// CPU reference skinning, mesh-local: v' = sum_i w_i * M_i * v over every skin set (the
// palette's M_i are glTF's mesh-local joint matrices; the frame's model matrix takes the result
// to world). Morph targets are applied to the bind pose first. Linear blend skinning is the
// reference the GPU path matches; dual-quaternion skinning is the option that keeps volume at
// twisting joints (joint scale/shear is blended linearly before the blended rigid motion).
#pragma once

#include <span>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "client/skinning/skin_mesh.h"

namespace posecast::skinning {

enum class Method { kLinearBlend, kDualQuaternion };

// Per-joint data derived from a palette, sized once for a palette length (Resize allocates;
// Run never does).
struct SkinningScratch {
  std::vector<glm::mat3> normal_matrices;  // LBS: inverse-transpose of each upper 3x3
  std::vector<glm::quat> real;             // DQS: rotation part
  std::vector<glm::quat> dual;             // DQS: translation part
  std::vector<glm::mat3> stretch;          // DQS: A = R * S, this is S
  std::vector<glm::mat3> stretch_normal;   // DQS: inverse-transpose of S
  void Resize(int num_joints);
  int size() const { return static_cast<int>(normal_matrices.size()); }
};

// Inverse-transpose of m's upper 3x3; a singular 3x3 gets its cofactor matrix (same directions).
glm::mat3 NormalMatrix(const glm::mat4& m);

// Splits an affine 3x3 into rotation * stretch (polar decomposition). A mirrored 3x3 (negative
// determinant) gets a proper rotation and a stretch with the sign folded in; a singular one a
// rotation from Gram-Schmidt. rotation * stretch reproduces a within float rounding.
void PolarDecompose(const glm::mat3& a, glm::quat* rotation, glm::mat3* stretch);

struct SkinningJob {
  const SkinMesh* mesh = nullptr;
  std::span<const glm::mat4> palette;
  std::span<const float> morph_weights;  // empty (all zero) or mesh->num_targets long
  Method method = Method::kLinearBlend;
  SkinningScratch* scratch = nullptr;  // size() == palette.size()
  std::span<glm::vec3> positions;      // out: mesh->num_vertices()
  std::span<glm::vec3> normals;        // optional out: empty, or mesh->num_vertices()

  // Empty when the job can run, else what is wrong (a palette shorter than the mesh's joint
  // indices need, wrong output sizes, morph weight count, non-finite palette or weights).
  std::string Validate() const;
  bool Run() const;  // false (nothing written) when Validate fails
};

}  // namespace posecast::skinning
