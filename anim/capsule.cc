#include "anim/capsule.h"

#include <algorithm>
#include <cmath>

namespace posecast::anim {
namespace {

bool Finite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

glm::vec3 BindPosition(const glm::mat4& inverse_bind) {
  return glm::vec3(glm::inverse(inverse_bind)[3]);
}

// The joint whose influence on vertex v is the largest (ties to the lower index), or -1.
int DominantJoint(const CapsuleJob& job, size_t v) {
  int best = -1;
  float best_w = 0.0f;
  for (int k = 0; k < 4; ++k) {
    const float w = job.vertex_weights[v][k];
    const int j = job.vertex_joints[v][k];
    if (!(w > 0.0f) || j >= static_cast<int>(job.capsules.size())) continue;
    if (w > best_w || (w == best_w && j < best)) {
      best = j;
      best_w = w;
    }
  }
  return best;
}

// The largest distance of joint j's vertices from [a, b]; -1 when j has none.
float Radius(const CapsuleJob& job, int j, const glm::vec3& a, const glm::vec3& b) {
  float r = -1.0f;
  for (size_t v = 0; v < job.positions.size(); ++v) {
    if (DominantJoint(job, v) == j) r = std::max(r, PointSegmentDistance(job.positions[v], a, b));
  }
  return r;
}

Capsule LeafCapsule(const CapsuleJob& job, int j, const glm::vec3& p, const glm::vec3& axis) {
  float lo = INFINITY, hi = -INFINITY, off_axis = 0.0f;
  for (size_t v = 0; v < job.positions.size(); ++v) {
    if (DominantJoint(job, v) != j) continue;
    const glm::vec3 d = job.positions[v] - p;
    const float t = glm::dot(d, axis);
    lo = std::min(lo, t);
    hi = std::max(hi, t);
    off_axis = std::max(off_axis, glm::length(d - t * axis));
  }
  Capsule c;
  if (!(lo <= hi)) return c;
  const float pull = std::min(off_axis, 0.5f * (hi - lo));
  c.a = p + (lo + pull) * axis;
  c.b = p + (hi - pull) * axis;
  c.radius = std::max(0.0f, Radius(job, j, c.a, c.b));
  return c;
}

}  // namespace

float PointSegmentDistance(const glm::vec3& p, const glm::vec3& a, const glm::vec3& b) {
  const glm::vec3 ab = b - a;
  const float len2 = glm::dot(ab, ab);
  const float t = len2 > 0.0f ? std::clamp(glm::dot(p - a, ab) / len2, 0.0f, 1.0f) : 0.0f;
  return glm::length(p - (a + t * ab));
}

bool CapsuleJob::Validate() const {
  const size_t n = capsules.size();
  if (joint_parents.size() != n || inverse_binds.size() != n) return false;
  for (size_t j = 0; j < n; ++j) {
    const int parent = joint_parents[j];
    if (parent < -1 || parent >= static_cast<int>(n) || parent == static_cast<int>(j)) return false;
    for (int c = 0; c < 4; ++c) {
      if (!Finite(glm::vec3(inverse_binds[j][c])) || !std::isfinite(inverse_binds[j][c][3])) {
        return false;
      }
    }
  }
  if (vertex_joints.size() != positions.size() || vertex_weights.size() != positions.size()) {
    return false;
  }
  return std::all_of(positions.begin(), positions.end(), Finite);
}

bool CapsuleJob::Run() const {
  if (!Validate()) return false;
  const int n = static_cast<int>(capsules.size());
  for (int j = 0; j < n; ++j) {
    const glm::vec3 p = BindPosition(inverse_binds[static_cast<size_t>(j)]);
    Capsule best;
    best.a = best.b = p;
    float best_r = -1.0f;
    for (int c = 0; c < n; ++c) {
      if (joint_parents[static_cast<size_t>(c)] != j) continue;
      const glm::vec3 q = BindPosition(inverse_binds[static_cast<size_t>(c)]);
      if (!(glm::length(q - p) > 1e-6f)) continue;
      const float r = Radius(*this, j, p, q);
      if (r >= 0.0f && (best_r < 0.0f || r < best_r)) {
        best_r = r;
        best.b = q;
      }
    }
    if (best_r >= 0.0f) {
      best.radius = best_r;
    } else {
      // A leaf (or a joint whose children all sit on it): along the bind frame's +Y.
      const glm::mat4 bind = glm::inverse(inverse_binds[static_cast<size_t>(j)]);
      glm::vec3 axis(bind[1]);
      const float len = glm::length(axis);
      axis = len > 1e-12f ? axis / len : glm::vec3(0.0f, 1.0f, 0.0f);
      best = LeafCapsule(*this, j, p, axis);
      if (best.radius == 0.0f) best.a = best.b = p;
    }
    capsules[static_cast<size_t>(j)] = best;
  }
  return true;
}

bool RaySphere(const glm::vec3& origin, const glm::vec3& direction, float max_t,
               const glm::vec3& center, float radius, float* t) {
  if (!(radius > 0.0f)) return false;
  const glm::vec3 oc = origin - center;
  const float c = glm::dot(oc, oc) - radius * radius;
  if (c <= 0.0f) {
    *t = 0.0f;
    return true;
  }
  const float b = glm::dot(oc, direction);
  if (b >= 0.0f) return false;  // outside and moving away
  const float h = b * b - c;
  if (h < 0.0f) return false;
  const float hit = -b - std::sqrt(h);
  if (hit > max_t) return false;
  *t = std::max(0.0f, hit);
  return true;
}

bool RayCapsule(const glm::vec3& origin, const glm::vec3& direction, float max_t,
                const Capsule& capsule, float* t) {
  const float r = capsule.radius;
  if (!(r > 0.0f)) return false;
  if (PointSegmentDistance(origin, capsule.a, capsule.b) <= r) {
    *t = 0.0f;
    return true;
  }
  // The capsule is the union of its lateral cylinder and its end spheres (the cylinder's flat
  // ends lie inside the spheres), so the first hit is the earliest first hit of the three.
  float best = INFINITY, hit = 0.0f;
  if (RaySphere(origin, direction, max_t, capsule.a, r, &hit)) best = std::min(best, hit);
  if (RaySphere(origin, direction, max_t, capsule.b, r, &hit)) best = std::min(best, hit);
  const glm::vec3 ba = capsule.b - capsule.a, oa = origin - capsule.a;
  const float baba = glm::dot(ba, ba), bard = glm::dot(ba, direction);
  const float qa = baba - bard * bard;  // baba * |direction's part across the axis|^2
  if (baba > 0.0f && qa > 1e-12f * baba) {
    const float baoa = glm::dot(ba, oa);
    const float qb = baba * glm::dot(direction, oa) - baoa * bard;
    const float qc = baba * glm::dot(oa, oa) - baoa * baoa - r * r * baba;
    const float h = qb * qb - qa * qc;
    if (h >= 0.0f) {
      const float tc = (-qb - std::sqrt(h)) / qa;
      const float y = baoa + tc * bard;  // along the axis, times |ba|
      if (tc >= 0.0f && y >= 0.0f && y <= baba) best = std::min(best, tc);
    }
  }
  if (!(best <= max_t)) return false;
  *t = best;
  return true;
}

}  // namespace posecast::anim
