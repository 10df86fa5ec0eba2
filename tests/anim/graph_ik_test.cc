// Graph IK nodes ([[ik]]: two_bone, aim, chain) on the default character, target input slots
// (SetTarget / ClearTarget), vec3 parameters, loader errors with their place, snapshots with IK
// state, and no allocation per tick.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "anim/graph/default_graph.h"
#include "anim/graph/graph_instance.h"
#include "anim/graph/graph_rig.h"
#include "anim/local_to_model_job.h"
#include "tests/support/alloc_counter.h"
#include "tests/test_support.h"

namespace posecast::graph {
namespace {

// The default graph plus IK nodes and the parameters they read.
constexpr std::string_view kIk = R"toml(
[params.reach_at]
type = "vec3"
default = [0.3, 1.2, 0.3]
range = [-3.0, 3.0]
smooth_seconds = 0.1

[params.look_2d]
type = "vec2"
default = [0.0, 1.6]

[params.ik_on]
type = "bool"
default = true

[[ik]]
name = "left_hand"
kind = "two_bone"
start = "upperarm_l"
mid = "lowerarm_l"
end = "hand_l"
pole = { joint = "lowerarm_l", offset = [0.0, 0.0, -0.3] }
soften = 0.98
target = { slot = "hand_l" }
weight = "ik_on ? 1.0 : 0.0"

[[ik]]
name = "right_arm"
kind = "chain"
start = "clavicle_r"
end = "hand_r"
target = { slot = "reach", param = "reach_at" }
max_iterations = 24

[[ik]]
name = "look"
kind = "aim"
joint = "head"
forward = [0.0, 0.0, 1.0]
max_angle_degrees = 30
target = { slot = "look", param = "look_2d", plane = "xy", offset = [0.0, 0.0, 2.0] }
weight = 0.0
)toml";

// The default graph without its own IK section (the look-at at its end), so node and slot
// indices below are the test's own.
std::string DefaultWithoutIk() {
  std::string text(DefaultGraphToml());
  const size_t ik = text.find("\n# Look-at on the head");
  return ik == std::string::npos ? text : text.substr(0, ik + 1);
}

std::shared_ptr<const GraphDef> Load(std::string_view extra,
                                     std::vector<std::string>* problems = nullptr) {
  const std::string text = DefaultWithoutIk() + std::string(extra);
  LoadResult r = LoadGraphWithRig(text, "ik.graph.toml", ".", "");
  if (problems != nullptr) *problems = r.problems;
  return r.graph;
}

int Slot(const GraphDef& g, const std::string& name) {
  const auto& names = g.rig->skeleton.names;
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<int>(i);
  }
  ADD_FAILURE() << name;
  return 0;
}

std::vector<glm::mat4> Models(const GraphInstance& instance) {
  const anim::Skeleton& s = instance.graph().rig->skeleton;
  std::vector<glm::mat4> models(s.num_slots());
  anim::LocalToModelJob fk;
  fk.skeleton = &s;
  fk.input = instance.local_pose();
  fk.output = models;
  EXPECT_TRUE(fk.Run());
  return models;
}

glm::vec3 Position(const GraphInstance& instance, const std::string& joint) {
  return glm::vec3(Models(instance)[Slot(instance.graph(), joint)][3]);
}

float Distance(const GraphInstance& i, const std::string& a, const std::string& b) {
  return glm::length(Position(i, a) - Position(i, b));
}

