#include "server/vmc/humanoid_rig.h"

#include <algorithm>
#include <cmath>
#include <optional>

namespace posecast::vmc {
namespace {

using H = HumanBone;
constexpr int B(H b) { return static_cast<int>(b); }

glm::quat Conj(const glm::quat& q) { return glm::conjugate(q); }

// The shortest-arc rotation taking unit vector a onto unit vector b.
glm::quat FromTo(const glm::vec3& a, const glm::vec3& b) {
  const float d = glm::dot(a, b);
  if (d < -0.999999f) {
    glm::vec3 axis = glm::cross(glm::vec3(1, 0, 0), a);
    if (glm::dot(axis, axis) < 1e-6f) axis = glm::cross(glm::vec3(0, 1, 0), a);
    return glm::angleAxis(glm::pi<float>(), glm::normalize(axis));
  }
  const glm::vec3 c = glm::cross(a, b);
  return glm::normalize(glm::quat(1.0f + d, c.x, c.y, c.z));
}

// The bones swung straight in the T-pose: (bone, the child giving its direction, side), side
// +1 for the character's left arm (lateral axis), -1 for its right, 0 for down (legs).
struct Straighten {
  H bone, child;
  int side;
};
constexpr Straighten kStraighten[] = {
    {H::kLeftUpperArm, H::kLeftLowerArm, 1},
    {H::kLeftLowerArm, H::kLeftHand, 1},
    {H::kLeftHand, H::kLeftMiddleProximal, 1},
    {H::kLeftIndexProximal, H::kLeftIndexIntermediate, 1},
    {H::kLeftIndexIntermediate, H::kLeftIndexDistal, 1},
    {H::kLeftMiddleProximal, H::kLeftMiddleIntermediate, 1},
    {H::kLeftMiddleIntermediate, H::kLeftMiddleDistal, 1},
    {H::kLeftRingProximal, H::kLeftRingIntermediate, 1},
    {H::kLeftRingIntermediate, H::kLeftRingDistal, 1},
    {H::kLeftLittleProximal, H::kLeftLittleIntermediate, 1},
    {H::kLeftLittleIntermediate, H::kLeftLittleDistal, 1},
    {H::kRightUpperArm, H::kRightLowerArm, -1},
    {H::kRightLowerArm, H::kRightHand, -1},
    {H::kRightHand, H::kRightMiddleProximal, -1},
    {H::kRightIndexProximal, H::kRightIndexIntermediate, -1},
    {H::kRightIndexIntermediate, H::kRightIndexDistal, -1},
    {H::kRightMiddleProximal, H::kRightMiddleIntermediate, -1},
    {H::kRightMiddleIntermediate, H::kRightMiddleDistal, -1},
    {H::kRightRingProximal, H::kRightRingIntermediate, -1},
    {H::kRightRingIntermediate, H::kRightRingDistal, -1},
    {H::kRightLittleProximal, H::kRightLittleIntermediate, -1},
    {H::kRightLittleIntermediate, H::kRightLittleDistal, -1},
    {H::kLeftUpperLeg, H::kLeftLowerLeg, 0},
    {H::kLeftLowerLeg, H::kLeftFoot, 0},
    {H::kRightUpperLeg, H::kRightLowerLeg, 0},
    {H::kRightLowerLeg, H::kRightFoot, 0},
};

// Bones in an order where every parent comes before its children (by depth).
std::array<int8_t, kHumanBoneCount> HierarchyOrder() {
  std::array<int, kHumanBoneCount> depth{};
  for (int b = 0; b < kHumanBoneCount; ++b) {
    for (int p = HumanBoneParent(b); p >= 0; p = HumanBoneParent(p))
      ++depth[static_cast<size_t>(b)];
  }
  std::array<int8_t, kHumanBoneCount> order{};
  for (int b = 0; b < kHumanBoneCount; ++b) order[static_cast<size_t>(b)] = static_cast<int8_t>(b);
  std::stable_sort(order.begin(), order.end(), [&depth](int8_t a, int8_t b) {
    return depth[static_cast<size_t>(a)] < depth[static_cast<size_t>(b)];
  });
  return order;
}

// Model matrices and rotations (quaternion chain, scale ignored) of a local pose.
void Fk(std::span<const int16_t> parents, std::span<const anim::Transform> local,
        std::span<glm::mat4> model, std::span<glm::quat> rotation) {
  for (size_t i = 0; i < parents.size(); ++i) {
    const int p = parents[i];
    const glm::mat4 m = anim::ToMatrix(local[i]);
    model[i] = p < 0 ? m : model[static_cast<size_t>(p)] * m;
    rotation[i] = p < 0 ? local[i].rotation : rotation[static_cast<size_t>(p)] * local[i].rotation;
  }
}

glm::vec3 Position(const glm::mat4& m) { return glm::vec3(m[3]); }

}  // namespace

bool HumanoidRig::Build(const anim::Skeleton& skeleton, const BoneMap& map, HumanoidRig* out,
                        std::string* error) {
  if (const std::string problem = skeleton.Validate(); !problem.empty()) {
    *error = "skeleton: " + problem;
    return false;
  }
  HumanoidRig rig;
  rig.map_ = map;
  rig.parents_ = skeleton.parents;
  const int slots = skeleton.num_slots();
  for (int b = 0; b < kHumanBoneCount; ++b) {
    const int s = map.slot[static_cast<size_t>(b)];
    if (s >= slots) {
      *error = std::string(HumanBoneName(b)) + ": slot " + std::to_string(s) + " out of range";
      return false;
    }
    int p = HumanBoneParent(b);
    while (p >= 0 && map.slot[static_cast<size_t>(p)] < 0) p = HumanBoneParent(p);
    rig.mapped_parent_[static_cast<size_t>(b)] = static_cast<int8_t>(p);
  }
  if (map.slot[static_cast<size_t>(B(H::kHips))] < 0) {
    *error = "bones: Hips is not mapped (every humanoid bone hangs from it)";
    return false;
  }
  rig.top_ = B(H::kHips);
  rig.order_ = HierarchyOrder();

  std::vector<glm::mat4> model(static_cast<size_t>(slots));
  std::vector<glm::quat> rotation(static_cast<size_t>(slots));
  rig.tpose_ = skeleton.rest_pose;
  Fk(rig.parents_, rig.tpose_, model, rotation);

  // Facing: the lateral axis (towards the character's left) from its pairs of bones.
  auto position = [&](H bone) -> std::optional<glm::vec3> {
    const int s = map.slot[static_cast<size_t>(B(bone))];
    if (s < 0) return std::nullopt;
    return Position(model[static_cast<size_t>(s)]);
  };
  glm::vec3 lateral(0.0f);
  for (const auto& [left, right] : {std::pair{H::kLeftUpperArm, H::kRightUpperArm},
                                    std::pair{H::kLeftUpperLeg, H::kRightUpperLeg},
                                    std::pair{H::kLeftShoulder, H::kRightShoulder}}) {
    const std::optional<glm::vec3> l = position(left), r = position(right);
    if (!l || !r) continue;
    lateral = *l - *r;
    lateral.y = 0.0f;
    if (glm::dot(lateral, lateral) > 1e-12f) break;
  }
  if (glm::dot(lateral, lateral) > 1e-12f) {
    const glm::vec3 forward = glm::cross(glm::normalize(lateral), glm::vec3(0, 1, 0));
    rig.facing_ = glm::angleAxis(-std::atan2(forward.x, forward.z), glm::vec3(0, 1, 0));
  }
  const glm::vec3 left_model = Conj(rig.facing_) * glm::vec3(1, 0, 0);

  // T-pose: swing each straightened bone, parents first (slot order is parents-first).
  std::vector<const Straighten*> rules(static_cast<size_t>(slots), nullptr);
  for (const Straighten& r : kStraighten) {
    const int s = map.slot[static_cast<size_t>(B(r.bone))];
    if (s >= 0 && map.slot[static_cast<size_t>(B(r.child))] >= 0)
      rules[static_cast<size_t>(s)] = &r;
  }
  for (int s = 0; s < slots; ++s) {
    const Straighten* r = rules[static_cast<size_t>(s)];
    if (r == nullptr) continue;
    Fk(rig.parents_, rig.tpose_, model, rotation);
    const int c = map.slot[static_cast<size_t>(B(r->child))];
    const glm::vec3 d =
        Position(model[static_cast<size_t>(c)]) - Position(model[static_cast<size_t>(s)]);
    if (glm::dot(d, d) < 1e-12f) continue;
    const glm::vec3 target =
        r->side == 0 ? glm::vec3(0, -1, 0) : static_cast<float>(r->side) * left_model;
    const glm::quat swing = FromTo(glm::normalize(d), target);
    const int p = rig.parents_[static_cast<size_t>(s)];
    const glm::quat parent = p < 0 ? glm::quat(1, 0, 0, 0) : rotation[static_cast<size_t>(p)];
    rig.tpose_[static_cast<size_t>(s)].rotation =
        glm::normalize(Conj(parent) * swing * rotation[static_cast<size_t>(s)]);
  }
  Fk(rig.parents_, rig.tpose_, model, rotation);
  for (int b = 0; b < kHumanBoneCount; ++b) {
    const int s = map.slot[static_cast<size_t>(b)];
    if (s < 0) continue;
    const int p = rig.parents_[static_cast<size_t>(s)];
    rig.tpose_model_[static_cast<size_t>(b)] = rig.facing_ * rotation[static_cast<size_t>(s)];
    rig.tpose_parent_[static_cast<size_t>(b)] =
        p < 0 ? rig.facing_ : rig.facing_ * rotation[static_cast<size_t>(p)];
  }
  *out = std::move(rig);
  return true;
}

void HumanoidRig::Normalize(std::span<const anim::Transform> local,
                            const glm::vec3& placement_position,
                            const glm::quat& placement_rotation, Scratch& scratch,
                            NormalizedPose* out) const {
  Fk(parents_, local, scratch.model, scratch.rotation);
  out->root.position = placement_position;
  out->root.rotation = glm::normalize(placement_rotation * Conj(facing_));
  // Normalised world rotations and facing-frame positions of the mapped bones.
  std::array<glm::quat, kHumanBoneCount> world;
  std::array<glm::vec3, kHumanBoneCount> where;
  for (int b = 0; b < kHumanBoneCount; ++b) {
    const int s = map_.slot[static_cast<size_t>(b)];
    out->present[static_cast<size_t>(b)] = s >= 0;
    if (s < 0) continue;
    world[static_cast<size_t>(b)] =
        glm::normalize(facing_ * scratch.rotation[static_cast<size_t>(s)] *
                       Conj(tpose_model_[static_cast<size_t>(b)]));
    where[static_cast<size_t>(b)] = facing_ * Position(scratch.model[static_cast<size_t>(s)]);
  }
  for (int b = 0; b < kHumanBoneCount; ++b) {
    if (!out->present[static_cast<size_t>(b)]) continue;
    BonePose& pose = out->bones[static_cast<size_t>(b)];
    const int p = mapped_parent_[static_cast<size_t>(b)];
    if (p < 0) {
      pose.rotation = world[static_cast<size_t>(b)];
      pose.position = where[static_cast<size_t>(b)];
    } else {
      const glm::quat inv_parent = Conj(world[static_cast<size_t>(p)]);
      pose.rotation = glm::normalize(inv_parent * world[static_cast<size_t>(b)]);
      pose.position = inv_parent * (where[static_cast<size_t>(b)] - where[static_cast<size_t>(p)]);
    }
  }
}

void HumanoidRig::Retarget(const NormalizedPose& in,
                           std::span<graph::JointOverride, kHumanBoneCount> out,
                           std::span<glm::quat, kHumanBoneCount> world) const {
  for (const int8_t b8 : order_) {
    const size_t b = static_cast<size_t>(b8);
    const int p = HumanBoneParent(b8);
    const glm::quat n = in.present[b] ? in.bones[b].rotation : glm::quat(1, 0, 0, 0);
    world[b] = p < 0 ? n : world[static_cast<size_t>(p)] * n;
  }
  const glm::quat inv_facing = Conj(facing_);
  for (int bi = 0; bi < kHumanBoneCount; ++bi) {
    const size_t b = static_cast<size_t>(bi);
    graph::JointOverride& o = out[b];
    o = graph::JointOverride{};
    if (map_.slot[b] < 0) continue;
    const int p = mapped_parent_[b];
    if (p < 0) {
      o.model_space = true;
      o.rotation = glm::normalize(inv_facing * in.root.rotation * world[b] * tpose_model_[b]);
      if (in.present[b]) {
        o.has_translation = true;
        o.translation = inv_facing * (in.root.rotation * in.bones[b].position + in.root.position);
      }
    } else {
      const glm::quat relative = Conj(world[static_cast<size_t>(p)]) * world[b];
      o.rotation = glm::normalize(Conj(tpose_parent_[b]) * relative * tpose_model_[b]);
    }
  }
}

}  // namespace posecast::vmc
