// TwoBoneIkJob: reach, straight pointing at unreachable targets, pole side, soft limit, weight,
// and finite results for degenerate chains.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "anim/transform.h"
#include "anim/two_bone_ik_job.h"

namespace posecast::anim {
namespace {

// A root-start-mid-end chain given as local transforms; model matrices are products.
struct Chain {
  Transform root, start, mid, end;
  glm::mat4 model_start, model_mid, model_end;

  void Update() {
    model_start = ToMatrix(root) * ToMatrix(start);
    model_mid = model_start * ToMatrix(mid);
    model_end = model_mid * ToMatrix(end);
  }
  glm::vec3 a() const { return glm::vec3(model_start[3]); }
  glm::vec3 b() const { return glm::vec3(model_mid[3]); }
  glm::vec3 c() const { return glm::vec3(model_end[3]); }
};

Chain MakeChain(float l1, float l2, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  auto random_rotation = [&] {
    return glm::normalize(glm::quat(u(rng), u(rng), u(rng), u(rng)) + glm::quat(0.1f, 0, 0, 0));
  };
  Chain chain;
  chain.root.translation = {u(rng), u(rng), u(rng)};
  chain.root.rotation = random_rotation();
  chain.start.rotation = random_rotation();
  chain.mid.translation = glm::vec3(0, l1, 0);
  chain.mid.rotation = random_rotation();
  chain.end.translation = random_rotation() * glm::vec3(0, l2, 0);
  chain.Update();
  return chain;
}

struct Solved {
  glm::quat start{1, 0, 0, 0}, mid{1, 0, 0, 0};
  bool reached = false;
  bool ok = false;
};

Solved Solve(Chain& chain, glm::vec3 target, glm::vec3 pole, float soften = 1.0f,
             float weight = 1.0f) {
  Solved s;
  TwoBoneIkJob job;
  job.start_joint = &chain.model_start;
  job.mid_joint = &chain.model_mid;
  job.end_joint = &chain.model_end;
  job.target = target;
  job.pole = pole;
  job.soften = soften;
  job.weight = weight;
  job.start_correction = &s.start;
  job.mid_correction = &s.mid;
  job.reached = &s.reached;
  s.ok = job.Run();
  chain.start.rotation = glm::normalize(chain.start.rotation * s.start);
  chain.mid.rotation = glm::normalize(chain.mid.rotation * s.mid);
  chain.Update();
  return s;
}

bool Finite(const Chain& chain) {
  for (const glm::vec3& p : {chain.a(), chain.b(), chain.c()}) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) return false;
  }
  return true;
}

TEST(TwoBoneIk, ReachesReachableTargetsToATenThousandthOfTheChain) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), len(0.1f, 1.0f), frac(0.0f, 1.0f);
  for (int i = 0; i < 500; ++i) {
    const float l1 = len(rng), l2 = len(rng);
    Chain chain = MakeChain(l1, l2, rng);
    const glm::vec3 a = chain.a();
    glm::vec3 dir = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(0, 0, 1e-3f));
    const float lo = std::fabs(l1 - l2), hi = l1 + l2;
    const float d = lo + (hi - lo) * (0.001f + 0.998f * frac(rng));
    const glm::vec3 target = a + dir * d;
    const glm::vec3 pole = a + glm::vec3(u(rng), u(rng), u(rng)) * 3.0f;
    const Solved s = Solve(chain, target, pole);
    ASSERT_TRUE(s.ok);
    EXPECT_LE(glm::length(chain.c() - target), 1e-4f * (l1 + l2)) << i;
    EXPECT_TRUE(s.reached) << i;
    // Bones keep their lengths.
    EXPECT_NEAR(glm::length(chain.b() - chain.a()), l1, 1e-5f);
    EXPECT_NEAR(glm::length(chain.c() - chain.b()), l2, 1e-5f);
  }
}