TEST(GraphIk, TargetSlotMovesTheEndEffectorThere) {
  std::vector<std::string> problems;
  const auto g = Load(kIk, &problems);
  ASSERT_NE(g, nullptr) << (problems.empty() ? "" : problems[0]);
  ASSERT_EQ(g->ik.size(), 3u);
  GraphInstance a(g);
  EXPECT_EQ(a.num_targets(), 3);
  const int hand = a.FindTarget("hand_l");
  ASSERT_GE(hand, 0);
  EXPECT_EQ(a.target_name(hand), "hand_l");
  EXPECT_EQ(a.FindTarget("nope"), -1);
  a.Tick();
  // Without a slot value the two-bone node has no source: off, the hand is where the clip has it.
  EXPECT_FALSE(a.ik_report(0).active);
  const glm::vec3 animated = Position(a, "hand_l");
  const float arm = Distance(a, "upperarm_l", "lowerarm_l") + Distance(a, "lowerarm_l", "hand_l");
  const glm::vec3 shoulder = Position(a, "upperarm_l");
  for (const glm::vec3& offset : {glm::vec3(0.1f, -0.35f, 0.2f), glm::vec3(0.25f, -0.1f, 0.3f),
                                  glm::vec3(0.0f, -0.45f, 0.0f)}) {
    const glm::vec3 target = shoulder + offset;
    EXPECT_EQ(a.SetTarget(hand, target), SetStatus::kOk);
    a.Tick();
    EXPECT_TRUE(a.ik_report(0).active);
    EXPECT_LE(glm::length(Position(a, "hand_l") - target), 1e-4f * arm) << offset.x;
    EXPECT_TRUE(a.ik_report(0).reached);
  }
  // The chain node follows its slot, and its vec3 parameter once the slot is cleared.
  const int reach = a.FindTarget("reach");
  const float chain = Distance(a, "clavicle_r", "upperarm_r") +
                      Distance(a, "upperarm_r", "lowerarm_r") + Distance(a, "lowerarm_r", "hand_r");
  const glm::vec3 goal = Position(a, "upperarm_r") + glm::vec3(-0.15f, -0.3f, 0.25f);
  a.SetTarget(reach, goal);
  a.Tick();
  EXPECT_TRUE(a.ik_report(1).reached);
  EXPECT_LE(glm::length(Position(a, "hand_r") - goal), 1e-4f * chain);
  a.ClearTarget(reach);
  const int reach_at = g->FindParam("reach_at");
  Value v;
  v.x = -0.35f;
  v.y = 1.05f;
  v.z = 0.2f;
  EXPECT_EQ(a.SetParam(reach_at, v), SetStatus::kOk);
  for (int t = 0; t < 120; ++t) a.Tick();  // smoothing (0.1 s half-life) settles
  EXPECT_TRUE(a.ik_report(1).reached);
  EXPECT_LE(glm::length(Position(a, "hand_r") - glm::vec3(v.x, v.y, v.z)), 1e-4f * chain);
  // Clearing the two-bone slot turns the node off again; the weight expression gates it.
  a.ClearTarget(hand);
  a.Tick();
  EXPECT_FALSE(a.ik_report(0).active);
  a.SetTarget(hand, shoulder + glm::vec3(0.1f, -0.35f, 0.2f));
  Value off;
  off.i = 0;
  a.SetParam(g->FindParam("ik_on"), off);
  a.Tick();
  EXPECT_FALSE(a.ik_report(0).active);
  EXPECT_NE(Position(a, "hand_l"), animated);
}

