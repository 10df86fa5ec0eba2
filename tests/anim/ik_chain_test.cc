// ChainIkJob (damped least squares): converges within its caps on the default character's arm
// and spine, reaches reachable targets to 1e-4 of the chain length (checked by running FK on the
// corrected pose), points straight at unreachable targets, warm starts, weight, and finite
// results for degenerate chains.
#include <gtest/gtest.h>

#include <cmath>
#include <glm/gtc/matrix_transform.hpp>
#include <random>
#include <string>
#include <vector>

#include "anim/chain_ik_job.h"
#include "anim/graph/graph_rig.h"
#include "anim/local_to_model_job.h"

namespace posecast::anim {
namespace {

const Skeleton& DefaultSkeleton() {
  static const std::shared_ptr<const graph::Rig> rig = [] {
    std::string error;
    auto r = graph::LoadRig("default", ".", &error);
    EXPECT_NE(r, nullptr) << error;
    return r;
  }();
  return rig->skeleton;
}

int Slot(const Skeleton& s, const std::string& name) {
  for (size_t i = 0; i < s.names.size(); ++i) {
    if (s.names[i] == name) return static_cast<int>(i);
  }
  ADD_FAILURE() << "no joint " << name;
  return 0;
}

// The slots from `start` down to `end` (end's ancestors up to start), root first.
std::vector<int> ChainSlots(const Skeleton& s, const std::string& start, const std::string& end) {
  std::vector<int> chain;
  const int first = Slot(s, start);
  for (int j = Slot(s, end); j >= 0; j = s.parents[j]) {
    chain.insert(chain.begin(), j);
    if (j == first) return chain;
  }
  ADD_FAILURE() << start << " is not an ancestor of " << end;
  return chain;
}

struct Posed {
  std::vector<Transform> local;
  std::vector<glm::mat4> model;
  void Fk(const Skeleton& s) {
    model.resize(local.size());
    LocalToModelJob job;
    job.skeleton = &s;
    job.input = local;
    job.output = model;
    ASSERT_TRUE(job.Run());
  }
};

struct Solve {
  std::vector<glm::quat> corrections, solution;
  ChainIkResult result;
  bool ok = false;
};

Solve SolveChain(const Posed& pose, const std::vector<int>& chain, glm::vec3 target, int iterations,
                 const std::vector<glm::quat>* warm = nullptr, float weight = 1.0f) {
  std::vector<glm::mat4> joints;
  for (int j : chain) joints.push_back(pose.model[j]);
  Solve s;
  s.corrections.resize(chain.size() - 1);
  s.solution.resize(chain.size() - 1);
  ChainIkJob job;
  job.joints = joints;
  job.target = target;
  if (warm != nullptr) job.warm_start = *warm;
  job.max_iterations = iterations;
  job.weight = weight;
  job.corrections = s.corrections;
  job.solution = s.solution;
  job.result = &s.result;
  s.ok = job.Run();
  return s;
}

float ChainLength(const Posed& pose, const std::vector<int>& chain) {
  float length = 0.0f;
  for (size_t k = 0; k + 1 < chain.size(); ++k) {
    length +=
        glm::length(glm::vec3(pose.model[chain[k + 1]][3]) - glm::vec3(pose.model[chain[k]][3]));
  }
  return length;
}

// The pose with the corrections multiplied onto the chain joints' local rotations, FK'd.
Posed Apply(const Skeleton& s, Posed pose, const std::vector<int>& chain,
            const std::vector<glm::quat>& corrections) {
  for (size_t k = 0; k + 1 < chain.size(); ++k) {
    Transform& t = pose.local[chain[k]];
    t.rotation = glm::normalize(t.rotation * corrections[k]);
  }
  pose.Fk(s);
  return pose;
}

glm::vec3 End(const Posed& pose, const std::vector<int>& chain) {
  return glm::vec3(pose.model[chain.back()][3]);
}

glm::quat RandomTurn(std::mt19937& rng, float max_angle) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), a(0.0f, 1.0f);
  glm::vec3 axis(u(rng), u(rng), u(rng));
  if (glm::length(axis) < 1e-3f) axis = glm::vec3(0, 1, 0);
  return glm::angleAxis(max_angle * a(rng), glm::normalize(axis));
}

constexpr int kCap = 24;  // the iteration cap the graph nodes default to

