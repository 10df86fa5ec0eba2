#include "anim/local_to_model_job.h"

#include "anim/affine.h"

namespace posecast::anim {

bool LocalToModelJob::Validate() const {
  if (skeleton == nullptr) return false;
  const size_t slots = static_cast<size_t>(skeleton->num_slots());
  bool valid = input.size() == slots;
  valid &= output.size() == slots;
  return valid;
}

bool LocalToModelJob::Run() const {
  if (!Validate()) return false;
  const int16_t* parents = skeleton->parents.data();
  const size_t slots = output.size();
  // Parents-first order (Skeleton::Validate) means every parent's matrix is already final.
  for (size_t i = 0; i < slots; ++i) {
    const int parent = parents[i];
    const glm::mat4& parent_model =
        parent == kNoParent ? root : output[static_cast<size_t>(parent)];
    output[i] = MultiplyByTrs(parent_model, input[i]);
  }
  return true;
}

}  // namespace posecast::anim