TEST(GraphIk, WeightZeroChangesNothing) {
  // The IK graph with every node at weight 0 (or without a target) against the same graph with
  // no IK nodes: identical pose hashes, tick for tick, with the clips and fades running.
  std::string zero(kIk);
  const std::string gated = "weight = \"ik_on ? 1.0 : 0.0\"";
  zero.replace(zero.find(gated), gated.size(), "weight = \"ik_on ? 0.0 : 0.0\"");
  zero.insert(zero.find("max_iterations = 24"), "weight = 0\n");
  const auto with_ik = Load(zero);
  ASSERT_NE(with_ik, nullptr);
  // The same parameters without IK nodes: the loader refuses unused parameters, so a layer
  // weight reads them and is always 1.
  const std::string params_only(kIk.substr(0, kIk.find("[[ik]]")));
  std::string base = DefaultWithoutIk();
  base.replace(base.find("weight = 1.0\nmask"), 12,
               "weight = \"ik_on || length(reach_at) >= 0.0 || length(look_2d) >= 0.0 ? 1.0 : "
               "1.0\"");
  const auto plain = LoadGraphWithRig(base + params_only, "plain.graph.toml", ".", "");
  ASSERT_NE(plain.graph, nullptr) << plain.problems[0];
  GraphInstance a(with_ik), b(plain.graph);
  a.SetTarget(a.FindTarget("hand_l"), glm::vec3(0.3f, 1.0f, 0.3f), 1.0f);
  a.SetTarget(a.FindTarget("look"), glm::vec3(1.0f, 1.6f, 0.3f), 1.0f);
  a.SetTarget(a.FindTarget("reach"), glm::vec3(-0.3f, 1.0f, 0.3f), 0.0f);  // slot weight 0
  for (int t = 0; t < 90; ++t) {
    if (t == 5) {
      a.SetFloat(with_ik->FindParam("speed"), 3.0f);
      b.SetFloat(plain.graph->FindParam("speed"), 3.0f);
    }
    if (t == 30) {
      a.Fire(with_ik->FindParam("wave"));
      b.Fire(plain.graph->FindParam("wave"));
    }
    a.Tick();
    b.Tick();
    ASSERT_EQ(a.PoseHash(), b.PoseHash()) << t;
    for (int n = 0; n < 3; ++n) EXPECT_FALSE(a.ik_report(n).active);
  }
}

TEST(GraphIk, TwoBoneNodeBendsTowardsItsPoleAndSoftensNearFullReach) {
  for (const float side : {1.0f, -1.0f}) {
    const std::string pole = side > 0 ? "[0.6, 1.2, 1.0]" : "[0.6, 1.2, -1.0]";
    const auto g = Load(R"toml(
[[ik]]
name = "arm"
kind = "two_bone"
start = "upperarm_l"
mid = "lowerarm_l"
end = "hand_l"
soften = 0.9
target = { slot = "t" }
pole = )toml" + pole + "\n");
    ASSERT_NE(g, nullptr);
    GraphInstance a(g);
    a.Tick();
    const glm::vec3 shoulder = Position(a, "upperarm_l");
    const float reach =
        Distance(a, "upperarm_l", "lowerarm_l") + Distance(a, "lowerarm_l", "hand_l");
    // Reachable (inside the soft band): exact, elbow on the pole's side of shoulder -> target.
    const glm::vec3 dir = glm::normalize(glm::vec3(0.6f, -0.5f, 0.1f));
    const glm::vec3 target = shoulder + dir * (0.7f * reach);
    a.SetTarget(0, target);
    a.Tick();
    EXPECT_LE(glm::length(Position(a, "hand_l") - target), 1e-4f * reach);
    const glm::vec3 elbow = Position(a, "lowerarm_l") - shoulder;
    const glm::vec3 elbow_off = elbow - dir * glm::dot(elbow, dir);
    const glm::vec3 pole_point =
        side > 0 ? glm::vec3(0.6f, 1.2f, 1.0f) : glm::vec3(0.6f, 1.2f, -1.0f);
    const glm::vec3 pole_off = (pole_point - shoulder) - dir * glm::dot(pole_point - shoulder, dir);
    EXPECT_GT(glm::dot(elbow_off, pole_off), 0.0f) << side;
    // Past soften * reach the placed distance follows the soft curve and stays short of reach.
    const float soft = 0.9f * reach, band = reach - soft;
    const glm::vec3 far_target = shoulder + dir * (0.97f * reach);
    a.SetTarget(0, far_target);
    a.Tick();
    // The idle clip moves the shoulder a little from tick to tick: distances from where it is now.
    const glm::vec3 now = Position(a, "upperarm_l");
    const float wanted = glm::length(far_target - now);
    const float placed = glm::length(Position(a, "hand_l") - now);
    EXPECT_NEAR(placed, soft + band * (1.0f - std::exp(-(wanted - soft) / band)), 1e-4f * reach);
    EXPECT_LT(placed, wanted);
  }
}

