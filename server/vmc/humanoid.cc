#include "server/vmc/humanoid.h"

#include <algorithm>
#include <cctype>

namespace posecast::vmc {
namespace {

constexpr std::array<std::string_view, kHumanBoneCount> kNames = {
    "Hips",
    "LeftUpperLeg",
    "RightUpperLeg",
    "LeftLowerLeg",
    "RightLowerLeg",
    "LeftFoot",
    "RightFoot",
    "Spine",
    "Chest",
    "Neck",
    "Head",
    "LeftShoulder",
    "RightShoulder",
    "LeftUpperArm",
    "RightUpperArm",
    "LeftLowerArm",
    "RightLowerArm",
    "LeftHand",
    "RightHand",
    "LeftToes",
    "RightToes",
    "LeftEye",
    "RightEye",
    "Jaw",
    "LeftThumbProximal",
    "LeftThumbIntermediate",
    "LeftThumbDistal",
    "LeftIndexProximal",
    "LeftIndexIntermediate",
    "LeftIndexDistal",
    "LeftMiddleProximal",
    "LeftMiddleIntermediate",
    "LeftMiddleDistal",
    "LeftRingProximal",
    "LeftRingIntermediate",
    "LeftRingDistal",
    "LeftLittleProximal",
    "LeftLittleIntermediate",
    "LeftLittleDistal",
    "RightThumbProximal",
    "RightThumbIntermediate",
    "RightThumbDistal",
    "RightIndexProximal",
    "RightIndexIntermediate",
    "RightIndexDistal",
    "RightMiddleProximal",
    "RightMiddleIntermediate",
    "RightMiddleDistal",
    "RightRingProximal",
    "RightRingIntermediate",
    "RightRingDistal",
    "RightLittleProximal",
    "RightLittleIntermediate",
    "RightLittleDistal",
    "UpperChest",
};

constexpr int B(HumanBone b) { return static_cast<int>(b); }

constexpr std::array<int8_t, kHumanBoneCount> MakeParents() {
  std::array<int8_t, kHumanBoneCount> p{};
  for (auto& v : p) v = -1;
  auto set = [&p](HumanBone bone, HumanBone parent) {
    p[static_cast<size_t>(B(bone))] = static_cast<int8_t>(B(parent));
  };
  using H = HumanBone;
  set(H::kLeftUpperLeg, H::kHips);
  set(H::kRightUpperLeg, H::kHips);
  set(H::kLeftLowerLeg, H::kLeftUpperLeg);
  set(H::kRightLowerLeg, H::kRightUpperLeg);
  set(H::kLeftFoot, H::kLeftLowerLeg);
  set(H::kRightFoot, H::kRightLowerLeg);
  set(H::kLeftToes, H::kLeftFoot);
  set(H::kRightToes, H::kRightFoot);
  set(H::kSpine, H::kHips);
  set(H::kChest, H::kSpine);
  set(H::kUpperChest, H::kChest);
  set(H::kNeck, H::kUpperChest);
  set(H::kHead, H::kNeck);
  set(H::kLeftEye, H::kHead);
  set(H::kRightEye, H::kHead);
  set(H::kJaw, H::kHead);
  set(H::kLeftShoulder, H::kUpperChest);
  set(H::kRightShoulder, H::kUpperChest);
  set(H::kLeftUpperArm, H::kLeftShoulder);
  set(H::kRightUpperArm, H::kRightShoulder);
  set(H::kLeftLowerArm, H::kLeftUpperArm);
  set(H::kRightLowerArm, H::kRightUpperArm);
  set(H::kLeftHand, H::kLeftLowerArm);
  set(H::kRightHand, H::kRightLowerArm);
  // Fingers: proximal -> hand, intermediate -> proximal, distal -> intermediate; five per hand.
  for (int side = 0; side < 2; ++side) {
    const int first = side == 0 ? B(H::kLeftThumbProximal) : B(H::kRightThumbProximal);
    const int hand = side == 0 ? B(H::kLeftHand) : B(H::kRightHand);
    for (int finger = 0; finger < 5; ++finger) {
      const int proximal = first + 3 * finger;
      p[static_cast<size_t>(proximal)] = static_cast<int8_t>(hand);
      p[static_cast<size_t>(proximal + 1)] = static_cast<int8_t>(proximal);
      p[static_cast<size_t>(proximal + 2)] = static_cast<int8_t>(proximal + 1);
    }
  }
  return p;
}

constexpr std::array<int8_t, kHumanBoneCount> kParents = MakeParents();

// The default character's joint for each bone (rig_builder.cc's names).
constexpr std::pair<HumanBone, std::string_view> kDefaultJoints[] = {
    {HumanBone::kHips, "pelvis"},
    {HumanBone::kSpine, "spine_01"},
    {HumanBone::kChest, "spine_02"},
    {HumanBone::kUpperChest, "spine_03"},
    {HumanBone::kNeck, "neck"},
    {HumanBone::kHead, "head"},
    {HumanBone::kLeftShoulder, "clavicle_l"},
    {HumanBone::kLeftUpperArm, "upperarm_l"},
    {HumanBone::kLeftLowerArm, "lowerarm_l"},
    {HumanBone::kLeftHand, "hand_l"},
    {HumanBone::kRightShoulder, "clavicle_r"},
    {HumanBone::kRightUpperArm, "upperarm_r"},
    {HumanBone::kRightLowerArm, "lowerarm_r"},
    {HumanBone::kRightHand, "hand_r"},
    {HumanBone::kLeftUpperLeg, "thigh_l"},
    {HumanBone::kLeftLowerLeg, "calf_l"},
    {HumanBone::kLeftFoot, "foot_l"},
    {HumanBone::kLeftToes, "toe_l"},
    {HumanBone::kRightUpperLeg, "thigh_r"},
    {HumanBone::kRightLowerLeg, "calf_r"},
    {HumanBone::kRightFoot, "foot_r"},
    {HumanBone::kRightToes, "toe_r"},
};

int FindSlot(const anim::Skeleton& skeleton, std::string_view name) {
  for (int s = 0; s < skeleton.num_slots(); ++s) {
    if (skeleton.names[static_cast<size_t>(s)] == name) return s;
  }
  return -1;
}

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

// A slot that is a joint of the skin (bones drive skinned joints, not mesh nodes).
bool IsJointSlot(const anim::Skeleton& skeleton, int slot) {
  return std::find(skeleton.joint_slots.begin(), skeleton.joint_slots.end(), slot) !=
         skeleton.joint_slots.end();
}

// Every mapped bone's nearest mapped humanoid ancestor must be a rig ancestor of its joint,
// else the bone's local rotation has no meaning on this rig.
void CheckHierarchy(const anim::Skeleton& skeleton, const BoneMap& map,
                    std::vector<std::string>* problems) {
  for (int b = 0; b < kHumanBoneCount; ++b) {
    const int slot = map.slot[static_cast<size_t>(b)];
    if (slot < 0) continue;
    int p = HumanBoneParent(b);
    while (p >= 0 && map.slot[static_cast<size_t>(p)] < 0) p = HumanBoneParent(p);
    if (p < 0) continue;
    const int parent_slot = map.slot[static_cast<size_t>(p)];
    bool below = false;
    for (int s = skeleton.parents[static_cast<size_t>(slot)]; s >= 0;
         s = skeleton.parents[static_cast<size_t>(s)]) {
      below = below || s == parent_slot;
    }
    if (!below) {
      problems->push_back("bones." + std::string(HumanBoneName(b)) + ": joint '" +
                          skeleton.names[static_cast<size_t>(slot)] + "' is not below " +
                          std::string(HumanBoneName(p)) + "'s joint '" +
                          skeleton.names[static_cast<size_t>(parent_slot)] + "'");
    }
  }
}

}  // namespace

std::string_view HumanBoneName(int bone) {
  return bone >= 0 && bone < kHumanBoneCount ? kNames[static_cast<size_t>(bone)]
                                             : std::string_view("?");
}

int FindHumanBone(std::string_view name) {
  for (int b = 0; b < kHumanBoneCount; ++b) {
    if (kNames[static_cast<size_t>(b)] == name) return b;
  }
  return -1;
}

int HumanBoneParent(int bone) {
  return bone >= 0 && bone < kHumanBoneCount ? kParents[static_cast<size_t>(bone)] : -1;
}

bool IsHumanAncestor(int ancestor, int bone) {
  for (int b = bone; b >= 0; b = HumanBoneParent(b)) {
    if (b == ancestor) return true;
  }
  return false;
}

int BoneMap::mapped() const {
  return static_cast<int>(
      std::count_if(slot.begin(), slot.end(), [](int16_t s) { return s >= 0; }));
}

BoneMap DefaultCharacterMap(const anim::Skeleton& skeleton) {
  BoneMap map;
  for (const auto& [bone, joint] : kDefaultJoints) {
    map.slot[static_cast<size_t>(B(bone))] = static_cast<int16_t>(FindSlot(skeleton, joint));
  }
  return map;
}

bool BuildBoneMap(const anim::Skeleton& skeleton,
                  const std::vector<std::pair<std::string, std::string>>& table, BoneMap* out,
                  std::vector<std::string>* problems) {
  const size_t before = problems->size();
  BoneMap map;
  if (!table.empty()) {
    for (const auto& [bone_name, joint] : table) {
      const std::string place = "bones." + bone_name;
      const int bone = FindHumanBone(bone_name);
      if (bone < 0) {
        problems->push_back(place + ": not a HumanBodyBones name (Hips, Spine, LeftUpperArm, ...)");
        continue;
      }
      const int slot = FindSlot(skeleton, joint);
      if (slot < 0 || !IsJointSlot(skeleton, slot)) {
        problems->push_back(place + ": no joint '" + joint + "' in the rig's skin");
        continue;
      }
      const auto taken = std::find(map.slot.begin(), map.slot.end(), slot);
      if (taken != map.slot.end()) {
        problems->push_back(place + ": joint '" + joint + "' already plays " +
                            std::string(HumanBoneName(static_cast<int>(taken - map.slot.begin()))));
        continue;
      }
      map.slot[static_cast<size_t>(bone)] = static_cast<int16_t>(slot);
    }
  } else if (FindSlot(skeleton, "pelvis") >= 0 && FindSlot(skeleton, "spine_01") >= 0) {
    map = DefaultCharacterMap(skeleton);
  } else {
    for (int s = 0; s < skeleton.num_slots(); ++s) {
      if (!IsJointSlot(skeleton, s)) continue;
      std::string_view name = skeleton.names[static_cast<size_t>(s)];
      const size_t colon = name.rfind(':');
      if (colon != std::string_view::npos) name = name.substr(colon + 1);
      for (int b = 0; b < kHumanBoneCount; ++b) {
        if (map.slot[static_cast<size_t>(b)] < 0 && EqualsIgnoreCase(name, HumanBoneName(b))) {
          map.slot[static_cast<size_t>(b)] = static_cast<int16_t>(s);
        }
      }
    }
  }
  CheckHierarchy(skeleton, map, problems);
  if (problems->size() == before && map.mapped() == 0) {
    problems->push_back(
        "bones: no joint of the rig plays a humanoid bone (give a bones table: Hips = \"...\")");
  }
  if (problems->size() != before) return false;
  *out = map;
  return true;
}

}  // namespace posecast::vmc
