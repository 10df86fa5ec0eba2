// Reproduces the fast slerp's coefficients (anim/slerp.h, slerp_detail::kFit):
//   build/tests/anim/slerp_fit_tool
// fits F(y, s) = sin(u θ) / (u sin θ), y = 1 - cos θ in [0, 1] (θ in [0, π/2]), s = u² in [0, 1],
// as 1 + Σ_{i=1..7} y^i Σ_{j=0..4} c[i-1][j] s^j by least squares in long double on a Chebyshev
// grid, the error weighted by u (it is u F that multiplies a quaternion), then reweighted towards
// minimax (Lawson's iteration). Prints the table as C++ and the largest error of u F on the grid;
// the angular error of the resulting slerp is asserted by tests/anim/slerp_test.cc.
#include <cmath>
#include <cstdio>
#include <utility>
#include <vector>

namespace {

using LD = long double;
constexpr int kY = 7;  // powers of y: 1..kY
constexpr int kS = 4;  // powers of s: 0..kS
constexpr int kUnknowns = kY * (kS + 1);
constexpr LD kPi = 3.141592653589793238462643383279502884L;

LD F(LD y, LD u) {
  const LD theta = std::acos(1 - y);
  if (theta < 1e-12L) return 1;
  if (u < 1e-12L) return theta / std::sin(theta);
  return std::sin(u * theta) / (u * std::sin(theta));
}

struct Point {
  LD y, u, f, weight;
};

// Basis values y^i s^j for i = 1..kY, j = 0..kS.
void Basis(LD y, LD s, LD* phi) {
  int k = 0;
  LD yi = y;
  for (int i = 1; i <= kY; ++i, yi *= y) {
    LD sj = 1;
    for (int j = 0; j <= kS; ++j, sj *= s) phi[k++] = yi * sj;
  }
}

// Solves the normal equations A c = b (Gaussian elimination with partial pivoting).
std::vector<LD> Solve(std::vector<LD> a, std::vector<LD> b) {
  const int n = static_cast<int>(b.size());
  for (int col = 0; col < n; ++col) {
    int pivot = col;
    for (int r = col + 1; r < n; ++r) {
      if (std::fabs(a[r * n + col]) > std::fabs(a[pivot * n + col])) pivot = r;
    }
    for (int k = 0; k < n; ++k) std::swap(a[col * n + k], a[pivot * n + k]);
    std::swap(b[col], b[pivot]);
    for (int r = col + 1; r < n; ++r) {
      const LD f = a[r * n + col] / a[col * n + col];
      for (int k = col; k < n; ++k) a[r * n + k] -= f * a[col * n + k];
      b[r] -= f * b[col];
    }
  }
  std::vector<LD> c(n);
  for (int r = n - 1; r >= 0; --r) {
    LD sum = b[r];
    for (int k = r + 1; k < n; ++k) sum -= a[r * n + k] * c[k];
    c[r] = sum / a[r * n + r];
  }
  return c;
}

}  // namespace

int main() {
  std::vector<LD> ys = {0, 1}, us = {0, 1};
  for (int i = 0; i < 80; ++i) ys.push_back(0.5L - 0.5L * std::cos(kPi * (i + 0.5L) / 80));
  for (int i = 0; i < 60; ++i) us.push_back(0.5L - 0.5L * std::cos(kPi * (i + 0.5L) / 60));
  std::vector<Point> points;
  for (LD y : ys) {
    for (LD u : us) points.push_back({y, u, F(y, u), 1});
  }
  std::vector<LD> c(kUnknowns);
  LD worst = 0;
  LD phi[kUnknowns];
  for (int iteration = 0; iteration < 80; ++iteration) {
    std::vector<LD> a(kUnknowns * kUnknowns, 0), b(kUnknowns, 0);
    for (const Point& p : points) {
      const LD w = p.weight * (p.u * p.u + 1e-4L);
      Basis(p.y, p.u * p.u, phi);
      for (int r = 0; r < kUnknowns; ++r) {
        b[r] += w * phi[r] * (p.f - 1);
        for (int k = 0; k < kUnknowns; ++k) a[r * kUnknowns + k] += w * phi[r] * phi[k];
      }
    }
    c = Solve(a, b);
    worst = 0;
    LD total = 0;
    for (Point& p : points) {
      Basis(p.y, p.u * p.u, phi);
      LD v = 1;
      for (int k = 0; k < kUnknowns; ++k) v += c[k] * phi[k];
      const LD error = std::fabs((v - p.f) * p.u);
      worst = std::max(worst, error);
      p.weight *= error + 1e-30L;
      total += p.weight;
    }
    for (Point& p : points) p.weight /= total;
  }
  std::printf("inline constexpr float kFit[SlerpPolynomial::kDegree][5] = {\n");
  for (int i = 0; i < kY; ++i) {
    std::printf("    {");
    for (int j = 0; j <= kS; ++j) {
      std::printf("%.9ef%s", static_cast<double>(static_cast<float>(c[i * (kS + 1) + j])),
                  j < kS ? ", " : "");
    }
    std::printf("},\n");
  }
  std::printf("};\n// largest |u (fit - F)| on the grid: %.3Le\n", worst);
  return 0;
}
