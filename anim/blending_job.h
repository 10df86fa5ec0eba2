// Blends several local poses into one. The blending rule (documented in blending_job.cc):
// - weights per slot are layer.weight * joint_weights[slot] (joint_weights empty means 1);
// - slots whose total weight is ~0 take the rest pose (kBlendWeightThreshold);
// - exactly two contributing inputs: slerp (short way) and lerp by the normalised weight;
// - more: normalised weighted quaternion sum, every input first aligned to the hemisphere of the
//   highest-weight input (ties broken by input order), which makes the result independent of
//   input order for distinct weights; translations and scales are weighted averages;
// - then additive layers are applied in order on top (see ComputeAdditiveDelta).
#pragma once

#include <span>

#include "anim/transform.h"

namespace posecast::anim {

struct BlendLayer {
  std::span<const Transform> pose;       // one Transform per slot
  float weight = 0.0f;                   // >= 0
  std::span<const float> joint_weights;  // per slot in [0,1], or empty for all ones
  std::span<const float> morph_weights;  // per morph target, or empty when not blended
};

// Most (non-additive) layers one job blends; per-slot scratch lives on the stack.
inline constexpr int kMaxBlendLayers = 32;
// A slot whose total layer weight is below this mixes in the rest pose with the missing weight,
// so it fades continuously to the rest pose as its weights go to 0. Same for morph weights.
inline constexpr float kBlendWeightThreshold = 1e-6f;

// Validate fails when:
// - layers.size() > kMaxBlendLayers;
// - rest_pose.size() != output.size();
// - a layer's or additive layer's pose.size() != output.size();
// - a weight is negative or not finite, or an additive layer's weight is above 1;
// - a non-empty joint_weights has a size other than output.size(), or a value outside [0, 1]
//   (NaN included);
// - a non-empty morph_weights (layers, additive layers) or rest_morph_weights has a size other
//   than morph_output.size().
// Run blends morph weights only when morph_output is non-empty: layers with morph weights are
// averaged by layer weight (joint_weights do not apply), the rest morph weights (zeros when
// empty) fill in below the threshold, and additive layers add weight * their morph deltas.
// Output may alias one of the input poses. Run does not allocate; the job owns no buffer.
// Arithmetic: the 2-way rule without joint weights is one InterpolatePoses (lerp
// a + (b - a)·u, fast slerp), and additive layers without joint weights use the fast slerp;
// per-slot weights take the exact slerp slot by slot. `reference` takes the exact path for every
// slot ((1-u)·a + u·b, exact slerp): what the fast form is tested against.
struct BlendingJob {
  std::span<const BlendLayer> layers;
  std::span<const BlendLayer> additive_layers;  // poses are deltas from ComputeAdditiveDelta
  std::span<const Transform> rest_pose;
  std::span<Transform> output;
  std::span<float> morph_output;              // optional
  std::span<const float> rest_morph_weights;  // optional; zeros when empty
  bool reference = false;

  bool Validate() const;
  bool Run() const;
};

// delta such that applying it at weight 1 on `reference` gives `pose` (all three spans the same
// size; extra entries of the longer ones are ignored):
// translation pose.t - ref.t, rotation conj(ref.r) * pose.r, scale pose.s / ref.s (component-wise,
// ref.s == 0 gives 1). Applied at weight w: t += w*d.t, r = r * slerp(identity, d.r, w),
// s *= mix(1, d.s, w).
void ComputeAdditiveDelta(std::span<const Transform> pose, std::span<const Transform> reference,
                          std::span<Transform> delta);

}  // namespace posecast::anim
