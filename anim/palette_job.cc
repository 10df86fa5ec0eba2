#include "anim/palette_job.h"

#include <cmath>

#include "anim/affine.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace posecast::anim {
namespace {

// Inverse of the mesh node's world matrix; false when it is singular or not finite. Affine
// matrices (R t; 0 1) invert as (R^-1  -R^-1 t; 0 1), R^-1 from the cofactors; others go to glm.
bool MeshInverse(const glm::mat4& m, glm::mat4* inverse) {
  if (!IsAffine(m)) {
    const float det = glm::determinant(m);
    if (!std::isfinite(det) || det == 0.0f) return false;
    *inverse = glm::inverse(m);
    return true;
  }
  const glm::vec3 a(m[0]), b(m[1]), c(m[2]);
  const glm::vec3 bc = glm::cross(b, c), ca = glm::cross(c, a), ab = glm::cross(a, b);
  const float det = glm::dot(a, bc);
  if (!std::isfinite(det) || det == 0.0f) return false;
  const float k = 1.0f / det;
  // Rows of R^-1 are (b x c, c x a, a x b) / det.
  const glm::mat3 r(glm::vec3(bc.x, ca.x, ab.x) * k, glm::vec3(bc.y, ca.y, ab.y) * k,
                    glm::vec3(bc.z, ca.z, ab.z) * k);
  *inverse = glm::mat4(r);
  (*inverse)[3] = glm::vec4(-(r * glm::vec3(m[3])), 1.0f);
  return true;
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

#if defined(__SSE2__)
// The SSE2 forms of IsAffine, Multiply and MultiplyAffine on matrices held as four columns:
// the same comparisons and the same sums in the same order, so the same bits.
struct Columns {
  __m128 c[4];
};

inline Columns Load(const glm::mat4& m) {
  return {
      {_mm_loadu_ps(&m[0].x), _mm_loadu_ps(&m[1].x), _mm_loadu_ps(&m[2].x), _mm_loadu_ps(&m[3].x)}};
}

inline bool IsAffine(const Columns& m) {
  const __m128 zw01 = _mm_unpackhi_ps(m.c[0], m.c[1]);  // c0.z c1.z c0.w c1.w
  const __m128 zw23 = _mm_unpackhi_ps(m.c[2], m.c[3]);  // c2.z c3.z c2.w c3.w
  const __m128 last_row = _mm_movehl_ps(zw23, zw01);    // c0.w c1.w c2.w c3.w
  return _mm_movemask_ps(_mm_cmpeq_ps(last_row, _mm_setr_ps(0.0f, 0.0f, 0.0f, 1.0f))) == 0xF;
}

// a * b; with an affine b its last row is not multiplied (MultiplyAffine), else Multiply.
inline Columns Product(const Columns& a, const Columns& b) {
  const bool affine = IsAffine(b);
  Columns out;
  for (int i = 0; i < 4; ++i) {
    const __m128 col = b.c[i];
    __m128 r = _mm_add_ps(_mm_mul_ps(a.c[0], simd::Broadcast<0>(col)),
                          _mm_mul_ps(a.c[1], simd::Broadcast<1>(col)));
    r = _mm_add_ps(r, _mm_mul_ps(a.c[2], simd::Broadcast<2>(col)));
    if (!affine) {
      r = _mm_add_ps(r, _mm_mul_ps(a.c[3], simd::Broadcast<3>(col)));
    } else if (i == 3) {
      r = _mm_add_ps(r, a.c[3]);
    }
    out.c[i] = r;
  }
  return out;
}

inline void Store(const Columns& m, glm::mat4& out) {
  for (int i = 0; i < 4; ++i) _mm_storeu_ps(&out[i].x, m.c[i]);
}
#else
inline glm::mat4 Product(const glm::mat4& a, const glm::mat4& b) {
  return IsAffine(b) ? MultiplyAffine(a, b) : Multiply(a, b);
}
#endif

bool ValidSizes(const PaletteJob& job) {
  if (job.skeleton == nullptr) return false;
  bool valid = job.models.size() == static_cast<size_t>(job.skeleton->num_slots());
  valid &= job.palette.size() == static_cast<size_t>(job.skeleton->num_joints());
  valid &= job.normals.empty() || job.normals.size() == job.palette.size();
  return valid;
}

}  // namespace

bool PaletteJob::Validate() const {
  if (!ValidSizes(*this)) return false;
  glm::mat4 unused;
  return skeleton->mesh_slot == kNoParent ||
         MeshInverse(models[static_cast<size_t>(skeleton->mesh_slot)], &unused);
}

bool PaletteJob::Run() const {
  if (!ValidSizes(*this)) return false;
  const int16_t* joint_slots = skeleton->joint_slots.data();
  const glm::mat4* inverse_binds = skeleton->inverse_binds.data();
  const size_t joints = palette.size();
  const int mesh_slot = skeleton->mesh_slot;
  const bool mesh_at_origin =
      mesh_slot == kNoParent || IsIdentity(models[static_cast<size_t>(mesh_slot)]);
  glm::mat4 mesh_inverse(1.0f);
  if (!mesh_at_origin && !MeshInverse(models[static_cast<size_t>(mesh_slot)], &mesh_inverse)) {
    return false;
  }
#if defined(__SSE2__)
  const Columns inverse = Load(mesh_inverse);
  const glm::mat4* model_of = models.data();  // locals: stores through float* cannot move them
  glm::mat4* out = palette.data();
  for (size_t j = 0; j < joints; ++j) {
    const Columns model = Load(model_of[joint_slots[j]]);
    const Columns relative = mesh_at_origin ? model : Product(inverse, model);
    Store(Product(relative, Load(inverse_binds[j])), out[j]);
  }
#else
  for (size_t j = 0; j < joints; ++j) {
    const glm::mat4& model = models[static_cast<size_t>(joint_slots[j])];
    palette[j] = Product(mesh_at_origin ? model : Product(mesh_inverse, model), inverse_binds[j]);
  }
#endif
  if (!normals.empty()) {
    for (size_t j = 0; j < joints; ++j) normals[j] = NormalMatrix(palette[j]);
  }
  return true;
}

}  // namespace posecast::anim
