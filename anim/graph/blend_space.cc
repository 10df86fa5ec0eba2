#include "anim/graph/blend_space.h"

#include <algorithm>
#include <cmath>

namespace posecast::graph {

void Blend1DWeights(std::span<const float> positions, float x, std::span<float> weights) {
  std::fill(weights.begin(), weights.end(), 0.0f);
  const size_t n = positions.size();
  if (n == 0) return;
  if (!(x > positions[0])) {  // also catches NaN
    weights[0] = 1.0f;
    return;
  }
  if (x >= positions[n - 1]) {
    weights[n - 1] = 1.0f;
    return;
  }
  size_t i = 0;
  while (i + 2 < n && x >= positions[i + 1]) ++i;
  const float t = (x - positions[i]) / (positions[i + 1] - positions[i]);
  weights[i] = 1.0f - t;
  weights[i + 1] = t;
}

namespace {

double Cross(Point2 o, Point2 a, Point2 b) {
  return (static_cast<double>(a.x) - o.x) * (static_cast<double>(b.y) - o.y) -
         (static_cast<double>(a.y) - o.y) * (static_cast<double>(b.x) - o.x);
}

// True when d lies strictly inside the circumcircle of counter-clockwise a, b, c.
bool InCircumcircle(Point2 a, Point2 b, Point2 c, Point2 d) {
  const double ax = a.x - d.x, ay = a.y - d.y;
  const double bx = b.x - d.x, by = b.y - d.y;
  const double cx = c.x - d.x, cy = c.y - d.y;
  const double det = (ax * ax + ay * ay) * (bx * cy - cx * by) -
                     (bx * bx + by * by) * (ax * cy - cx * ay) +
                     (cx * cx + cy * cy) * (ax * by - bx * ay);
  return det > 1e-9;
}

// Interiors overlap unless some edge of either triangle separates them (separating axis test).
bool Overlap(const std::array<Point2, 3>& t, const std::array<Point2, 3>& u) {
  auto separated_by = [](const std::array<Point2, 3>& a, const std::array<Point2, 3>& b) {
    for (int e = 0; e < 3; ++e) {
      const Point2 p = a[e], q = a[(e + 1) % 3], r = a[(e + 2) % 3];
      const double side = Cross(p, q, r);
      bool all_outside = true;
      for (const Point2& v : b) {
        if (Cross(p, q, v) * side > 1e-9) all_outside = false;
      }
      if (all_outside) return true;
    }
    return false;
  };
  return !separated_by(t, u) && !separated_by(u, t);
}

// Barycentric weights of p in triangle (a, b, c); false when p is outside (with tolerance).
bool Barycentric(Point2 a, Point2 b, Point2 c, Point2 p, float* w) {
  const double area = Cross(a, b, c);
  if (area == 0.0) return false;
  const double wa = Cross(p, b, c) / area;
  const double wb = Cross(a, p, c) / area;
  const double wc = 1.0 - wa - wb;
  constexpr double kTol = -1e-6;
  if (wa < kTol || wb < kTol || wc < kTol) return false;
  w[0] = static_cast<float>(std::max(0.0, wa));
  w[1] = static_cast<float>(std::max(0.0, wb));
  w[2] = static_cast<float>(std::max(0.0, wc));
  const float sum = w[0] + w[1] + w[2];
  w[0] /= sum;
  w[1] /= sum;
  w[2] /= sum;
  return true;
}

}  // namespace

std::vector<std::array<int, 3>> Triangulate(std::span<const Point2> points) {
  std::vector<std::array<int, 3>> result;
  std::vector<std::array<Point2, 3>> accepted;
  const int n = static_cast<int>(points.size());
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      for (int k = j + 1; k < n; ++k) {
        std::array<int, 3> tri{i, j, k};
        double area = Cross(points[i], points[j], points[k]);
        if (std::fabs(area) < 1e-9) continue;
        if (area < 0) std::swap(tri[1], tri[2]);
        const Point2 a = points[tri[0]], b = points[tri[1]], c = points[tri[2]];
        bool empty = true;
        for (int m = 0; m < n && empty; ++m) {
          if (m != i && m != j && m != k && InCircumcircle(a, b, c, points[m])) empty = false;
        }
        if (!empty) continue;
        const std::array<Point2, 3> corners{a, b, c};
        bool overlaps = false;
        for (const auto& other : accepted) overlaps = overlaps || Overlap(corners, other);
        if (overlaps) continue;
        accepted.push_back(corners);
        result.push_back(tri);
      }
    }
  }
  return result;
}

void Blend2DWeights(std::span<const Point2> points, std::span<const std::array<int, 3>> triangles,
                    Point2 p, std::span<float> weights) {
  std::fill(weights.begin(), weights.end(), 0.0f);
  if (triangles.empty()) return;
  if (!std::isfinite(p.x) || !std::isfinite(p.y)) p = points[triangles[0][0]];
  float w[3];
  for (const auto& t : triangles) {
    if (Barycentric(points[t[0]], points[t[1]], points[t[2]], p, w)) {
      for (int i = 0; i < 3; ++i) weights[t[i]] = w[i];
      return;
    }
  }
  // Outside the hull: nearest point over every triangle edge (interior edges are never nearer
  // than the hull), first minimum in a fixed order.
  double best = -1.0;
  int best_a = triangles[0][0], best_b = triangles[0][1];
  double best_t = 0.0;
  for (const auto& t : triangles) {
    for (int e = 0; e < 3; ++e) {
      const Point2 a = points[t[e]], b = points[t[(e + 1) % 3]];
      const double dx = static_cast<double>(b.x) - a.x, dy = static_cast<double>(b.y) - a.y;
      const double len2 = dx * dx + dy * dy;
      double s = len2 > 0.0 ? ((p.x - a.x) * dx + (p.y - a.y) * dy) / len2 : 0.0;
      s = std::clamp(s, 0.0, 1.0);
      const double qx = a.x + s * dx - p.x, qy = a.y + s * dy - p.y;
      const double d2 = qx * qx + qy * qy;
      if (best < 0.0 || d2 < best) {
        best = d2;
        best_a = t[e];
        best_b = t[(e + 1) % 3];
        best_t = s;
      }
    }
  }
  weights[best_a] += static_cast<float>(1.0 - best_t);
  weights[best_b] += static_cast<float>(best_t);
}

}  // namespace posecast::graph
