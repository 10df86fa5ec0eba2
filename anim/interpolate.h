// Whole-pose interpolation, the inner loop of sampling (between two key poses) and of 2-way
// blending and crossfades (between two layers): per slot, translation and scale a + (b - a)·u,
// rotation by the fast slerp (anim/slerp.h, SlerpFast) with one SlerpPolynomial for all slots.
#pragma once

#include <cstddef>
#include <span>

#include "anim/slerp.h"
#include "anim/transform.h"

namespace posecast::anim {

// out[i] = interpolation of a[i] and b[i] by u in [0, 1], for i < out.size() (a and b at least
// that long). out may alias a or b (each slot is read before it is written). Four slots at a
// time with SSE2 (a last partial group too), without SSE2 one by one with the same arithmetic
// (InterpolateSlot): results are bit-identical whatever the count, the alignment or the platform.
// Equal inputs give that input exactly for translation and scale.
void InterpolatePoses(std::span<const Transform> a, std::span<const Transform> b, float u,
                      std::span<Transform> out);

// One slot of InterpolatePoses; p = MakeSlerpPolynomial(u).
void InterpolateSlot(const Transform& a, const Transform& b, float u, const SlerpPolynomial& p,
                     Transform& out);

}  // namespace posecast::anim
