// Runtime skeleton: the immutable hierarchy a skin is evaluated on. Built by the importer
// (anim/import/) or by the default-character generator; the runtime never parses files.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "anim/transform.h"

namespace posecast::anim {

inline constexpr int16_t kNoParent = -1;
inline constexpr int kMaxSlots = 1024;

// Slots are the skeleton's nodes in parents-first order (parents[i] < i), so FK is one forward
// loop. They hold every joint of the skin, every non-joint ancestor of a joint (those count in
// world transforms), and the skinned mesh node with its ancestors. The skin's own joint order
// (the palette order) is kept separately in joint_slots: glTF files may list joints in any order.
struct Skeleton {
  // Per slot, parents-first.
  std::vector<int16_t> parents;       // kNoParent for roots (their parent is the scene root)
  std::vector<std::string> names;     // glTF node name, or "#<node index>" when unnamed
  std::vector<int32_t> source_nodes;  // glTF node index of each slot (-1 for generated rigs)
  std::vector<Transform> rest_pose;   // node's own TRS from the file (its rest local pose)

  // Per palette entry (skin joint order).
  std::vector<int16_t> joint_slots;      // slot of each skin joint
  std::vector<glm::mat4> inverse_binds;  // identity when the skin has none

  // Slot of the skinned mesh node (its world matrix is world(meshNode)), or kNoParent when the
  // skeleton has no mesh node, in which case world(meshNode) is the identity.
  int16_t mesh_slot = kNoParent;
  // Default morph weights of the skinned mesh (mesh.weights, else zeros); empty without targets.
  std::vector<float> rest_morph_weights;

  int num_slots() const { return static_cast<int>(parents.size()); }
  int num_joints() const { return static_cast<int>(joint_slots.size()); }
  int num_morph_weights() const { return static_cast<int>(rest_morph_weights.size()); }

  // Returns an empty string when the skeleton is consistent, else the first problem found:
  // more than kMaxSlots slots; per-slot arrays of different sizes; a parent that is neither
  // kNoParent nor an earlier slot; a rest translation/scale that is not finite or a rest rotation
  // that is not unit (IsUnitRotation); joint_slots and inverse_binds of different sizes; a joint
  // slot out of range; a non-finite inverse bind matrix; mesh_slot neither kNoParent nor a slot;
  // a non-finite rest morph weight. The jobs assume a skeleton that passed this check.
  std::string Validate() const;
};

}  // namespace posecast::anim
