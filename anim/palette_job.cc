#include "anim/palette_job.h"

#include <cmath>

#include "anim/affine.h"

namespace posecast::anim {
namespace {

bool IsAffine(const glm::mat4& m) {
  return m[0][3] == 0.0f && m[1][3] == 0.0f && m[2][3] == 0.0f && m[3][3] == 1.0f;
}

// Inverse of an affine matrix: (R t; 0 1)^-1 = (R^-1  -R^-1 t; 0 1); general matrices go to glm.
glm::mat4 Inverse(const glm::mat4& m) {
  if (!IsAffine(m)) return glm::inverse(m);
  const glm::mat3 r_inverse = glm::inverse(glm::mat3(m));
  glm::mat4 out(r_inverse);
  out[3] = glm::vec4(-(r_inverse * glm::vec3(m[3])), 1.0f);
  return out;
}

// transpose(inverse(m)) = cofactor(m) / det(m); with columns a, b, c the cofactor matrix has
// columns b x c, c x a, a x b. A singular m keeps the unscaled cofactor matrix, which still maps
// normals to the right directions where they are defined (renderers renormalise anyway).
glm::mat3 NormalMatrix(const glm::mat4& m) {
  const glm::vec3 a(m[0]);
  const glm::vec3 b(m[1]);
  const glm::vec3 c(m[2]);
  const glm::vec3 bc = glm::cross(b, c);
  const glm::mat3 cofactor(bc, glm::cross(c, a), glm::cross(a, b));
  const float det = glm::dot(a, bc);
  return det != 0.0f ? cofactor * (1.0f / det) : cofactor;
}

bool IsIdentity(const glm::mat4& m) { return m == glm::mat4(1.0f); }

}  // namespace

bool PaletteJob::Validate() const {
  if (skeleton == nullptr) return false;
  bool valid = models.size() == static_cast<size_t>(skeleton->num_slots());
  valid &= palette.size() == static_cast<size_t>(skeleton->num_joints());
  valid &= normals.empty() || normals.size() == palette.size();
  if (valid && skeleton->mesh_slot != kNoParent) {
    const float det = glm::determinant(models[static_cast<size_t>(skeleton->mesh_slot)]);
    valid &= std::isfinite(det) && det != 0.0f;
  }
  return valid;
}

bool PaletteJob::Run() const {
  if (!Validate()) return false;
  const int16_t* joint_slots = skeleton->joint_slots.data();
  const glm::mat4* inverse_binds = skeleton->inverse_binds.data();
  const size_t joints = palette.size();
  const int mesh_slot = skeleton->mesh_slot;
  const bool mesh_at_origin =
      mesh_slot == kNoParent || IsIdentity(models[static_cast<size_t>(mesh_slot)]);
  if (mesh_at_origin) {
    for (size_t j = 0; j < joints; ++j) {
      palette[j] = Multiply(models[static_cast<size_t>(joint_slots[j])], inverse_binds[j]);
    }
  } else {
    const glm::mat4 mesh_inverse = Inverse(models[static_cast<size_t>(mesh_slot)]);
    for (size_t j = 0; j < joints; ++j) {
      palette[j] = Multiply(Multiply(mesh_inverse, models[static_cast<size_t>(joint_slots[j])]),
                            inverse_binds[j]);
    }
  }
  if (!normals.empty()) {
    for (size_t j = 0; j < joints; ++j) normals[j] = NormalMatrix(palette[j]);
  }
  return true;
}

}  // namespace posecast::anim