glm::vec3 HeadForward(const GraphInstance& i) {
  const glm::mat4 m = Models(i)[Slot(i.graph(), "head")];
  return glm::normalize(glm::vec3(m * glm::vec4(0, 0, 1, 0)));
}

TEST(GraphIk, LookAtRespectsItsAngleLimit) {
  std::string text(kIk);
  text.replace(text.rfind("weight = 0.0"), 12, "weight = 1.0");
  const auto g = Load(text);
  ASSERT_NE(g, nullptr);
  const auto reference = Load(kIk);  // look at weight 0: the animated head
  GraphInstance a(g), animated(reference);
  const int look = a.FindTarget("look");
  const float limit = glm::radians(30.0f);
  for (int t = 0; t < 60; ++t) {
    a.Tick();
    animated.Tick();
    const glm::vec3 head(Models(a)[Slot(*g, "head")][3]);
    const glm::vec3 fwd = HeadForward(animated);
    // Targets at growing angles around the head, up to behind it.
    const float angle = glm::radians(3.0f * t);
    const glm::vec3 side = glm::normalize(glm::cross(fwd, glm::vec3(0, 1, 0)));
    const glm::vec3 dir = std::cos(angle) * fwd + std::sin(angle) * side;
    a.SetTarget(look, head + 2.0f * dir);
    a.Tick();
    animated.Tick();
    const glm::vec3 turned = HeadForward(a), original = HeadForward(animated);
    const float moved = std::acos(std::clamp(glm::dot(turned, original), -1.0f, 1.0f));
    EXPECT_LE(moved, limit + 1e-3f) << t;
    if (angle <= limit - 2e-2f) {
      EXPECT_TRUE(a.ik_report(2).reached)
          << t << " moved " << moved << " active " << a.ik_report(2).active << " w "
          << a.ik_report(2).weight;
    } else if (angle >= limit + 2e-2f) {
      EXPECT_FALSE(a.ik_report(2).reached) << t;
      EXPECT_NEAR(moved, limit, 1e-3f) << t;  // turned as far as allowed
    }
  }
}

TEST(GraphIk, JointSourceAndVec2PlaneSource) {
  // A look-at that follows the left hand, and a two-bone node reaching a point in front of the
  // head given by a vec2 parameter in the xy plane.
  const auto g = Load(R"toml(
[params.p]
type = "vec2"
default = [-0.25, 1.3]

[[ik]]
name = "follow"
kind = "aim"
joint = "head"
target = { joint = "hand_l", offset = [0.0, 0.0, 0.0] }

[[ik]]
name = "reach"
kind = "two_bone"
start = "upperarm_r"
mid = "lowerarm_r"
end = "hand_r"
target = { param = "p", plane = "xy", offset = [0.0, 0.0, 0.3] }
)toml");
  ASSERT_NE(g, nullptr);
  GraphInstance a(g);
  a.Tick();
  EXPECT_TRUE(a.ik_report(0).reached);
  const glm::vec3 to_hand = glm::normalize(Position(a, "hand_l") - Position(a, "head"));
  EXPECT_GT(glm::dot(HeadForward(a), to_hand), 1.0f - 1e-6f);
  EXPECT_EQ(a.ik_report(1).target, glm::vec3(-0.25f, 1.3f, 0.3f));
  EXPECT_TRUE(a.ik_report(1).reached);
  EXPECT_LE(glm::length(Position(a, "hand_r") - glm::vec3(-0.25f, 1.3f, 0.3f)), 1e-4f);
}