// Reachable targets: the end effector of the same chain in a random pose (every chain joint
// turned by up to 0.9 rad), solved from the rest pose.
void ExpectConverges(const std::string& start, const std::string& end, unsigned seed) {
  const Skeleton& s = DefaultSkeleton();
  const std::vector<int> chain = ChainSlots(s, start, end);
  ASSERT_GE(chain.size(), 3u);
  Posed rest;
  rest.local = s.rest_pose;
  rest.Fk(s);
  const float length = ChainLength(rest, chain);
  std::mt19937 rng(seed);
  int most = 0;
  for (int i = 0; i < 200; ++i) {
    Posed goal = rest;
    for (size_t k = 0; k + 1 < chain.size(); ++k) {
      goal.local[chain[k]].rotation = goal.local[chain[k]].rotation * RandomTurn(rng, 0.9f);
    }
    goal.Fk(s);
    const glm::vec3 target = End(goal, chain);
    const Solve solve = SolveChain(rest, chain, target, kCap);
    ASSERT_TRUE(solve.ok);
    EXPECT_TRUE(solve.result.reached) << start << ".." << end << " #" << i << " error "
                                      << solve.result.error / length << " of the chain";
    EXPECT_LE(solve.result.iterations, kCap);
    most = std::max(most, solve.result.iterations);
    const Posed solved = Apply(s, rest, chain, solve.corrections);
    EXPECT_LE(glm::length(End(solved, chain) - target), 1e-4f * length) << i;
    // Bones keep their lengths (only rotations changed).
    EXPECT_NEAR(ChainLength(solved, chain), length, 1e-5f);
  }
  ::testing::Test::RecordProperty(start + "_" + end + "_most_iterations", most);
}

TEST(ChainIk, ConvergesWithinItsCapsOnTheDefaultArm) { ExpectConverges("clavicle_l", "hand_l", 1); }

TEST(ChainIk, ConvergesWithinItsCapsOnTheDefaultSpine) { ExpectConverges("pelvis", "head", 2); }

TEST(ChainIk, PointsStraightAtUnreachableTargets) {
  const Skeleton& s = DefaultSkeleton();
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), far(1.0f, 4.0f);
  for (const auto& [start, end] :
       {std::pair<std::string, std::string>{"clavicle_r", "hand_r"}, {"pelvis", "head"}}) {
    const std::vector<int> chain = ChainSlots(s, start, end);
    Posed rest;
    rest.local = s.rest_pose;
    rest.Fk(s);
    const float length = ChainLength(rest, chain);
    const glm::vec3 root(rest.model[chain[0]][3]);
    for (int i = 0; i < 100; ++i) {
      glm::vec3 dir(u(rng), u(rng), u(rng));
      if (glm::length(dir) < 0.1f) dir = glm::vec3(0, 0, 1);
      dir = glm::normalize(dir);
      const glm::vec3 target = root + dir * length * far(rng);
      const Solve solve = SolveChain(rest, chain, target, kCap);
      ASSERT_TRUE(solve.ok);
      EXPECT_TRUE(solve.result.unreachable);
      EXPECT_FALSE(solve.result.reached);
      const Posed solved = Apply(s, rest, chain, solve.corrections);
      // Every joint on the root -> target ray, in order, the end at full extension.
      float along = 0.0f;
      for (int j : chain) {
        const glm::vec3 v = glm::vec3(solved.model[j][3]) - root;
        EXPECT_LE(glm::length(glm::cross(v, dir)), 1e-4f * length) << start << " #" << i;
        EXPECT_GE(glm::dot(v, dir), along - 1e-5f);
        along = glm::dot(v, dir);
      }
      EXPECT_NEAR(along, length, 1e-4f * length);
    }
  }
}

TEST(ChainIk, WarmStartFromThePreviousSolutionConvergesFaster) {
  const Skeleton& s = DefaultSkeleton();
  const std::vector<int> chain = ChainSlots(s, "pelvis", "head");
  Posed rest;
  rest.local = s.rest_pose;
  rest.Fk(s);
  const glm::vec3 head = End(rest, chain);
  // A target moving smoothly in front of the head, as from tick to tick.
  std::vector<glm::quat> previous;
  int cold_total = 0, warm_total = 0;
  for (int t = 0; t < 60; ++t) {
    const float a = 0.05f * t;
    const glm::vec3 target =
        head + glm::vec3(0.15f * std::sin(a), -0.1f + 0.05f * std::cos(a), 0.12f);
    const Solve cold = SolveChain(rest, chain, target, kCap);
    const Solve warm =
        SolveChain(rest, chain, target, kCap, previous.empty() ? nullptr : &previous);
    ASSERT_TRUE(cold.ok && warm.ok);
    EXPECT_TRUE(cold.result.reached && warm.result.reached) << t;
    cold_total += cold.result.iterations;
    warm_total += warm.result.iterations;
    previous = warm.solution;
    // Solving again from the solution itself needs no iteration at all.
    const Solve again = SolveChain(rest, chain, target, kCap, &warm.solution);
    EXPECT_EQ(again.result.iterations, 0);
  }
  EXPECT_LT(warm_total, cold_total);
}

