// Hit capsules (lag-compensated hit queries): per joint a segment and a radius in bind space
// (the mesh space skinned vertices are given in), derived once per rig from its skin, and the
// ray-capsule intersection. Posed, a capsule moves with its joint's palette matrix:
// world = model * palette_j * p for each end p (the same transform as the joint's vertices).
#pragma once

#include <cstdint>
#include <glm/glm.hpp>
#include <span>

namespace posecast::anim {

struct Capsule {
  glm::vec3 a{0.0f}, b{0.0f};  // segment ends (a == b: a sphere)
  float radius = 0.0f;         // 0: the joint has no capsule (no vertex is bound to it)
};

// Derives one capsule per joint (palette order) from a skin. The vertices of joint j are those
// whose largest weight is j's (ties to the lower joint index). With p_j the joint's bind position
// (the translation of inverse(inverse_binds[j])):
// - a joint with children runs from p_j to the bind position of the child that gives the
//   smallest radius (the child its vertices lie along);
// - a leaf joint (no child at another position) runs along its bone axis, the bind frame's +Y
//   (glTF's bone convention), over the extent of its vertices' projections on that axis, each
//   end pulled in by the vertices' largest distance from the axis (so a round part such as a
//   head gets a capsule of its own radius, not one a radius longer at each end);
// the radius is the largest distance of the joint's vertices from the segment, so the capsule
// holds all of them in the bind pose. A joint without vertices gets radius 0.
// Validate fails when: joint_parents, inverse_binds and capsules differ in size; a parent is
// neither -1 nor another joint; positions, vertex_joints and vertex_weights differ in size; an
// inverse bind or a position is not finite. Run does not allocate: O(joints x vertices x
// children), meant for load time.
struct CapsuleJob {
  std::span<const int16_t> joint_parents;  // per joint, its nearest joint ancestor or -1
  std::span<const glm::mat4> inverse_binds;
  std::span<const glm::vec3> positions;  // skinned vertices, bind (mesh) space
  std::span<const glm::u16vec4> vertex_joints;
  std::span<const glm::vec4> vertex_weights;
  std::span<Capsule> capsules;  // out, per joint

  bool Validate() const;
  bool Run() const;  // false (and nothing written) when Validate fails
};

// Distance from p to the segment [a, b].
float PointSegmentDistance(const glm::vec3& p, const glm::vec3& a, const glm::vec3& b);

// The first point of the ray origin + t * direction (direction unit length, t in [0, max_t])
// inside the capsule: true with *t set (0 when the origin is inside), false on a miss. A capsule
// with a == b is a sphere; radius <= 0 never hits.
bool RayCapsule(const glm::vec3& origin, const glm::vec3& direction, float max_t,
                const Capsule& capsule, float* t);

// The ray against a sphere: the entry distance in [0, max_t] (0 from inside), as RayCapsule.
bool RaySphere(const glm::vec3& origin, const glm::vec3& direction, float max_t,
               const glm::vec3& center, float radius, float* t);

}  // namespace posecast::anim
