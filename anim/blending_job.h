// Blends several local poses into one. The blending rule (documented in blending_job.cc):
// - weights per slot are layer.weight * joint_weights[slot] (joint_weights empty means 1);
// - slots whose total weight is ~0 take the rest pose;
// - exactly two contributing inputs: exact slerp (short way) and lerp by the normalised weight;
// - more: normalised weighted quaternion sum, every input first aligned to the hemisphere of the
//   highest-weight input (ties broken by input order), which makes the result independent of
//   input order for distinct weights; translations and scales are weighted averages;
// - then additive layers are applied in order on top (see ComputeAdditiveDelta).
#pragma once

#include <span>

#include "anim/transform.h"

namespace posecast::anim {

struct BlendLayer {
  std::span<const Transform> pose;           // one Transform per slot
  float weight = 0.0f;                       // >= 0
  std::span<const float> joint_weights;      // per slot in [0,1], or empty for all ones
  std::span<const float> morph_weights;      // per morph target, or empty when not blended
};

// Contract: every pose and non-empty joint_weights has output.size() entries; rest_pose too;
// weights finite and >= 0; morph spans are empty or morph_output.size().
struct BlendingJob {
  std::span<const BlendLayer> layers;
  std::span<const BlendLayer> additive_layers;  // poses are deltas from ComputeAdditiveDelta
  std::span<const Transform> rest_pose;
  std::span<Transform> output;
  std::span<float> morph_output;  // optional

  bool Validate() const;
  bool Run() const;
};

// delta such that applying it at weight 1 on `reference` gives `pose`:
// translation pose.t - ref.t, rotation conj(ref.r) * pose.r, scale pose.s / ref.s (component-wise,
// ref.s == 0 gives 1). Applied at weight w: t += w*d.t, r = r * slerp(identity, d.r, w),
// s *= mix(1, d.s, w).
void ComputeAdditiveDelta(std::span<const Transform> pose, std::span<const Transform> reference,
                          std::span<Transform> delta);

}  // namespace posecast::anim
