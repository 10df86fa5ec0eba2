// Blend-space weights: 1D (linear between the two neighbouring samples) and 2D freeform
// (barycentric on a Delaunay triangulation of the samples; outside the hull the point is
// projected onto the nearest hull edge). Weights are non-negative and sum to 1.
#pragma once

#include <array>
#include <span>
#include <vector>

namespace posecast::graph {

struct Point2 {
  float x = 0.0f;
  float y = 0.0f;
};

// positions sorted strictly increasing. Writes one weight per sample (at most two non-zero).
void Blend1DWeights(std::span<const float> positions, float x, std::span<float> weights);

// Delaunay triangulation (brute force, fine for the few samples a blend space has). Returns no
// triangles when fewer than 3 points or all collinear. Cocircular ties are broken by keeping the
// first non-overlapping triangle in index order, so the result is deterministic.
std::vector<std::array<int, 3>> Triangulate(std::span<const Point2> points);

// Writes one weight per point (at most three non-zero). triangles from Triangulate (non-empty).
void Blend2DWeights(std::span<const Point2> points, std::span<const std::array<int, 3>> triangles,
                    Point2 p, std::span<float> weights);

}  // namespace posecast::graph