TEST(GraphIk, SetTargetChecksItsInput) {
  const auto g = Load(kIk);
  ASSERT_NE(g, nullptr);
  GraphInstance a(g);
  EXPECT_EQ(a.SetTarget(-1, glm::vec3(0.0f)), SetStatus::kUnknown);
  EXPECT_EQ(a.SetTarget(3, glm::vec3(0.0f)), SetStatus::kUnknown);
  EXPECT_EQ(a.SetTarget(0, glm::vec3(std::nanf(""), 0, 0)), SetStatus::kWrongType);
  EXPECT_FALSE(a.target_set(0));
  EXPECT_EQ(a.SetTarget(0, glm::vec3(0.0f), 2.0f), SetStatus::kClamped);
  EXPECT_EQ(a.SetTarget(0, glm::vec3(1e9f, 0, 0)), SetStatus::kClamped);
  EXPECT_EQ(a.SetTarget(0, glm::vec3(0.0f), std::nanf("")), SetStatus::kClamped);
  EXPECT_TRUE(a.target_set(0));
  a.ClearTarget(0);
  a.ClearTarget(99);  // ignored
  EXPECT_FALSE(a.target_set(0));
  // Far and degenerate targets: the pose stays finite.
  for (const glm::vec3& p : {glm::vec3(1e5f), glm::vec3(0.0f), glm::vec3(0.0f, 1.2f, 0.0f)}) {
    for (int s = 0; s < a.num_targets(); ++s) a.SetTarget(s, p);
    a.Tick();
    for (const glm::mat4& m : a.palette()) {
      for (int c = 0; c < 4; ++c) {
        for (int r = 0; r < 3; ++r) ASSERT_TRUE(std::isfinite(m[c][r]));
      }
    }
  }
}

// Byte offset of the IK target-slot section in a snapshot of `i` (anim/graph/snapshot.h): after
// the header, the parameters (2 values of 16 bytes each), the triggers and the machine stacks.
size_t IkSectionOffset(const GraphInstance& i) {
  const GraphDef& g = i.graph();
  size_t at = 4 + 4 + 8 + 8 + 4 + g.params.size() * 32 + 8 + kMaxTriggers * 4 + 4;
  for (size_t slot = 0; slot < g.machine_slots.size(); ++slot) {
    at += 4 + 8 + static_cast<size_t>(i.machine_state(static_cast<int>(slot)).count) * 40;
  }
  return at;
}

TEST(GraphIk, SnapshotRestoreWithIkContinuesBitForBit) {
  const auto g = Load(kIk);
  ASSERT_NE(g, nullptr);
  auto inputs = [&](int t, GraphInstance& i) {
    const float a = 0.07f * t;
    if (t == 2) i.SetFloat(g->FindParam("speed"), 2.0f);
    if (t % 3 == 0) {
      i.SetTarget(i.FindTarget("hand_l"), glm::vec3(0.35f + 0.1f * std::sin(a), 1.0f, 0.25f),
                  0.5f + 0.5f * std::cos(a) * std::cos(a));
    }
    if (t == 40) i.ClearTarget(i.FindTarget("hand_l"));
    Value v;
    v.x = -0.3f + 0.1f * std::cos(a);
    v.y = 1.1f + 0.1f * std::sin(a);
    v.z = 0.25f;
    i.SetParam(g->FindParam("reach_at"), v);
    if (t == 60) i.SetTarget(i.FindTarget("look"), glm::vec3(1.0f, 1.7f, 1.0f));
  };
  std::vector<uint64_t> expected;
  GraphInstance plain(g);
  for (int t = 0; t < 100; ++t) {
    inputs(t, plain);
    plain.Tick();
    expected.push_back(plain.PoseHash());
  }
  EXPECT_NE(expected[20], expected[21]);
  for (int k : {0, 9, 37, 41, 59, 60, 77}) {
    GraphInstance before(g);
    for (int t = 0; t <= k; ++t) {
      inputs(t, before);
      before.Tick();
    }
    const std::string bytes = before.Snapshot();
    GraphInstance after(g);
    std::string error;
    ASSERT_TRUE(after.Restore(bytes, &error)) << error;
    EXPECT_EQ(after.Snapshot(), bytes);
    for (int t = k + 1; t < 100; ++t) {
      inputs(t, after);
      after.Tick();
      ASSERT_EQ(after.PoseHash(), expected[t]) << "restored after " << k << ", tick " << t;
    }
  }
  // The warm start is state: a fresh instance solving the same tick from scratch differs.
  GraphInstance cold(g), warm(g);
  for (int t = 0; t < 30; ++t) {
    inputs(t, warm);
    warm.Tick();
  }
  std::string bytes = warm.Snapshot();
  // Reset the warm-start quaternions to identity and restore.
  const int n = g->ik_warm_quats;
  ASSERT_GT(n, 0);
  const size_t warm_at = IkSectionOffset(warm) + 4 + 17 * g->target_slots.size() + 4;
  for (int q = 0; q < n; ++q) {
    const float id[4] = {1.0f, 0.0f, 0.0f, 0.0f};
    std::memcpy(&bytes[warm_at + 16 * q], id, 16);
  }
  std::string error;
  ASSERT_TRUE(cold.Restore(bytes, &error)) << error;
  inputs(30, warm);
  inputs(30, cold);
  warm.Tick();
  cold.Tick();
  EXPECT_NE(warm.PoseHash(), cold.PoseHash());
  EXPECT_LT(warm.ik_report(1).iterations, cold.ik_report(1).iterations);
}

