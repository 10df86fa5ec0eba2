// A rig seen as a VMC humanoid: its T-pose and the conversions between its local poses and the
// normalised bone rotations VMC carries.
//
// Normalised bones (VRM's): every bone's frame is the rig's frame in its T-pose turned so that
// it is aligned with the character's axes (facing +Z, left +X, up +Y in glTF terms). A bone's
// normalised world rotation is N_b = G_b * T_b^-1 (G its model rotation now, T in the T-pose,
// both in that facing frame), identity in the T-pose; /VMC/Ext/Bone/Pos carries the local
// n_b = N_p^-1 * N_b against the nearest mapped humanoid ancestor p. An avatar app applies n_b
// as the local rotation of its own (normalised, T-posed) bones, so it shows the pose, not this
// rig's rest offsets: this rig in its A-pose rest sends "arms 53 degrees down", not identity.
//
// The T-pose is built from the rest pose: the arms, hands and fingers (not the thumbs) are
// swung onto the lateral axis, the upper and lower legs straight down, with the shortest-arc
// rotation of each bone's direction (to its mapped child), parents first; everything else keeps
// its rest rotation. The facing comes from the rig (left upper arm minus right, else legs, else
// shoulders), so rigs facing -Z work the same.
//
// Retargeting (VMC in) inverts it: from received n_b (missing bones: identity, i.e. as in the
// T-pose relative to their parent) N_b is composed down the full humanoid hierarchy, so a sender
// with bones this rig lacks (an UpperChest) still lands right; a mapped bone's local override is
// L_b = T_q^-1 * (N_p^-1 N_b) * T_b, with q the joint's rig parent and p its mapped humanoid
// parent: the rest-pose correction, exact when the joints between p and b are at their rest
// rotations. The top mapped bone (Hips) is a model-space override composed with the received
// root, its position the received Hips position (others' positions are ignored).
#pragma once

#include <array>
#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>
#include <span>
#include <string>
#include <vector>

#include "anim/graph/graph_instance.h"
#include "anim/skeleton.h"
#include "anim/transform.h"
#include "server/vmc/humanoid.h"

namespace posecast::vmc {

// One bone or the root, in glTF coordinates (unity_frame.h converts for the wire).
struct BonePose {
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};
  glm::vec3 position{0.0f};
};

struct NormalizedPose {
  BonePose root;  // the model root in its world (Root/Pos)
  // Normalised local rotation and local position (the Hips': in the root's frame).
  std::array<BonePose, kHumanBoneCount> bones{};
  std::array<bool, kHumanBoneCount> present{};
};

class HumanoidRig {
 public:
  // False with *error when the skeleton does not validate, the map has a slot out of range or no
  // bone without a mapped humanoid ancestor is below every other mapped bone (there must be one
  // top bone, normally Hips).
  static bool Build(const anim::Skeleton& skeleton, const BoneMap& map, HumanoidRig* out,
                    std::string* error);

  const BoneMap& map() const { return map_; }
  int num_slots() const { return static_cast<int>(parents_.size()); }
  // The top mapped bone (Hips when mapped).
  int top_bone() const { return top_; }
  // The bone's nearest mapped humanoid ancestor, or -1.
  int mapped_parent(int bone) const { return mapped_parent_[static_cast<size_t>(bone)]; }
  // The T-pose as a local pose (one Transform per slot).
  std::span<const anim::Transform> tpose() const { return tpose_; }
  // Rotation from the rig's model frame into the facing frame (identity for a +Z-facing rig).
  const glm::quat& facing() const { return facing_; }

  // Per-slot buffers for Normalize (sized by the caller once: num_slots()).
  struct Scratch {
    std::vector<glm::mat4> model;
    std::vector<glm::quat> rotation;
    void Resize(int slots) {
      model.resize(static_cast<size_t>(slots));
      rotation.resize(static_cast<size_t>(slots));
    }
  };
  // Performer: a local pose (num_slots() Transforms) placed at `placement_rotation/position` in
  // its world becomes normalised bones (every mapped bone present). No allocation once `scratch`
  // is sized.
  void Normalize(std::span<const anim::Transform> local, const glm::vec3& placement_position,
                 const glm::quat& placement_rotation, Scratch& scratch, NormalizedPose* out) const;

  // Marionette: normalised bones (missing ones identity) to one override per mapped bone,
  // out[bone] (weight 1; the caller sets weights). `world` is scratch for kHumanBoneCount
  // normalised world rotations. No allocation.
  void Retarget(const NormalizedPose& in, std::span<graph::JointOverride, kHumanBoneCount> out,
                std::span<glm::quat, kHumanBoneCount> world) const;

 private:
  BoneMap map_;
  std::vector<int16_t> parents_;
  std::vector<anim::Transform> tpose_;
  std::array<glm::quat, kHumanBoneCount> tpose_model_{};   // facing * T of the bone's slot
  std::array<glm::quat, kHumanBoneCount> tpose_parent_{};  // facing * T of its rig parent slot
  std::array<int8_t, kHumanBoneCount> mapped_parent_{};
  std::array<int8_t, kHumanBoneCount> order_{};  // every bone after its humanoid parent
  glm::quat facing_{1.0f, 0.0f, 0.0f, 0.0f};
  int top_ = -1;
};

}  // namespace posecast::vmc
