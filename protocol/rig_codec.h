// Static per-rig data both ends of a compact stream share (PROTOCOL.md §7.2): the palette
// hierarchy, inverse bind matrices and per-joint quantisation steps. The daemon builds it from
// the asset (BuildRigCodec); clients receive it in a RigInfo message and never compute it.
#pragma once

#include <cstdint>
#include <glm/glm.hpp>
#include <span>
#include <string>
#include <vector>

#include "protocol/wire.h"

namespace posecast::protocol {

inline constexpr int kMaxJoints = 1024;
inline constexpr int kMaxMorphWeights = 256;
inline constexpr int32_t kMaxRotationInt = 1 << 24;  // |quantised smallest-three component|
inline constexpr int32_t kMaxLinearInt = 1 << 30;    // |quantised translation or scale|

// One joint's quantised transform relative to its reconstructed parent (PROTOCOL.md §7.3).
struct QuantizedJoint {
  int32_t rotation[3] = {0, 0, 0};     // smallest-three components / rotation_step
  int32_t translation[3] = {0, 0, 0};  // / translation_step
  int32_t scale[3] = {0, 0, 0};        // (s - 1) / scale_step
  uint8_t rotation_index = 3;          // dropped (largest) component: 0 x, 1 y, 2 z, 3 w
};
bool InRange(const QuantizedJoint& joint);
bool operator==(const QuantizedJoint& a, const QuantizedJoint& b);

struct RigCodec {
  // Per joint, palette order.
  std::vector<int16_t> parents;          // nearest ancestor that is a palette joint, or -1
  std::vector<glm::mat4> inverse_binds;  // B_j^-1 (affine)
  std::vector<float> rotation_steps;     // quantum of a smallest-three component
  std::vector<float> translation_steps;  // quantum of a parent-relative translation component
  std::vector<float> scale_steps;        // quantum of (scale - 1)
  std::vector<uint16_t> order;           // FK order: parents before children
  // Quantised bind-pose relative transform per joint (inverse(B_p) * B_j): what a keyframe is
  // coded against. Sent on the wire so receivers never have to reproduce the quantiser.
  std::vector<QuantizedJoint> bind_reference;
  int num_morph_weights = 0;

  // Encoder-only (not on the wire): lever arm L_j (max |B_j^-1 v| over vertices skinned to j and
  // child joints, mesh units) and the mesh-space error every joint is checked against.
  std::vector<float> lever_arms;
  float tolerance = 0.0f;

  // Derived by Finalize (not on the wire): bind matrices B_j = inverse(B_j^-1).
  std::vector<glm::mat4> binds;

  int num_joints() const { return static_cast<int>(parents.size()); }
  // Checks sizes, parent indices, that `order` is a permutation with parents first, finite
  // positive steps, invertible affine inverse binds and an in-range bind_reference; derives
  // `binds`. kInvalidRig on failure.
  WireError Finalize();
};

// Quantises one parent-relative affine transform (double precision input) for joint j.
// preferred_index (0..3, or -1) is kept as the dropped component while its magnitude is >= 0.5.
// False when the transform is not finite or a value exceeds its integer range.
bool QuantizeJoint(const RigCodec& rig, int j, const glm::dmat4& relative, int preferred_index,
                   QuantizedJoint& out);
// The receiver's reconstruction of a quantised relative transform (PROTOCOL.md §7.3).
glm::mat4 DequantizeJoint(const RigCodec& rig, int j, const QuantizedJoint& q);

// Plain-array description of a skinned rig, as an importer sees it.
struct RigSource {
  std::span<const int16_t> slot_parents;  // node hierarchy, parents-first (parents[i] < i)
  std::span<const int16_t> joint_slots;   // slot of each palette joint
  std::span<const glm::mat4> inverse_binds;
  // Skinned vertices in mesh space (bind pose), with up to 4 joints and weights each.
  std::span<const glm::vec3> positions;
  std::span<const glm::u16vec4> vertex_joints;
  std::span<const glm::vec4> vertex_weights;
  int num_morph_weights = 0;
  // Mesh-space error allowed for every skinned vertex (see ToleranceForSize).
  float tolerance = 0.0f;
};

// Mesh-space tolerance for the bound (world error <= 1e-4 * H): H is the world bbox
// diagonal of rest-pose skinned vertices, mesh_world the rest world(mesh) matrix (its largest
// column norm converts world to mesh units). Keeps 5% margin for float rounding in rebuilding.
float ToleranceForSize(float size_h, const glm::mat4& mesh_world);

// Builds a finalized codec: palette parents from the node hierarchy, lever arms from vertices
// and child joints, steps from lever arms and tolerance (PROTOCOL.md §7.3). On failure returns
// kInvalidRig and `error` names the problem.
WireError BuildRigCodec(const RigSource& source, RigCodec& out, std::string* error = nullptr);

}  // namespace posecast::protocol