TEST(GraphIk, RefusesDamagedIkState) {
  const auto g = Load(kIk);
  ASSERT_NE(g, nullptr);
  GraphInstance a(g);
  a.SetTarget(0, glm::vec3(0.3f, 1.0f, 0.3f));
  a.Tick();
  const std::string good = a.Snapshot();
  auto refused = [&](const std::string& bytes, const std::string& part) {
    GraphInstance b(g);
    std::string error;
    EXPECT_FALSE(b.Restore(bytes, &error));
    EXPECT_NE(error.find(part), std::string::npos) << error;
  };
  const size_t slots_at = IkSectionOffset(a) + 4;
  const size_t warm_at = slots_at + 3 * 17 + 4;
  std::string bad = good;
  const float two = 2.0f;
  std::memcpy(&bad[warm_at], &two, 4);
  refused(bad, "unit quaternion");
  bad = good;
  bad[slots_at] = 2;
  refused(bad, "set flag");
  bad = good;
  const float nan = std::nanf("");
  std::memcpy(&bad[slots_at + 1], &nan, 4);
  refused(bad, "target out of range");
  bad = good;
  std::memcpy(&bad[slots_at + 13], &two, 4);
  refused(bad, "weight");
  bad = good;
  const float half = 0.5f;
  std::memcpy(&bad[slots_at + 17 + 13], &half, 4);  // slot 1 is not set but has a weight
  refused(bad, "not set");
  refused(good.substr(0, good.size() - 1), "truncated");
}

