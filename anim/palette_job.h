// Skinning palette: glTF's mesh-local joint matrices, M_j = inverse(world(meshNode)) *
// world(joint_j) * inverseBind_j, so a vertex's world position is world(meshNode) * sum_j w_j *
// M_j * v. Optionally the normal matrices transpose(inverse(mat3(M_j))).
#pragma once

#include <span>

#include "anim/skeleton.h"

namespace posecast::anim {

// Validate fails when: skeleton is null; models.size() != skeleton->num_slots();
// palette.size() != skeleton->num_joints(); normals is neither empty nor num_joints() long; the
// mesh slot's model matrix (when mesh_slot != kNoParent) is singular or not finite.
// world(meshNode) is models[mesh_slot], the identity when mesh_slot is kNoParent. A joint matrix
// with a singular 3x3 part gets its unscaled cofactor matrix as normal matrix (finite, same
// directions). Run does not allocate; the job owns no buffer.
struct PaletteJob {
  const Skeleton* skeleton = nullptr;
  std::span<const glm::mat4> models;
  std::span<glm::mat4> palette;
  std::span<glm::mat3> normals;  // optional

  bool Validate() const;
  bool Run() const;  // false (and nothing written) when Validate fails
};

}  // namespace posecast::anim