TEST(ChainIk, WeightScalesTheCorrections) {
  const Skeleton& s = DefaultSkeleton();
  const std::vector<int> chain = ChainSlots(s, "upperarm_l", "hand_l");
  Posed rest;
  rest.local = s.rest_pose;
  rest.Fk(s);
  const glm::vec3 target = End(rest, chain) + glm::vec3(0.1f, 0.2f, 0.15f);
  const Solve zero = SolveChain(rest, chain, target, kCap, nullptr, 0.0f);
  for (const glm::quat& q : zero.corrections) EXPECT_EQ(q, glm::quat(1, 0, 0, 0));
  EXPECT_TRUE(zero.result.reached);  // the solution is still computed (for warm starts)
  const Solve full = SolveChain(rest, chain, target, kCap, nullptr, 1.0f);
  const Solve half = SolveChain(rest, chain, target, kCap, nullptr, 0.5f);
  for (size_t k = 0; k < full.corrections.size(); ++k) {
    EXPECT_NEAR(2.0f * glm::angle(half.corrections[k]), glm::angle(full.corrections[k]), 1e-3f);
  }
}

bool Finite(const std::vector<glm::quat>& qs) {
  for (const glm::quat& q : qs) {
    if (!std::isfinite(q.w) || !std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z))
      return false;
  }
  return true;
}

TEST(ChainIk, DegenerateInputsStayFinite) {
  // A straight chain along +Y with a zero-length bone in the middle.
  std::vector<glm::mat4> joints;
  for (float y : {0.0f, 0.3f, 0.3f, 0.6f, 0.9f}) {
    joints.push_back(glm::translate(glm::mat4(1.0f), glm::vec3(0, y, 0)));
  }
  std::vector<glm::quat> corrections(4), solution(4);
  ChainIkResult result;
  ChainIkJob job;
  job.joints = joints;
  job.corrections = corrections;
  job.solution = solution;
  job.result = &result;
  for (const glm::vec3& target :
       {glm::vec3(0.0f), glm::vec3(0, 0.9f, 0), glm::vec3(0, 5.0f, 0), glm::vec3(0, -5.0f, 0),
        glm::vec3(0.2f, 0.3f, 0.0f), glm::vec3(1e-9f, 0.0f, 0.0f), glm::vec3(0, 0.45f, 0)}) {
    job.target = target;
    ASSERT_TRUE(job.Run());
    EXPECT_TRUE(Finite(corrections) && Finite(solution));
    EXPECT_TRUE(std::isfinite(result.error));
  }
  // Straight and pointing away from a target straight behind it (the singular case): still
  // straight towards it afterwards.
  job.target = glm::vec3(0, -5.0f, 0);
  ASSERT_TRUE(job.Run());
  EXPECT_TRUE(result.unreachable);
  EXPECT_NEAR(glm::angle(corrections[0]), glm::pi<float>(), 1e-3f);
  // Every bone of zero length: identity.
  std::vector<glm::mat4> point(3, glm::mat4(1.0f));
  std::vector<glm::quat> c2(2);
  job.joints = point;
  job.corrections = c2;
  job.solution = {};
  job.target = glm::vec3(1, 2, 3);
  ASSERT_TRUE(job.Run());
  for (const glm::quat& q : c2) EXPECT_EQ(q, glm::quat(1, 0, 0, 0));
  // Validate refuses what it must.
  job.joints = joints;
  job.corrections = corrections;
  job.target = glm::vec3(std::nanf(""), 0, 0);
  EXPECT_FALSE(job.Run());
  job.target = glm::vec3(0.0f);
  job.tolerance = 0.0f;
  EXPECT_FALSE(job.Run());
  job.tolerance = 1e-4f;
  job.weight = 1.5f;
  EXPECT_FALSE(job.Run());
  job.weight = 1.0f;
  job.corrections = c2;  // wrong size
  EXPECT_FALSE(job.Run());
  std::vector<glm::mat4> too_long(kMaxChainIkJoints + 2, glm::mat4(1.0f));
  std::vector<glm::quat> c_long(kMaxChainIkJoints + 1);
  job.joints = too_long;
  job.corrections = c_long;
  EXPECT_FALSE(job.Run());
}

}  // namespace
}  // namespace posecast::anim