TEST(GraphIk, LoaderReportsProblemsWithTheirPlace) {
  auto problems_of = [](std::string_view extra) {
    std::vector<std::string> problems;
    EXPECT_EQ(Load(extra, &problems), nullptr) << extra;
    std::string all;
    for (const std::string& p : problems) all += p + "\n";
    return all;
  };
  auto expect = [&](std::string_view extra, const std::string& part) {
    const std::string all = problems_of(extra);
    EXPECT_NE(all.find(part), std::string::npos) << all;
  };
  expect("[[ik]]\nname = \"a\"\nkind = \"spline\"\ntarget = [0, 1, 0]\n",
         "ik.graph.toml: ik[0].kind: unknown kind 'spline'");
  expect("[[ik]]\nname = \"a\"\nkind = \"aim\"\njoint = \"skull\"\ntarget = [0, 1, 0]\n",
         "ik[0].joint: unknown joint 'skull'");
  expect(
      "[[ik]]\nname = \"a\"\nkind = \"two_bone\"\nstart = \"hand_l\"\nmid = \"lowerarm_l\"\n"
      "end = \"upperarm_l\"\ntarget = [0, 1, 0]\n",
      "ik[0].mid: must be below start");
  expect(
      "[[ik]]\nname = \"a\"\nkind = \"chain\"\nstart = \"hand_l\"\nend = \"head\"\n"
      "target = [0, 1, 0]\n",
      "ik[0].end: must be below start");
  expect("[[ik]]\nname = \"a\"\nkind = \"aim\"\njoint = \"head\"\n", "ik[0].target: missing");
  expect("[[ik]]\nname = \"a\"\nkind = \"aim\"\njoint = \"head\"\ntarget = { param = \"speed\" }\n",
         "ik[0].target.param: 'speed' is float, a target needs a vec3 or vec2 parameter");
  expect("[[ik]]\nname = \"a\"\nkind = \"aim\"\njoint = \"head\"\ntarget = { param = \"nope\" }\n",
         "ik[0].target.param: unknown parameter 'nope'");
  expect("[[ik]]\nname = \"a\"\nkind = \"aim\"\njoint = \"head\"\ntarget = [0, 1]\n",
         "ik[0].target: must be [x, y, z]");
  expect(
      "[[ik]]\nname = \"a\"\nkind = \"aim\"\njoint = \"head\"\ntarget = { slot = \"s\" }\n"
      "pole = [0, 0, 1]\n",
      "ik[0].pole: unknown key");
  expect(
      "[[ik]]\nname = \"a\"\nkind = \"aim\"\njoint = \"head\"\ntarget = { slot = \"s\" }\n"
      "max_angle_degrees = 200\n",
      "ik[0].max_angle_degrees: out of range [0, 180]");
  expect(
      "[[ik]]\nname = \"a\"\nkind = \"aim\"\njoint = \"head\"\ntarget = { slot = \"s\" }\n"
      "weight = \"speed > 1\"\n",
      "ik[0].weight: must be a float expression, got bool");
  expect(
      "[[ik]]\nname = \"a\"\nkind = \"aim\"\njoint = \"head\"\ntarget = { slot = \"s\" }\n"
      "[[ik]]\nname = \"a\"\nkind = \"aim\"\njoint = \"neck\"\ntarget = { slot = \"s\" }\n",
      "ik[1].name: duplicate IK node name 'a'");
  expect(
      "[[ik]]\nname = \"a\"\nkind = \"chain\"\nstart = \"pelvis\"\nend = \"head\"\n"
      "target = { slot = \"s\" }\nmax_iterations = 0\n",
      "ik[0].max_iterations: out of range [1, 256]");
  expect(
      "[params.v]\ntype = \"vec3\"\ndefault = [1, 2]\n"
      "[[ik]]\nname = \"a\"\nkind = \"aim\"\njoint = \"head\"\ntarget = { param = \"v\" }\n",
      "params.v.default: must be [x, y, z]");
  expect(
      "[params.v]\ntype = \"vec3\"\n"
      "[[ik]]\nname = \"a\"\nkind = \"aim\"\njoint = \"head\"\n"
      "target = { param = \"v\", plane = \"xy\" }\n",
      "ik[0].target.plane: only for a vec2 parameter");
}

TEST(GraphIk, TicksNeverAllocate) {
  const auto g = Load(kIk);
  ASSERT_NE(g, nullptr);
  GraphInstance a(g);
  a.Tick();
  const long before = posecast::test::AllocationCount();
  for (int t = 0; t < 300; ++t) {
    a.SetTarget(0, glm::vec3(0.3f, 1.0f + 0.001f * t, 0.3f));
    a.SetTarget(2, glm::vec3(1.0f, 1.6f, 1.0f), 0.5f);
    if (t == 100) a.ClearTarget(0);
    if (t == 150) a.Advance(4);
    a.Tick();
  }
  EXPECT_EQ(posecast::test::AllocationCount() - before, 0);
}

// --- the tool: `posecast graph run --inputs` sets target slots ---

