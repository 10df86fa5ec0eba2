// The fast slerp (anim/slerp.h, SlerpFast) against exact slerp in long double over the whole input
// range -- near-identical, near-opposite (cos θ around 0, where the short way flips), every u --
// and its four-wide form (anim/interpolate.h) against the one-slot form, bit for bit.
#include "anim/slerp.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "anim/interpolate.h"

namespace posecast::anim {
namespace {

using LD = long double;

// Exact slerp the short way in long double. The hemisphere follows the float dot product summed
// as SlerpFast sums it: at cos θ within rounding of 0 both ways are equally short, and the two
// arithmetics must agree on which one is taken.
void ExactSlerp(const float a[4], const float b[4], float u, LD out[4]) {
  const float fd = (a[0] * b[0] + a[2] * b[2]) + (a[1] * b[1] + a[3] * b[3]);
  LD d = 0;
  for (int c = 0; c < 4; ++c) d += static_cast<LD>(a[c]) * b[c];
  const LD sign = fd < 0.0f ? -1 : 1;
  d = std::min<LD>(d * sign, 1);
  const LD theta = std::acos(d);
  LD wa = 1 - u, wb = u;
  if (theta > 1e-12L) {
    wa = std::sin((1 - static_cast<LD>(u)) * theta) / std::sin(theta);
    wb = std::sin(static_cast<LD>(u) * theta) / std::sin(theta);
  }
  for (int c = 0; c < 4; ++c) out[c] = wa * a[c] + sign * wb * b[c];
}

// Angle of the rotation taking q to e (radians of rotation, so twice the quaternion angle),
// both normalised, computed from the wedge product for accuracy at small angles.
LD RotationAngle(const float q[4], const LD e[4]) {
  LD nq = 0, ne = 0, dot = 0;
  for (int c = 0; c < 4; ++c) {
    nq += static_cast<LD>(q[c]) * q[c];
    ne += e[c] * e[c];
  }
  LD qn[4], en[4];
  for (int c = 0; c < 4; ++c) {
    qn[c] = q[c] / std::sqrt(nq);
    en[c] = e[c] / std::sqrt(ne);
    dot += qn[c] * en[c];
  }
  LD wedge = 0;
  for (int i = 0; i < 4; ++i) {
    for (int j = i + 1; j < 4; ++j) {
      const LD m = qn[i] * en[j] - qn[j] * en[i];
      wedge += m * m;
    }
  }
  return 2 * std::atan2(std::sqrt(wedge), std::fabs(dot));
}

struct Pair {
  float a[4];
  float b[4];
};

// a random unit quaternion, and b at quaternion angle theta from it in a random direction.
Pair MakePair(std::mt19937_64& rng, double theta) {
  std::normal_distribution<double> normal;
  double a[4], p[4], na = 0, dp = 0, np = 0;
  for (double& c : a) {
    c = normal(rng);
    na += c * c;
  }
  for (double& c : a) c /= std::sqrt(na);
  for (double& c : p) c = normal(rng);
  for (int c = 0; c < 4; ++c) dp += p[c] * a[c];
  for (int c = 0; c < 4; ++c) {
    p[c] -= dp * a[c];
    np += p[c] * p[c];
  }
  Pair pair;
  double nb = 0, b[4];
  for (int c = 0; c < 4; ++c) {
    b[c] = a[c] * std::cos(theta) + p[c] / std::sqrt(np) * std::sin(theta);
    nb += b[c] * b[c];
  }
  for (int c = 0; c < 4; ++c) {
    pair.a[c] = static_cast<float>(a[c]);
    pair.b[c] = static_cast<float>(b[c] / std::sqrt(nb));
  }
  return pair;
}

struct Worst {
  LD angle = 0;
  LD norm = 0;
  double theta = 0;
  float u = 0;
  void Add(const Pair& pair, float u_value, double theta_value) {
    float q[4];
    LD e[4];
    SlerpFast(pair.a, pair.b, MakeSlerpPolynomial(u_value), q);
    ExactSlerp(pair.a, pair.b, u_value, e);
    const LD angle_error = RotationAngle(q, e);
    LD n = 0;
    for (float c : q) n += static_cast<LD>(c) * c;
    norm = std::max(norm, std::fabs(std::sqrt(n) - 1));
    if (angle_error > angle) {
      angle = angle_error;
      theta = theta_value;
      u = u_value;
    }
  }
};

// The whole input range: quaternion angles θ from 0 to π (b on either hemisphere of a, so the
// short way flips at π/2), dense near 0 (near-identical) and near π/2 (near-opposite
// rotations), u on a grid with both endpoints.
TEST(FastSlerp, AngularErrorWithinItsBoundOverTheWholeRange) {
  std::mt19937_64 rng(21);
  std::vector<double> thetas;
  constexpr double kPi = 3.14159265358979323846;
  for (int i = 0; i <= 400; ++i) thetas.push_back(kPi * i / 400.0);
  for (int e = 1; e <= 8; ++e) {
    const double small = std::pow(10.0, -e);
    thetas.insert(thetas.end(), {small, kPi - small, kPi / 2 - small, kPi / 2 + small});
  }
  Worst worst;
  for (double theta : thetas) {
    for (int trial = 0; trial < 8; ++trial) {
      const Pair pair = MakePair(rng, theta);
      for (int k = 0; k <= 64; ++k) worst.Add(pair, static_cast<float>(k) / 64.0f, theta);
      std::uniform_real_distribution<float> unit(0.0f, 1.0f);
      worst.Add(pair, unit(rng), theta);
    }
  }
  // Random pairs and weights.
  std::uniform_real_distribution<double> angle(0.0, kPi);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  for (int i = 0; i < 200000; ++i) {
    const double theta = angle(rng);
    worst.Add(MakePair(rng, theta), unit(rng), theta);
  }
  std::printf(
      "fast slerp: max rotation error %.3Lg rad (quaternion angle %.4f, u %.4f), max "
      "| |q| - 1 | %.3Lg\n",
      worst.angle, worst.theta, worst.u, worst.norm);
  EXPECT_LE(worst.angle, kFastSlerpMaxError);
  EXPECT_LE(worst.angle, 1e-5L);  // the project's bound for any slerp approximation
  EXPECT_LE(worst.norm, 1e-6L);
}

TEST(FastSlerp, AgreesWithTheExactSlerpOfTheJobs) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> angle(0.0, 3.14159265358979);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  for (int i = 0; i < 20000; ++i) {
    const Pair pair = MakePair(rng, angle(rng));
    const float u = unit(rng);
    const glm::quat a(pair.a[3], pair.a[0], pair.a[1], pair.a[2]);
    const glm::quat b(pair.b[3], pair.b[0], pair.b[1], pair.b[2]);
    const glm::quat fast = SlerpFast(a, b, u);
    const glm::quat exact = SlerpShortWay(a, b, u);
    const float q[4] = {fast.x, fast.y, fast.z, fast.w};
    const LD e[4] = {exact.x, exact.y, exact.z, exact.w};
    ASSERT_LE(RotationAngle(q, e), 2e-6L) << "u " << u;
  }
}

TEST(FastSlerp, EqualInputsAndEndpoints) {
  const float a[4] = {0.1f, -0.7f, 0.2f, 0.6782330f};
  const float b[4] = {0.5f, -0.5f, -0.5f, 0.5f};  // a·b > 0
  const float nb[4] = {-b[0], -b[1], -b[2], -b[3]};
  float q[4];
  for (float u : {0.0f, 0.25f, 0.5f, 1.0f}) {
    SlerpFast(a, a, MakeSlerpPolynomial(u), q);
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(q[c], a[c], 2e-7f) << u;
  }
  for (const float* end : {b, nb}) {
    SlerpFast(a, end, MakeSlerpPolynomial(0.0f), q);
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(q[c], a[c], 1e-6f);
    // The short way: -b is the same rotation as b and is reached on a's hemisphere, as b.
    SlerpFast(a, end, MakeSlerpPolynomial(1.0f), q);
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(q[c], b[c], 1e-6f);
  }
}

std::vector<Transform> RandomPose(std::mt19937_64& rng, size_t n) {
  std::normal_distribution<float> normal;
  std::vector<Transform> pose(n);
  for (Transform& t : pose) {
    t.translation = glm::vec3(normal(rng), normal(rng), normal(rng));
    t.rotation = glm::normalize(glm::quat(normal(rng), normal(rng), normal(rng), normal(rng)));
    t.scale = glm::vec3(1.0f + 0.1f * normal(rng), 1.0f, 0.5f + normal(rng) * 0.01f);
  }
  return pose;
}

bool SameBits(const Transform& a, const Transform& b) {
  return std::memcmp(&a, &b, sizeof(Transform)) == 0;
}

// Whatever the count (whole groups of four, a partial last group) and with the output aliasing
// an input, InterpolatePoses gives InterpolateSlot's bits.
TEST(InterpolatePoses, EqualsTheOneSlotFormBitForBit) {
  std::mt19937_64 rng(9);
  for (size_t n = 0; n <= 13; ++n) {
    const std::vector<Transform> a = RandomPose(rng, n), b = RandomPose(rng, n);
    for (float u : {0.0f, 0.35f, 0.5f, 0.9999f, 1.0f}) {
      const SlerpPolynomial p = MakeSlerpPolynomial(u);
      std::vector<Transform> expected(n);
      for (size_t i = 0; i < n; ++i) InterpolateSlot(a[i], b[i], u, p, expected[i]);
      std::vector<Transform> out(n);
      InterpolatePoses(a, b, u, out);
      std::vector<Transform> in_a = a, in_b = b;
      InterpolatePoses(in_a, b, u, in_a);  // out aliases a
      InterpolatePoses(a, in_b, u, in_b);  // out aliases b
      for (size_t i = 0; i < n; ++i) {
        ASSERT_TRUE(SameBits(out[i], expected[i])) << "n " << n << " slot " << i << " u " << u;
        ASSERT_TRUE(SameBits(in_a[i], expected[i])) << "n " << n << " slot " << i;
        ASSERT_TRUE(SameBits(in_b[i], expected[i])) << "n " << n << " slot " << i;
      }
    }
  }
}

TEST(InterpolatePoses, LerpsTranslationAndScaleAndKeepsEqualInputsExactly) {
  std::mt19937_64 rng(3);
  const std::vector<Transform> a = RandomPose(rng, 6), b = RandomPose(rng, 6);
  std::vector<Transform> out(6);
  InterpolatePoses(a, b, 0.25f, out);
  for (size_t i = 0; i < 6; ++i) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(out[i].translation[c],
                a[i].translation[c] + (b[i].translation[c] - a[i].translation[c]) * 0.25f);
      EXPECT_EQ(out[i].scale[c], a[i].scale[c] + (b[i].scale[c] - a[i].scale[c]) * 0.25f);
    }
  }
  InterpolatePoses(a, a, 0.7f, out);
  for (size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(out[i].translation, a[i].translation);
    EXPECT_EQ(out[i].scale, a[i].scale);
    EXPECT_NEAR(std::fabs(glm::dot(out[i].rotation, a[i].rotation)), 1.0f, 1e-6f);
  }
}

}  // namespace
}  // namespace posecast::anim