TEST(TwoBoneIk, PointsStraightAtUnreachableTargets) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int i = 0; i < 200; ++i) {
    Chain chain = MakeChain(0.5f, 0.4f, rng);
    const glm::vec3 a = chain.a();
    const glm::vec3 dir = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(1e-3f));
    const glm::vec3 target = a + dir * (1.0f + 3.0f * std::fabs(u(rng)));
    const Solved s = Solve(chain, target, a + glm::vec3(0, 0, 1));
    EXPECT_FALSE(s.reached);
    // End at full extension on the start-target ray; the mid joint on it too.
    EXPECT_NEAR(glm::length(chain.c() - (a + dir * 0.9f)), 0.0f, 1e-4f * 0.9f) << i;
    EXPECT_NEAR(glm::length(glm::cross(chain.b() - a, dir)), 0.0f, 1e-3f) << i;
  }
}

TEST(TwoBoneIk, BendsTowardsThePole) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int i = 0; i < 200; ++i) {
    Chain chain = MakeChain(0.5f, 0.5f, rng);
    const glm::vec3 a = chain.a();
    const glm::vec3 dir = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(1e-3f));
    const glm::vec3 target = a + dir * 0.6f;
    const glm::vec3 pole = a + glm::vec3(u(rng), u(rng), u(rng)) * 2.0f;
    const glm::vec3 pole_perp = (pole - a) - dir * glm::dot(pole - a, dir);
    if (glm::length(pole_perp) < 0.05f) continue;
    Solve(chain, target, pole);
    const glm::vec3 mid_perp = (chain.b() - a) - dir * glm::dot(chain.b() - a, dir);
    // Same side as the pole, and in the start-target-pole plane.
    EXPECT_GT(glm::dot(mid_perp, pole_perp), 0.0f) << i;
    const glm::vec3 normal = glm::normalize(glm::cross(dir, pole_perp));
    EXPECT_NEAR(glm::dot(chain.b() - a, normal), 0.0f, 1e-4f) << i;
  }
}

TEST(TwoBoneIk, SoftLimitEasesTowardsFullExtension) {
  std::mt19937 rng(5);
  const float soften = 0.9f;
  float previous = 0.0f;
  // Distances placed are increasing, continuous, at most full extension, exact below the band.
  for (int k = 0; k <= 300; ++k) {
    const float wanted = 0.5f + k * 0.005f;  // 0.5 .. 2.0 for a chain of length 1
    Chain chain = MakeChain(0.5f, 0.5f, rng);
    const glm::vec3 a = chain.a();
    const glm::vec3 dir(0.0f, 0.6f, 0.8f);
    Solve(chain, a + dir * wanted, a + glm::vec3(1, 0, 0), soften);
    const float placed = glm::length(chain.c() - a);
    if (wanted <= soften) {
      EXPECT_NEAR(placed, wanted, 1e-4f) << wanted;
    } else {
      EXPECT_LT(placed, wanted) << wanted;
      // Analytic soft curve: 0.9 + 0.1 * (1 - exp(-(wanted - 0.9) / 0.1)).
      const float expected = 0.9f + 0.1f * (1.0f - std::exp(-(wanted - 0.9f) / 0.1f));
      EXPECT_NEAR(placed, expected, 1e-4f) << wanted;
    }
    EXPECT_LE(placed, 1.0f + 1e-5f);
    EXPECT_GE(placed, previous - 1e-5f);
    if (k > 0) {
      EXPECT_LT(placed - previous, 0.0051f) << "no pop near full extension";
    }
    previous = placed;
  }
}

