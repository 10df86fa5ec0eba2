// Skinning palette: glTF's mesh-local joint matrices, M_j = inverse(world(meshNode)) *
// world(joint_j) * inverseBind_j, so a vertex's world position is world(meshNode) * sum_j w_j *
// M_j * v. Optionally the normal matrices transpose(inverse(mat3(M_j))).
#pragma once

#include <span>

#include "anim/skeleton.h"

namespace posecast::anim {

// Contract: skeleton non-null; models.size() == skeleton->num_slots();
// palette.size() == skeleton->num_joints(); normals empty or num_joints().
struct PaletteJob {
  const Skeleton* skeleton = nullptr;
  std::span<const glm::mat4> models;
  std::span<glm::mat4> palette;
  std::span<glm::mat3> normals;  // optional

  bool Validate() const;
  bool Run() const;
};

}  // namespace posecast::anim
