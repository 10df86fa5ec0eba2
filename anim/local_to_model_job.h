// Forward kinematics: local transforms to model-space matrices in one parents-first pass.
#pragma once

#include <span>

#include "anim/skeleton.h"

namespace posecast::anim {

// Validate fails when: skeleton is null; input.size() or output.size() differs from
// skeleton->num_slots(). Precondition (checked once at load): skeleton->Validate() passed.
// output[i] = root * ... * ToMatrix(input[parent]) * ToMatrix(input[i]). "Model space" is the
// scene root unless `root` is set. Run does not allocate; the job owns no buffer.
struct LocalToModelJob {
  const Skeleton* skeleton = nullptr;
  std::span<const Transform> input;
  std::span<glm::mat4> output;
  glm::mat4 root{1.0f};

  bool Validate() const;
  bool Run() const;
};

}  // namespace posecast::anim
