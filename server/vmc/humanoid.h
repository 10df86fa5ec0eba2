// Unity's humanoid skeleton as the VMC protocol names it: the HumanBodyBones enum (its names are
// the bone names of /VMC/Ext/Bone/Pos, its order the enum's), the canonical hierarchy, and which
// rig joint plays which bone (a BoneMap: the default character's out of the box, other rigs
// through a config table, or joints already named like the bones).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "anim/skeleton.h"

namespace posecast::vmc {

// HumanBodyBones, in Unity's enum order (LastBone excluded).
enum class HumanBone : uint8_t {
  kHips,
  kLeftUpperLeg,
  kRightUpperLeg,
  kLeftLowerLeg,
  kRightLowerLeg,
  kLeftFoot,
  kRightFoot,
  kSpine,
  kChest,
  kNeck,
  kHead,
  kLeftShoulder,
  kRightShoulder,
  kLeftUpperArm,
  kRightUpperArm,
  kLeftLowerArm,
  kRightLowerArm,
  kLeftHand,
  kRightHand,
  kLeftToes,
  kRightToes,
  kLeftEye,
  kRightEye,
  kJaw,
  kLeftThumbProximal,
  kLeftThumbIntermediate,
  kLeftThumbDistal,
  kLeftIndexProximal,
  kLeftIndexIntermediate,
  kLeftIndexDistal,
  kLeftMiddleProximal,
  kLeftMiddleIntermediate,
  kLeftMiddleDistal,
  kLeftRingProximal,
  kLeftRingIntermediate,
  kLeftRingDistal,
  kLeftLittleProximal,
  kLeftLittleIntermediate,
  kLeftLittleDistal,
  kRightThumbProximal,
  kRightThumbIntermediate,
  kRightThumbDistal,
  kRightIndexProximal,
  kRightIndexIntermediate,
  kRightIndexDistal,
  kRightMiddleProximal,
  kRightMiddleIntermediate,
  kRightMiddleDistal,
  kRightRingProximal,
  kRightRingIntermediate,
  kRightRingDistal,
  kRightLittleProximal,
  kRightLittleIntermediate,
  kRightLittleDistal,
  kUpperChest,
};
inline constexpr int kHumanBoneCount = 55;

// "Hips", "LeftUpperArm", ... (bone in [0, kHumanBoneCount)).
std::string_view HumanBoneName(int bone);
// The bone named exactly `name` (case-sensitive, as Unity's enum parser), or -1.
int FindHumanBone(std::string_view name);
// The bone's parent in Unity's humanoid hierarchy (Hips: -1; Neck and the shoulders hang from
// UpperChest, which hangs from Chest).
int HumanBoneParent(int bone);
// True when `ancestor` is `bone` or above it in the humanoid hierarchy.
bool IsHumanAncestor(int ancestor, int bone);

// Skeleton slot of each bone, -1 when the rig has none.
struct BoneMap {
  std::array<int16_t, kHumanBoneCount> slot;
  BoneMap() { slot.fill(-1); }
  int mapped() const;
};

// The embedded default character's joints (pelvis, spine_01..03, neck, head, clavicle_l,
// upperarm_l, ..., toe_r) as Hips, Spine, Chest, UpperChest, Neck, Head, LeftShoulder,
// LeftUpperArm, ..., RightToes. Bones whose joint the skeleton lacks stay unmapped.
BoneMap DefaultCharacterMap(const anim::Skeleton& skeleton);

// From a table of (bone name, joint name). Problems name the entry ("bones.Hips: no joint
// 'x' in the rig"); a joint may play one bone only. With an empty table: the default character's
// names when the rig has them, else joints named like the bones (case-insensitive, after any
// "prefix:" as in "mixamorig:Hips"). False when a problem was found or no bone is mapped.
bool BuildBoneMap(const anim::Skeleton& skeleton,
                  const std::vector<std::pair<std::string, std::string>>& table, BoneMap* out,
                  std::vector<std::string>* problems);

}  // namespace posecast::vmc