std::vector<std::string> RunTool(const std::string& args, int* status) {
  const auto tool = posecast::testing::BinaryDir() / "server/posecast";
  FILE* pipe = ::popen((tool.string() + " " + args + " 2>/dev/null").c_str(), "r");
  std::vector<std::string> lines;
  if (pipe == nullptr) return lines;
  std::string out;
  char buffer[4096];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) out.append(buffer, n);
  const int raw = ::pclose(pipe);
  *status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

TEST(GraphIk, ToolInputsSetTheDefaultLookSlotAndSnapshotsKeepIt) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("posecast_graph_ik_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto inputs = (dir / "inputs.jsonl").string();
  std::ofstream(inputs) << "{\"tick\":5,\"target\":{\"look\":[0.8,1.7,1.0]}}\n"
                           "{\"tick\":20,\"target\":{\"look\":[-0.8,1.2,1.0,0.5]}}\n"
                           "{\"tick\":40,\"target\":{\"look\":null}}\n";
  int status = -1;
  const auto plain = RunTool("graph run default --ticks 60", &status);
  ASSERT_EQ(status, 0);
  const auto looking = RunTool("graph run default --ticks 60 --inputs " + inputs, &status);
  ASSERT_EQ(status, 0);
  ASSERT_EQ(looking.size(), 60u);
  // Before tick 5 and after the slot is cleared (tick 40) the lines are the plain run's; in
  // between the head turns, so the pose hashes differ.
  for (int t = 0; t < 60; ++t) {
    if (t < 5 || t >= 40) {
      EXPECT_EQ(looking[t], plain[t]) << t;
    } else {
      EXPECT_NE(looking[t], plain[t]) << t;
    }
  }
  for (int k : {10, 25}) {
    const auto resumed = RunTool("graph run default --ticks 60 --inputs " + inputs +
                                     " --snapshot-at " + std::to_string(k) + " --restore",
                                 &status);
    EXPECT_EQ(status, 0);
    EXPECT_EQ(resumed, looking) << "--snapshot-at " << k;
  }
  std::filesystem::remove_all(dir);
}

// --- vec3 parameters ---

TEST(GraphVec3, ParamsClampSmoothAndReadInExpressions) {
  const auto g = Load(R"toml(
[params.aim]
type = "vec3"
default = [1.0, 2.0, 3.0]
range = [-5.0, 5.0]
smooth_seconds = 0.05

[[ik]]
name = "n"
kind = "aim"
joint = "head"
target = { param = "aim" }
weight = "clamp(length(aim) - aim.z + aim.x * 0.0 - (aim * 2.0 - aim - aim).y, 0.0, 1.0)"
)toml");
  ASSERT_NE(g, nullptr);
  const int p = g->FindParam("aim");
  ASSERT_GE(p, 0);
  EXPECT_EQ(g->params[p].signature.type, ValueType::kVec3);
  GraphInstance a(g);
  EXPECT_EQ(a.param_value(p).z, 3.0f);
  Value v;
  v.x = 0.0f;
  v.y = 0.0f;
  v.z = 9.0f;
  EXPECT_EQ(a.SetParam(p, v), SetStatus::kClamped);
  a.Tick();
  EXPECT_GT(a.param_value(p).z, 3.0f);  // smoothing towards 5
  EXPECT_LT(a.param_value(p).z, 5.0f);
  for (int t = 0; t < 200; ++t) a.Tick();
  EXPECT_NEAR(a.param_value(p).z, 5.0f, 1e-4f);
  // length(aim) - aim.z = 0 for (0, 0, 5): weight 0.
  EXPECT_FALSE(a.ik_report(0).active);
  v.x = 3.0f;
  v.z = 4.0f;
  a.SetParam(p, v);
  for (int t = 0; t < 200; ++t) a.Tick();
  EXPECT_TRUE(a.ik_report(0).active);  // length 5 - 4 = 1
  EXPECT_NEAR(a.ik_report(0).weight, 1.0f, 1e-3f);
}

}  // namespace
}  // namespace posecast::graph
