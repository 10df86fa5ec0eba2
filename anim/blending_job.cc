// The blending rule, per slot s:
//
// 1. Each layer i weighs w_i = layer.weight * joint_weights[s] (1 when joint_weights is empty).
//    Layers with w_i > 0 contribute. If the total W = sum w_i is below kBlendWeightThreshold the
//    rest pose contributes too, with weight kBlendWeightThreshold - W (so a slot fades to the
//    rest pose continuously as its weights go to 0).
// 2. Contributors are put in a canonical order: by weight, highest first, ties by input order
//    (the rest pose counts as the last input). The rest of the rule only sees this order, so for
//    distinct weights the result is bit-identical whatever the order of `layers`.
// 3. One contributor: its transform. Two, a then b: u = w_b / (w_a + w_b); translation and
//    scale are (1-u)·a + u·b, rotation is slerp(a, b, u) the short way (slerp.h; without joint
//    weights, a + (b - a)·u and the fast slerp, see BlendingJob::reference).
//    Three or more: translation and scale are the weighted averages; rotation is the normalised
//    weighted quaternion sum after every input is moved to the hemisphere of the first (the
//    highest-weight) input, q_i -> -q_i when q_i·q_first < 0. Aligning to the highest weight
//    keeps the sum far from zero: q_first alone already gives it a component w_first along
//    q_first.
// 4. Additive layers then apply in their input order, each at w = weight * joint_weights[s]
//    (w in [0, 1]): t += w·d.t, r = r · slerp(identity, d.r, w), s *= (1-w) + w·d.s.
// Morph weights (only when morph_output is set) follow steps 1 and 3 with plain weighted
// averages, using layer.weight alone, rest_morph_weights (else zeros) as the rest, and
// additive layers adding w·delta.
#include "anim/blending_job.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>

#include "anim/interpolate.h"
#include "anim/slerp.h"

