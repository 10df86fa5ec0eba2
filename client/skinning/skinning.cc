#include "client/skinning/skinning.h"

#include <algorithm>
#include <cmath>

namespace posecast::skinning {
namespace {

bool FiniteMatrix(const glm::mat4& m) {
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) {
      if (!std::isfinite(m[c][r])) return false;
    }
  }
  return true;
}

glm::mat3 Cofactor(const glm::mat3& a) {
  // Columns of the cofactor matrix are cross products of a's columns.
  return glm::mat3(glm::cross(a[1], a[2]), glm::cross(a[2], a[0]), glm::cross(a[0], a[1]));
}

glm::vec3 Rotate(const glm::quat& q, const glm::vec3& v) {
  const glm::vec3 u(q.x, q.y, q.z);
  const glm::vec3 t = 2.0f * glm::cross(u, v);
  return v + q.w * t + glm::cross(u, t);
}

}  // namespace

void SkinningScratch::Resize(int num_joints) {
  const size_t n = static_cast<size_t>(num_joints < 0 ? 0 : num_joints);
  normal_matrices.resize(n);
  real.resize(n);
  dual.resize(n);
  stretch.resize(n);
  stretch_normal.resize(n);
}

glm::mat3 NormalMatrix(const glm::mat4& m) {
  const glm::mat3 a(m);
  const float det = glm::determinant(a);
  const glm::mat3 cof = Cofactor(a);  // inverse-transpose = cofactor / det
  if (!(std::fabs(det) > 1e-30f) || !std::isfinite(det)) return cof;
  return cof * (1.0f / det);
}

void PolarDecompose(const glm::mat3& a, glm::quat* rotation, glm::mat3* stretch) {
  const float det = glm::determinant(a);
  glm::mat3 r = a;
  if (std::fabs(det) > 1e-30f && std::isfinite(det)) {
    // Newton iteration r <- (r + r^-T) / 2 converges quadratically to the orthogonal factor.
    for (int i = 0; i < 32; ++i) {
      const glm::mat3 next = 0.5f * (r + glm::transpose(glm::inverse(r)));
      float change = 0.0f;
      for (int c = 0; c < 3; ++c) change = std::max(change, glm::length(next[c] - r[c]));
      r = next;
      if (change < 1e-7f) break;
    }
    if (det < 0.0f) r = -r;  // -R is proper when R is a reflection (3x3)
  } else {
    glm::vec3 x = glm::length(a[0]) > 0.0f ? glm::normalize(a[0]) : glm::vec3(1, 0, 0);
    glm::vec3 y = a[1] - glm::dot(a[1], x) * x;
    y = glm::length(y) > 1e-12f ? glm::normalize(y)
                                : glm::normalize(glm::cross(x, std::fabs(x.x) < 0.9f ? glm::vec3(1, 0, 0)
                                                                                     : glm::vec3(0, 1, 0)));
    r = glm::mat3(x, y, glm::cross(x, y));
  }
  *rotation = glm::normalize(glm::quat_cast(r));
  // Stretch from the normalised quaternion's matrix so rotation * stretch == a as exactly as
  // float allows.
  *stretch = glm::transpose(glm::mat3_cast(*rotation)) * a;
}

std::string SkinningJob::Validate() const {
  if (mesh == nullptr) return "no mesh";
  if (scratch == nullptr) return "no scratch";
  if (static_cast<int>(palette.size()) < mesh->min_palette_size()) {
    return "palette has " + std::to_string(palette.size()) + " joints, mesh needs " +
           std::to_string(mesh->min_palette_size());
  }
  if (scratch->size() != static_cast<int>(palette.size())) return "scratch not sized for the palette";
  if (!morph_weights.empty() && static_cast<int>(morph_weights.size()) != mesh->num_targets) {
    return "morph weights: " + std::to_string(morph_weights.size()) + " given, mesh has " +
           std::to_string(mesh->num_targets) + " targets";
  }
  const size_t n = static_cast<size_t>(mesh->num_vertices());
  if (positions.size() != n) return "positions output size differs from the vertex count";
  if (!normals.empty() && (normals.size() != n || mesh->normals.size() != n)) {
    return "normals output needs mesh normals and one entry per vertex";
  }
  for (const glm::mat4& m : palette) {
    if (!FiniteMatrix(m)) return "palette matrix not finite";
  }
  for (float w : morph_weights) {
    if (!std::isfinite(w)) return "morph weight not finite";
  }
  return {};
}

