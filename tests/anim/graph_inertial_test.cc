// Inertializing transitions (mode = "inertialize"): C1 at the transition, the target's pose
// once the duration has passed, continuous interruption, skipped ticks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "tests/anim/graph_test_rig.h"

namespace posecast::graph {
namespace {

using testing::LoadTestGraph;
using testing::SpineAngle;

// Clip a turns the spine at 0.4 rad/s and moves the root at 1 m/s; clip c at 2.4 rad/s and
// 6 m/s. `go` switches a -> c, and back when it is cleared.
std::string Graph(std::string_view mode, double duration) {
  return R"toml(
rig = "test"
tick_hz = 60
[params.go]
type = "bool"
[clips.a]
source = "a"
[clips.c]
source = "c"
[[layers]]
name = "base"
machine = "m"
[machines.m]
entry = "a"
[machines.m.states.a]
clip = "a"
[machines.m.states.c]
clip = "c"
[[machines.m.transitions]]
from = "a"
to = "c"
when = "go"
mode = ")toml" +
         std::string(mode) + "\"\nduration_seconds = " + std::to_string(duration) + R"toml(
[[machines.m.transitions]]
from = "c"
to = "a"
when = "!go"
mode = ")toml" +
         std::string(mode) + "\"\nduration_seconds = " + std::to_string(duration) + "\n";
}

struct Sample {
  float angle;  // spine about Z, rad
  float x;      // root translation x, m
};

Sample Read(const GraphInstance& g) { return {SpineAngle(g), g.local_pose()[0].translation.x}; }

void SetGo(GraphInstance& g, bool go) {
  Value v;
  v.i = go ? 1 : 0;
  g.SetParam(g.graph().FindParam("go"), v);
}

// Runs `ticks` steps of `step` ticks each, switching go on before step `on` and off before
// step `off` (never if < 0), and returns the samples.
std::vector<Sample> RunGraph(const std::string& text, int ticks, int on, int off, int step = 1) {
  auto graph = LoadTestGraph(text);
  std::vector<Sample> out;
  if (graph == nullptr) return out;
  GraphInstance g(graph);
  for (int k = 0; k < ticks; ++k) {
    if (k == on) SetGo(g, true);
    if (k == off) SetGo(g, false);
    g.Advance(step);
    out.push_back(Read(g));
  }
  return out;
}

// Largest change of the finite-difference velocity between consecutive steps in [from, to).
struct Jumps {
  float angular = 0.0f;  // rad/s
  float linear = 0.0f;   // m/s
};
Jumps MaxVelocityJump(const std::vector<Sample>& s, double step_seconds, int from, int to) {
  Jumps j;
  for (int k = std::max(from, 2); k < to && k < static_cast<int>(s.size()); ++k) {
    const double w1 = (s[k].angle - s[k - 1].angle) / step_seconds;
    const double w0 = (s[k - 1].angle - s[k - 2].angle) / step_seconds;
    const double v1 = (s[k].x - s[k - 1].x) / step_seconds;
    const double v0 = (s[k - 1].x - s[k - 2].x) / step_seconds;
    j.angular = std::max(j.angular, static_cast<float>(std::fabs(w1 - w0)));
    j.linear = std::max(j.linear, static_cast<float>(std::fabs(v1 - v0)));
  }
  return j;
}

// The stated bound (anim/README.md): across an inertializing transition (and its interruption)
// the per-tick change of a joint's finite-difference velocity stays below 2 rad/s and 5 m/s at
// 60 Hz in these scenarios, where a cut jumps by offset / dt (14 rad/s and 35 m/s in the first).
// What remains is the decay's acceleration times one tick (it shrinks with the tick), not a
// step; on the fire tick and the one after, the jump is 0 up to rounding (< 1e-2).
constexpr float kAngularJumpBound = 2.0f;
constexpr float kLinearJumpBound = 5.0f;

TEST(GraphInertialization, VelocityIsContinuousAtTheTransition) {
  const double dt = 1.0 / 60.0;
  const std::vector<Sample> inert = RunGraph(Graph("inertialize", 0.3), 60, 30, -1);
  const std::vector<Sample> cut = RunGraph(Graph("crossfade", 0.0), 60, 30, -1);
  ASSERT_EQ(inert.size(), 60u);
  const Jumps during = MaxVelocityJump(inert, dt, 25, 60);
  EXPECT_LT(during.angular, kAngularJumpBound);
  EXPECT_LT(during.linear, kLinearJumpBound);
  // The cut makes a real step (so the measure can fail), and the fire tick is exactly C1: the
  // output continues with the old velocity for two ticks.
  const Jumps cut_jump = MaxVelocityJump(cut, dt, 25, 60);
  EXPECT_GT(cut_jump.angular, 5.0f * kAngularJumpBound);
  EXPECT_GT(cut_jump.linear, 5.0f * kLinearJumpBound);
  const Jumps at_fire = MaxVelocityJump(inert, dt, 25, 32);
  EXPECT_LT(at_fire.angular, 1e-2f);
  EXPECT_LT(at_fire.linear, 1e-2f);
  // Before the transition nothing differs from the plain clip.
  for (int k = 0; k < 30; ++k) EXPECT_EQ(inert[k].angle, cut[k].angle) << k;
}

TEST(GraphInertialization, OutputIsTheTargetPoseOnceTheDurationHasPassed) {
  auto inert_graph = LoadTestGraph(Graph("inertialize", 0.25));
  auto cut_graph = LoadTestGraph(Graph("crossfade", 0.0));
  ASSERT_NE(inert_graph, nullptr);
  ASSERT_NE(cut_graph, nullptr);
  GraphInstance inert(inert_graph), cut(cut_graph);
  for (int k = 0; k < 60; ++k) {
    if (k == 20) {
      SetGo(inert, true);
      SetGo(cut, true);
    }
    inert.Tick();
    cut.Tick();
    const int since = k - 20;  // ticks since the fire tick
    if (since >= 0 && since < 15) {
      EXPECT_NE(inert.PoseHash(), cut.PoseHash()) << k;  // the offset is still decaying
    }
    // 0.25 s = 15 ticks: from then on exactly the new state's pose.
    if (since >= 15 || since < 0) {
      EXPECT_EQ(inert.PoseHash(), cut.PoseHash()) << k;
    }
    EXPECT_FLOAT_EQ(testing::StateWeight(inert, 0, since >= 0 ? "c" : "a"), 1.0f) << k;
  }
}

TEST(GraphInertialization, InterruptingStartsFromTheCurrentOutput) {
  const double dt = 1.0 / 60.0;
  // a -> c at tick 30, back to a at tick 38 (half-way through the 0.3 s decay).
  const std::vector<Sample> s = RunGraph(Graph("inertialize", 0.3), 90, 30, 38);
  ASSERT_EQ(s.size(), 90u);
  const Jumps j = MaxVelocityJump(s, dt, 25, 90);
  EXPECT_LT(j.angular, kAngularJumpBound);
  EXPECT_LT(j.linear, kLinearJumpBound);
  // The interrupt tick itself continues the current output's velocity.
  const Jumps at_interrupt = MaxVelocityJump(s, dt, 38, 40);
  EXPECT_LT(at_interrupt.angular, 1e-2f);
  EXPECT_LT(at_interrupt.linear, 1e-2f);
  // And it ends on clip a's pose.
  const std::vector<Sample> cut = RunGraph(Graph("crossfade", 0.0), 90, 30, 38);
  for (int k = 38 + 18; k < 90; ++k) EXPECT_EQ(s[k].angle, cut[k].angle) << k;
}

TEST(GraphInertialization, SkippedTicksDecayOverWholeSteps) {
  // Advance(3) at 60 Hz: steps of 50 ms; the decay (0.3 s) spans 6 steps.
  const double step = 3.0 / 60.0;
  const std::vector<Sample> s = RunGraph(Graph("inertialize", 0.3), 24, 10, -1, 3);
  const std::vector<Sample> cut = RunGraph(Graph("crossfade", 0.0), 24, 10, -1, 3);
  ASSERT_EQ(s.size(), 24u);
  // (Clip c wraps 10 steps after it is entered: the window ends before that.)
  const Jumps j = MaxVelocityJump(s, step, 8, 20);
  const Jumps cut_jump = MaxVelocityJump(cut, step, 8, 20);
  // Per step the jump scales with the step length (acceleration * step): three times the
  // per-tick bound, still far below the cut's.
  EXPECT_LT(j.angular, 3.0f * kAngularJumpBound);
  EXPECT_LT(j.linear, 3.0f * kLinearJumpBound);
  EXPECT_GT(cut_jump.angular, 3.0f * j.angular);
  for (int k = 10 + 6; k < 24; ++k) EXPECT_EQ(s[k].angle, cut[k].angle) << k;
  EXPECT_NE(s[12].angle, cut[12].angle);
}

// Snapshot -> restore -> run equals the uninterrupted run bit for bit from every tick around
// an inertializing transition and its interruption (extrapolating, decaying, idle), with a
// model-space joint override set and skipped ticks mixed in.
TEST(GraphInertialization, SnapshotMidInertializationRestoresBitForBit) {
  auto graph = LoadTestGraph(Graph("inertialize", 0.3));
  ASSERT_NE(graph, nullptr);
  auto drive = [](GraphInstance& g, int step) {
    if (step == 10) SetGo(g, true);
    if (step == 17) SetGo(g, false);
    if (step == 12) {
      JointOverride o;
      o.rotation = glm::angleAxis(0.5f, glm::vec3(1, 0, 0));
      o.model_space = true;
      o.weight = 0.75f;
      g.SetJointOverride(3, o);
    }
    g.Advance(step % 7 == 3 ? 2 : 1);
  };
  constexpr int kSteps = 50;
  std::vector<uint64_t> expected;
  {
    GraphInstance g(graph);
    for (int k = 0; k < kSteps; ++k) {
      drive(g, k);
      expected.push_back(g.PoseHash());
    }
  }
  int mid = 0;
  for (int k = 5; k < 40; ++k) {
    GraphInstance a(graph);
    for (int t = 0; t <= k; ++t) drive(a, t);
    const InertialState* st = a.inertial_state(0);
    ASSERT_NE(st, nullptr);
    if (st->phase != InertialState::kIdle) ++mid;
    const std::string bytes = a.Snapshot();
    GraphInstance b(graph);
    std::string error;
    ASSERT_TRUE(b.Restore(bytes, &error)) << error;
    EXPECT_EQ(b.Snapshot(), bytes) << k;
    for (int t = k + 1; t < kSteps; ++t) {
      drive(b, t);
      ASSERT_EQ(b.PoseHash(), expected[t]) << "snapshot after step " << k << ", step " << t;
    }
  }
  EXPECT_GE(mid, 10);  // many restore points really were mid-inertialization
}

TEST(GraphInertialization, UnknownModeIsAProblem) {
  LoadResult r = LoadGraph(Graph("blend", 0.3), "t.toml", testing::MakeTestRig());
  EXPECT_EQ(r.graph, nullptr);
  bool named = false;
  for (const std::string& p : r.problems) named = named || p.find("mode") != std::string::npos;
  EXPECT_TRUE(named);
}

}  // namespace
}  // namespace posecast::graph
