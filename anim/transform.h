// Local joint transform (translation, rotation, scale) and the math shared by every stage.
// Convention everywhere in posecast: GLM column vectors, p' = M * p.
#pragma once

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace posecast::anim {

// A joint's local transform relative to its parent: M = T * R * S (glTF order).
// rotation is a unit quaternion. GLM 0.9.9 stores it x, y, z, w in memory but its constructor
// takes glm::quat(w, x, y, z); glTF stores x, y, z, w.
struct Transform {
  glm::vec3 translation{0.0f};
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};
  glm::vec3 scale{1.0f};
};

// T * R * S as a 4x4 matrix.
glm::mat4 ToMatrix(const Transform& t);

// Rotations in skeletons and clips are unit quaternions up to this much error in the squared
// length (importers renormalise; Validate() rejects anything further off, and non-finite values).
inline constexpr float kUnitRotationTolerance = 1e-3f;
bool IsUnitRotation(const glm::quat& q);

}  // namespace posecast::anim