TEST(TwoBoneIk, WeightZeroChangesNothingAndWeightBlends) {
  std::mt19937 rng(9);
  Chain chain = MakeChain(0.5f, 0.5f, rng);
  const glm::vec3 before = chain.c();
  const Solved zero = Solve(chain, chain.a() + glm::vec3(0.3f, 0.3f, 0), chain.a(), 1.0f, 0.0f);
  EXPECT_TRUE(zero.ok);
  EXPECT_NEAR(glm::length(chain.c() - before), 0.0f, 1e-5f);
  Chain full = MakeChain(0.5f, 0.5f, rng);
  Chain half = full;
  const glm::vec3 target = full.a() + glm::vec3(0.3f, 0.3f, 0.1f);
  const Solved f = Solve(full, target, full.a() + glm::vec3(0, 0, 1), 1.0f, 1.0f);
  const Solved h = Solve(half, target, half.a() + glm::vec3(0, 0, 1), 1.0f, 0.5f);
  EXPECT_NEAR(glm::angle(h.start) * 2.0f, glm::angle(f.start), 1e-3f);
  EXPECT_NEAR(glm::angle(h.mid) * 2.0f, glm::angle(f.mid), 1e-3f);
}

TEST(TwoBoneIk, DegenerateInputsStayFinite) {
  std::mt19937 rng(13);
  Chain chain = MakeChain(0.5f, 0.5f, rng);
  Solved s = Solve(chain, chain.a(), chain.a());  // target and pole on the start joint
  EXPECT_TRUE(s.ok);
  EXPECT_TRUE(Finite(chain));
  // Equal bones and target at the start: the end folds back onto the start.
  EXPECT_NEAR(glm::length(chain.c() - chain.a()), 0.0f, 1e-4f);
  // Pole on the start-target line keeps a plane and reaches.
  Chain line = MakeChain(0.5f, 0.4f, rng);
  const glm::vec3 target = line.a() + glm::vec3(0, 0, 0.6f);
  Solve(line, target, line.a() + glm::vec3(0, 0, 2.0f));
  EXPECT_TRUE(Finite(line));
  EXPECT_LE(glm::length(line.c() - target), 1e-4f * 0.9f);
  // Zero-length bones: nothing to bend, identity, finite.
  for (auto [l1, l2] : {std::pair{0.0f, 0.5f}, std::pair{0.5f, 0.0f}, std::pair{0.0f, 0.0f}}) {
    Chain z = MakeChain(l1, l2, rng);
    z.end.translation = l2 == 0.0f ? glm::vec3(0.0f) : z.end.translation;
    z.Update();
    const Solved d = Solve(z, z.a() + glm::vec3(1, 0, 0), z.a());
    EXPECT_TRUE(d.ok);
    EXPECT_TRUE(Finite(z));
    EXPECT_EQ(d.start, glm::quat(1, 0, 0, 0));
  }
  // Straight chain, target straight along it past the end and back at the start.
  Chain straight;
  straight.mid.translation = {0, 0.5f, 0};
  straight.end.translation = {0, 0.5f, 0};
  straight.Update();
  Solve(straight, glm::vec3(0, 5, 0), glm::vec3(0, 1, 0));
  EXPECT_TRUE(Finite(straight));
  Solve(straight, glm::vec3(0, 0.2f, 0), glm::vec3(0, 1, 0));
  EXPECT_TRUE(Finite(straight));
  EXPECT_NEAR(glm::length(straight.c() - glm::vec3(0, 0.2f, 0)), 0.0f, 1e-4f);
}

TEST(TwoBoneIk, ValidateRefusesBadInputs) {
  glm::mat4 m(1.0f);
  glm::quat q1, q2;
  TwoBoneIkJob job;
  EXPECT_FALSE(job.Validate());
  job.start_joint = job.mid_joint = job.end_joint = &m;
  job.start_correction = &q1;
  job.mid_correction = &q2;
  EXPECT_TRUE(job.Validate());
  job.target.x = std::nanf("");
  EXPECT_FALSE(job.Run());
  job.target.x = 0.0f;
  job.soften = 0.0f;
  EXPECT_FALSE(job.Validate());
  job.soften = 1.0f;
  job.weight = 1.5f;
  EXPECT_FALSE(job.Validate());
}

}  // namespace
}  // namespace posecast::anim