bool SkinningJob::Run() const {
  if (!Validate().empty()) return false;
  const SkinMesh& m = *mesh;
  const size_t n = static_cast<size_t>(m.num_vertices());
  const size_t sets = static_cast<size_t>(m.num_sets);
  const bool want_normals = !normals.empty();
  const bool dq = method == Method::kDualQuaternion;

  for (size_t j = 0; j < palette.size(); ++j) {
    if (dq) {
      glm::quat q;
      PolarDecompose(glm::mat3(palette[j]), &q, &scratch->stretch[j]);
      const glm::vec3 t(palette[j][3]);
      scratch->real[j] = q;
      scratch->dual[j] = 0.5f * (glm::quat(0.0f, t.x, t.y, t.z) * q);
      if (want_normals) scratch->stretch_normal[j] = NormalMatrix(glm::mat4(scratch->stretch[j]));
    } else if (want_normals) {
      scratch->normal_matrices[j] = NormalMatrix(palette[j]);
    }
  }

  for (size_t v = 0; v < n; ++v) {
    glm::vec3 p = m.positions[v];
    glm::vec3 nrm = want_normals ? m.normals[v] : glm::vec3(0.0f);
    for (size_t t = 0; t < morph_weights.size(); ++t) {
      const float w = morph_weights[t];
      if (w == 0.0f) continue;
      p += w * m.target_positions[t * n + v];
      if (want_normals) nrm += w * m.target_normals[t * n + v];
    }
    if (sets == 0) {  // unskinned mesh: the palette does not apply
      positions[v] = p;
      if (want_normals) normals[v] = glm::length(nrm) > 0.0f ? glm::normalize(nrm) : nrm;
      continue;
    }
    if (!dq) {
      glm::vec3 sum(0.0f), nsum(0.0f);
      for (size_t s = 0; s < sets; ++s) {
        const std::array<uint32_t, 4>& js = m.joints[v * sets + s];
        const glm::vec4& ws = m.weights[v * sets + s];
        for (int k = 0; k < 4; ++k) {
          if (ws[k] == 0.0f) continue;
          sum += ws[k] * glm::vec3(palette[js[k]] * glm::vec4(p, 1.0f));
          if (want_normals) nsum += ws[k] * (scratch->normal_matrices[js[k]] * nrm);
        }
      }
      positions[v] = sum;
      if (want_normals) normals[v] = glm::length(nsum) > 0.0f ? glm::normalize(nsum) : nsum;
      continue;
    }
    // Dual quaternions: blend in the hemisphere of the first influence (antipodality).
    glm::quat real(0.0f, 0.0f, 0.0f, 0.0f), dual(0.0f, 0.0f, 0.0f, 0.0f);
    glm::mat3 stretch(0.0f), stretch_normal(0.0f);
    bool have_pivot = false;
    glm::quat pivot;
    for (size_t s = 0; s < sets; ++s) {
      const std::array<uint32_t, 4>& js = m.joints[v * sets + s];
      const glm::vec4& ws = m.weights[v * sets + s];
      for (int k = 0; k < 4; ++k) {
        if (ws[k] == 0.0f) continue;
        const uint32_t j = js[k];
        float w = ws[k];
        if (!have_pivot) {
          pivot = scratch->real[j];
          have_pivot = true;
        }
        stretch += ws[k] * scratch->stretch[j];
        if (want_normals) stretch_normal += ws[k] * scratch->stretch_normal[j];
        if (glm::dot(pivot, scratch->real[j]) < 0.0f) w = -w;
        real = real + w * scratch->real[j];
        dual = dual + w * scratch->dual[j];
      }
    }
    const float len = glm::length(real);
    if (!(len > 1e-12f)) {  // no influence, or opposite rotations cancelled: keep the bind pose
      positions[v] = p;
      if (want_normals) normals[v] = glm::length(nrm) > 0.0f ? glm::normalize(nrm) : nrm;
      continue;
    }
    real = real * (1.0f / len);
    dual = dual * (1.0f / len);
    const glm::quat tq = 2.0f * (dual * glm::conjugate(real));
    positions[v] = Rotate(real, stretch * p) + glm::vec3(tq.x, tq.y, tq.z);
    if (want_normals) {
      const glm::vec3 rn = Rotate(real, stretch_normal * nrm);
      normals[v] = glm::length(rn) > 0.0f ? glm::normalize(rn) : rn;
    }
  }
  return true;
}

}  // namespace posecast::skinning