namespace posecast::anim {
namespace {

struct Contributor {
  float weight;
  int index;  // into layers, or layers.size() for the rest pose
};

// Weight of `layer` at `slot`.
inline float SlotWeight(const BlendLayer& layer, size_t slot) {
  return layer.joint_weights.empty() ? layer.weight : layer.weight * layer.joint_weights[slot];
}

// Insertion sort: highest weight first, equal weights keep input order (strict comparison).
inline void SortCanonical(Contributor* c, int count) {
  for (int i = 1; i < count; ++i) {
    const Contributor item = c[i];
    int j = i;
    for (; j > 0 && c[j - 1].weight < item.weight; --j) c[j] = c[j - 1];
    c[j] = item;
  }
}

// Step 1 and 2 for one slot; returns the number of contributors written to `out`.
inline int GatherContributors(std::span<const BlendLayer> layers, size_t slot, Contributor* out) {
  int count = 0;
  float total = 0.0f;
  for (size_t i = 0; i < layers.size(); ++i) {
    const float w = SlotWeight(layers[i], slot);
    if (w > 0.0f) {
      out[count++] = {w, static_cast<int>(i)};
      total += w;
    }
  }
  if (total < kBlendWeightThreshold) {
    out[count++] = {kBlendWeightThreshold - total, static_cast<int>(layers.size())};
  }
  SortCanonical(out, count);
  return count;
}

inline const Transform& PoseOf(const BlendingJob& job, int index, size_t slot) {
  return static_cast<size_t>(index) < job.layers.size()
             ? job.layers[static_cast<size_t>(index)].pose[slot]
             : job.rest_pose[slot];
}

inline float Dot(const glm::quat& a, const glm::quat& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w;
}

// Step 3 for one slot.
Transform BlendSlot(const BlendingJob& job, const Contributor* c, int count, size_t slot) {
  const Transform& first = PoseOf(job, c[0].index, slot);
  if (count == 1) return first;
  if (count == 2) {
    const Transform& second = PoseOf(job, c[1].index, slot);
    const float u = c[1].weight / (c[0].weight + c[1].weight);
    const float one_minus_u = 1.0f - u;
    Transform r;
    r.translation = one_minus_u * first.translation + u * second.translation;
    r.scale = one_minus_u * first.scale + u * second.scale;
    r.rotation = SlerpShortWay(first.rotation, second.rotation, u);
    return r;
  }
  glm::vec3 translation(0.0f);
  glm::vec3 scale(0.0f);
  glm::quat sum(0.0f, 0.0f, 0.0f, 0.0f);
  float total = 0.0f;
  for (int i = 0; i < count; ++i) {
    const Transform& pose = PoseOf(job, c[i].index, slot);
    const float w = c[i].weight;
    total += w;
    translation += w * pose.translation;
    scale += w * pose.scale;
    const float signed_w = Dot(pose.rotation, first.rotation) < 0.0f ? -w : w;
    sum.x += signed_w * pose.rotation.x;
    sum.y += signed_w * pose.rotation.y;
    sum.z += signed_w * pose.rotation.z;
    sum.w += signed_w * pose.rotation.w;
  }
  const float inv_total = 1.0f / total;
  const float inv_length = 1.0f / std::sqrt(Dot(sum, sum));
  Transform r;
  r.translation = translation * inv_total;
  r.scale = scale * inv_total;
  r.rotation =
      glm::quat(sum.w * inv_length, sum.x * inv_length, sum.y * inv_length, sum.z * inv_length);
  return r;
}

// Step 4 for one slot and one additive layer at weight w in (0, 1]; `fast` is the fast slerp's
// polynomial for w (a layer without joint weights), null for the exact slerp.
inline void ApplyAdditive(const Transform& delta, float w, const SlerpPolynomial* fast,
                          Transform& pose) {
  pose.translation += w * delta.translation;
  const glm::quat identity(1.0f, 0.0f, 0.0f, 0.0f);
  glm::quat turn;
  if (fast != nullptr) {
    const float qa[4] = {0.0f, 0.0f, 0.0f, 1.0f};
    const float qb[4] = {delta.rotation.x, delta.rotation.y, delta.rotation.z, delta.rotation.w};
    float q[4];
    SlerpFast(qa, qb, *fast, q);
    turn.x = q[0];
    turn.y = q[1];
    turn.z = q[2];
    turn.w = q[3];
  } else {
    turn = SlerpShortWay(identity, delta.rotation, w);
  }
  pose.rotation = pose.rotation * turn;
  pose.scale *= (1.0f - w) + w * delta.scale;
}

bool ValidLayer(const BlendLayer& layer, size_t slots, size_t morphs, float max_weight) {
  bool valid = layer.pose.size() == slots;
  valid &= std::isfinite(layer.weight) && layer.weight >= 0.0f && layer.weight <= max_weight;
  valid &= layer.joint_weights.empty() || layer.joint_weights.size() == slots;
  for (const float w : layer.joint_weights) valid &= w >= 0.0f && w <= 1.0f;
  valid &= layer.morph_weights.empty() || layer.morph_weights.size() == morphs;
  return valid;
}

void BlendMorphs(const BlendingJob& job) {
  const size_t morphs = job.morph_output.size();
  float total = 0.0f;
  for (const BlendLayer& layer : job.layers) {
    if (!layer.morph_weights.empty() && layer.weight > 0.0f) total += layer.weight;
  }
  const float rest_weight = total < kBlendWeightThreshold ? kBlendWeightThreshold - total : 0.0f;
  const float inv_total = 1.0f / (total + rest_weight);
  for (size_t m = 0; m < morphs; ++m) {
    float sum = job.rest_morph_weights.empty() ? 0.0f : rest_weight * job.rest_morph_weights[m];
    for (const BlendLayer& layer : job.layers) {
      if (!layer.morph_weights.empty() && layer.weight > 0.0f) {
        sum += layer.weight * layer.morph_weights[m];
      }
    }
    float value = sum * inv_total;
    for (const BlendLayer& layer : job.additive_layers) {
      if (!layer.morph_weights.empty()) value += layer.weight * layer.morph_weights[m];
    }
    job.morph_output[m] = value;
  }
}

}  // namespace

bool BlendingJob::Validate() const {
  const size_t slots = output.size();
  const size_t morphs = morph_output.size();
  bool valid = layers.size() <= static_cast<size_t>(kMaxBlendLayers);
  valid &= rest_pose.size() == slots;
  for (const BlendLayer& layer : layers) {
    valid &= ValidLayer(layer, slots, morphs, std::numeric_limits<float>::max());
  }
  for (const BlendLayer& layer : additive_layers) valid &= ValidLayer(layer, slots, morphs, 1.0f);
  valid &= rest_morph_weights.empty() || rest_morph_weights.size() == morphs;
  return valid;
}

bool BlendingJob::Run() const {
  if (!Validate()) return false;
  const size_t slots = output.size();
  std::array<Contributor, kMaxBlendLayers + 1> contributors;

  bool any_mask = false;
  for (const BlendLayer& layer : layers) any_mask |= !layer.joint_weights.empty();
  // Without masks every slot has the same contributors: gather and order them once.
  const int shared_count = any_mask ? 0 : GatherContributors(layers, 0, contributors.data());

  if (!reference && !any_mask && shared_count == 2 && slots > 0) {
    // The common 2-way case: one u for every slot, the whole pose in one InterpolatePoses.
    const float u = contributors[1].weight / (contributors[0].weight + contributors[1].weight);
    const auto pose_of = [&](int index) {
      return static_cast<size_t>(index) < layers.size() ? layers[static_cast<size_t>(index)].pose
                                                        : rest_pose;
    };
    InterpolatePoses(pose_of(contributors[0].index), pose_of(contributors[1].index), u, output);
  } else {
    for (size_t slot = 0; slot < slots; ++slot) {
      const int count =
          any_mask ? GatherContributors(layers, slot, contributors.data()) : shared_count;
      output[slot] = BlendSlot(*this, contributors.data(), count, slot);
    }
  }
  // Additive layers once every blended slot is final (output may alias an input pose).
  for (const BlendLayer& additive : additive_layers) {
    const bool uniform = !reference && additive.joint_weights.empty();
    const SlerpPolynomial polynomial = MakeSlerpPolynomial(uniform ? additive.weight : 0.0f);
    for (size_t slot = 0; slot < slots; ++slot) {
      const float w = SlotWeight(additive, slot);
      if (w > 0.0f) {
        ApplyAdditive(additive.pose[slot], w, uniform ? &polynomial : nullptr, output[slot]);
      }
    }
  }
  if (!morph_output.empty()) BlendMorphs(*this);
  return true;
}

void ComputeAdditiveDelta(std::span<const Transform> pose, std::span<const Transform> reference,
                          std::span<Transform> delta) {
  const size_t n = std::min({pose.size(), reference.size(), delta.size()});
  for (size_t i = 0; i < n; ++i) {
    const Transform& p = pose[i];
    const Transform& ref = reference[i];
    Transform d;
    d.translation = p.translation - ref.translation;
    d.rotation = glm::conjugate(ref.rotation) * p.rotation;
    for (int c = 0; c < 3; ++c)
      d.scale[c] = ref.scale[c] == 0.0f ? 1.0f : p.scale[c] / ref.scale[c];
    delta[i] = d;
  }
}

}  // namespace posecast::anim
