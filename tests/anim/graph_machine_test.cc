// Machine semantics on the synthetic rig (graph_test_rig.h): when transitions fire, crossfade
// weights, interruption, triggers, blend-space weights, events.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "tests/anim/graph_test_rig.h"

namespace posecast::graph {
namespace {

using testing::LoadTestGraph;
using testing::SpineAngle;
using testing::StateWeight;

// 10 Hz so a tick is 0.1 s; idle -> move takes 0.5 s = 5 ticks, linear.
constexpr std::string_view kTwoStates = R"toml(
rig = "test"
tick_hz = 10
[params.go]
type = "bool"
[params.jump]
type = "trigger"
ttl_ticks = 3
[clips.a]
source = "a"
[clips.b]
source = "b"
[[layers]]
name = "base"
machine = "m"
[machines.m]
entry = "idle"
[machines.m.states.idle]
clip = "a"
[machines.m.states.move]
clip = "b"
[machines.m.states.hop]
clip = "a"
[[machines.m.transitions]]
from = "idle"
to = "move"
when = "go"
duration_seconds = 0.5
[[machines.m.transitions]]
from = "move"
to = "idle"
when = "!go"
duration_seconds = 0.5
[[machines.m.transitions]]
from = ["idle", "move"]
to = "hop"
when = "consume(jump)"
priority = 5
[[machines.m.transitions]]
from = "hop"
to = "idle"
exit_time_normalized = 1.0
)toml";

Value Bool(bool b) {
  Value v;
  v.i = b ? 1 : 0;
  return v;
}

TEST(GraphTransition, FiresOnTheTickItsConditionBecomesTrue) {
  auto graph = LoadTestGraph(kTwoStates);
  ASSERT_NE(graph, nullptr);
  GraphInstance instance(graph);
  const int go = graph->FindParam("go");
  for (int tick = 0; tick < 5; ++tick) {
    instance.Tick();
    EXPECT_TRUE(instance.started().empty()) << tick;
    EXPECT_FLOAT_EQ(StateWeight(instance, 0, "idle"), 1.0f);
  }
  instance.SetParam(go, Bool(true));
  instance.Tick();
  EXPECT_EQ(instance.tick(), 5);
  ASSERT_EQ(instance.started().size(), 1u);
  EXPECT_EQ(*instance.started()[0], "base:idle->move");
}

TEST(GraphTransition, CrossfadeWeightsOverItsDuration) {
  auto graph = LoadTestGraph(kTwoStates);
  ASSERT_NE(graph, nullptr);
  GraphInstance instance(graph);
  instance.SetParam(graph->FindParam("go"), Bool(true));
  instance.Tick();  // tick 0: starts, incoming weight 0
  EXPECT_TRUE(testing::Started(instance, "base:idle->move"));
  EXPECT_FLOAT_EQ(StateWeight(instance, 0, "move"), 0.0f);
  for (int k = 1; k <= 5; ++k) {
    instance.Tick();
    const float w = k / 5.0f;
    EXPECT_NEAR(StateWeight(instance, 0, "move"), w, 1e-6) << k;
    EXPECT_NEAR(StateWeight(instance, 0, "idle"), k == 5 ? 0.0f : 1.0f - w, 1e-6) << k;
    EXPECT_EQ(testing::Finished(instance, "base:idle->move"), k == 5) << k;
    // Both clips run on their own clocks; rotations about one axis slerp as angles lerp:
    // a (1 s, 0.4 rad) has played k/10 s since tick 0, b (2 s, 0.8 rad) as long.
    const float angle_a = 0.4f * (k * 0.1f);
    const float angle_b = 0.8f * (k * 0.1f) / 2.0f;
    EXPECT_NEAR(SpineAngle(instance), (1.0f - w) * angle_a + w * angle_b, 1e-5) << k;
  }
  instance.Tick();
  EXPECT_TRUE(instance.finished().empty());
  EXPECT_EQ(instance.machine_state(0).count, 1);
}

TEST(GraphTransition, InterruptionBlendsFromTheLiveOutput) {
  auto graph = LoadTestGraph(kTwoStates);
  ASSERT_NE(graph, nullptr);
  GraphInstance instance(graph);
  const int go = graph->FindParam("go");
  instance.SetParam(go, Bool(true));
  instance.Tick();  // 0: idle -> move starts
  instance.Tick();  // 1: move at 0.2
  instance.Tick();  // 2: move at 0.4
  instance.SetParam(go, Bool(false));
  instance.Tick();  // 3: move -> idle starts over the running fade (which keeps going)
  EXPECT_TRUE(testing::Started(instance, "base:move->idle"));
  ASSERT_EQ(instance.machine_state(0).count, 3);
  instance.Tick();  // 4: lower fade at 0.8, new idle entry at 0.2
  // idle(entry) <- move at 0.8 <- idle(new) at 0.2: the interrupted fade is still advancing.
  const float lower = 0.8f, upper = 0.2f;
  EXPECT_NEAR(StateWeight(instance, 0, "move"), lower * (1 - upper), 1e-6);
  EXPECT_NEAR(StateWeight(instance, 0, "idle"), (1 - lower) * (1 - upper) + upper, 1e-6);
  const float a_old = 0.4f * 0.4f;     // first idle, 0.4 s into clip a
  const float b = 0.8f * 0.4f / 2.0f;  // move, 0.4 s into clip b
  const float a_new = 0.4f * 0.1f;     // second idle, 0.1 s into clip a
  const float below = (1 - lower) * a_old + lower * b;
  EXPECT_NEAR(SpineAngle(instance), (1 - upper) * below + upper * a_new, 1e-5);
}

TEST(GraphTrigger, ConsumedOnceByTheTransitionThatFires) {
  auto graph = LoadTestGraph(kTwoStates);
  ASSERT_NE(graph, nullptr);
  GraphInstance instance(graph);
  const int jump = graph->FindParam("jump");
  instance.Tick();
  instance.Fire(jump);
  instance.Tick();
  EXPECT_TRUE(testing::Started(instance, "base:[...]->hop"));
  EXPECT_FALSE(instance.trigger_pending(jump));
  // hop lasts clip a (1 s = 10 ticks) then returns; the trigger does not fire again.
  for (int k = 0; k < 9; ++k) {
    instance.Tick();
    EXPECT_TRUE(instance.started().empty()) << k;
  }
  instance.Tick();
  EXPECT_TRUE(testing::Started(instance, "base:hop->idle"));
  instance.Tick();
  EXPECT_TRUE(instance.started().empty());
}

TEST(GraphTrigger, ExpiresAfterItsTtlWhenNothingConsumesIt) {
  // hop cannot be left for 10 ticks, and hop -> hop is not declared, so a trigger fired while
  // in hop is never consumed: it is pending for ttl_ticks = 3 evaluated ticks, then gone.
  auto graph = LoadTestGraph(kTwoStates);
  ASSERT_NE(graph, nullptr);
  GraphInstance instance(graph);
  const int jump = graph->FindParam("jump");
  instance.Fire(jump);
  instance.Tick();  // 0: enters hop, consumes
  instance.Fire(jump);
  for (int k = 0; k < 3; ++k) {
    EXPECT_TRUE(instance.trigger_pending(jump)) << k;
    instance.Tick();
  }
  EXPECT_FALSE(instance.trigger_pending(jump));
  for (int k = 0; k < 10; ++k) instance.Tick();
  EXPECT_EQ(StateWeight(instance, 0, "idle"), 1.0f);  // back in idle, not hopping again
}

constexpr std::string_view kEvents = R"toml(
rig = "test"
tick_hz = 10
[params.go]
type = "bool"
[clips.a]
source = "a"
events = [{ name = "quarter", at = 0.25 }, { name = "start", at = 0.0 }]
[clips.pp]
source = "b"
loop = "pingpong"
events = [{ name = "pp", at = 0.75 }]
[[layers]]
name = "base"
machine = "m"
[[layers]]
name = "second"
machine = "n"
weight = "go ? 1.0 : 0.0"
[machines.m]
entry = "s"
[machines.m.states.s]
clip = "a"
[machines.n]
entry = "s"
[machines.n.states.s]
clip = "pp"
)toml";

struct Seen {
  std::string name;
  int64_t tick;
  float sub_tick;
};

std::vector<Seen> Collect(const GraphInstance& instance) {
  std::vector<Seen> out;
  for (const GraphEvent& e : instance.events()) out.push_back({*e.name, e.tick, e.sub_tick});
  return out;
}

TEST(GraphEvents, OncePerCrossingWithExactTickAcrossLoops) {
  auto graph = LoadTestGraph(kEvents);
  ASSERT_NE(graph, nullptr);
  GraphInstance instance(graph);
  std::vector<Seen> all;
  for (int k = 0; k < 30; ++k) {
    instance.Tick();
    for (const Seen& s : Collect(instance)) {
      if (s.name != "pp") all.push_back(s);
    }
  }
  // Clip a: 1 s at 10 Hz. "start" at 0 s, 1 s, 2 s (ticks 0, 10, 20); "quarter" at 0.25 s +
  // n s, half-way between ticks 2 and 3 (+10 n).
  ASSERT_EQ(all.size(), 6u);
  const int64_t expected_ticks[] = {0, 2, 10, 12, 20, 22};
  for (size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(all[i].name, i % 2 == 0 ? "start" : "quarter") << i;
    EXPECT_EQ(all[i].tick, expected_ticks[i]) << i;
    EXPECT_NEAR(all[i].sub_tick, i % 2 == 0 ? 0.0f : 0.5f, 1e-5) << i;
  }
}

TEST(GraphEvents, SkippedTicksKeepExactTimes) {
  auto graph = LoadTestGraph(kEvents);
  ASSERT_NE(graph, nullptr);
  GraphInstance instance(graph);
  instance.Tick();       // tick 0
  instance.Advance(25);  // straight to tick 25: crossings at 0.25, 1.0, 1.25, 2.0, 2.25 s
  EXPECT_EQ(instance.tick(), 25);
  std::vector<Seen> seen;
  for (const Seen& s : Collect(instance)) {
    if (s.name != "pp") seen.push_back(s);
  }
  ASSERT_EQ(seen.size(), 5u);
  const int64_t ticks[] = {2, 10, 12, 20, 22};
  for (size_t i = 0; i < seen.size(); ++i) {
    EXPECT_EQ(seen[i].tick, ticks[i]) << i;
    EXPECT_NEAR(seen[i].sub_tick, i % 2 == 0 ? 0.5f : 0.0f, 1e-4) << i;
  }
  // Sorted by (tick, sub_tick, source).
  for (size_t i = 1; i < instance.events().size(); ++i) {
    const GraphEvent& a = instance.events()[i - 1];
    const GraphEvent& b = instance.events()[i];
    EXPECT_TRUE(a.tick < b.tick || (a.tick == b.tick && a.sub_tick <= b.sub_tick));
  }
}

TEST(GraphEvents, PingPongCrossesGoingAndComing) {
  auto graph = LoadTestGraph(kEvents);
  ASSERT_NE(graph, nullptr);
  GraphInstance instance(graph);
  std::vector<Seen> seen;
  for (int k = 0; k < 41; ++k) {
    instance.Tick();
    for (const Seen& s : Collect(instance)) {
      if (s.name == "pp") seen.push_back(s);
    }
  }
  // Clip b is 2 s; ping-pong normalised time 0.75 is reached at 1.5 s (going) and 2.5 s
  // (coming back), then 5.5 s... within 4 s: ticks 15 and 25 exactly.
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0].tick, 15);
  EXPECT_EQ(seen[1].tick, 25);
}

constexpr std::string_view kNested = R"toml(
rig = "test"
tick_hz = 10
[params.up]
type = "bool"
[clips.a]
source = "a"
[clips.b]
source = "b"
[clips.c]
source = "c"
[[layers]]
name = "base"
machine = "outer"
[machines.outer]
entry = "ground"
[machines.outer.states.ground]
clip = "a"
tags = ["calm"]
[machines.outer.states.air]
machine = "air"
[[machines.outer.transitions]]
from = "@calm"
to = "air"
when = "up"
[[machines.outer.transitions]]
from = "*"
to = "ground"
when = "!up"
[machines.air]
entry = "rise"
[machines.air.states.rise]
clip = "c"
[machines.air.states.fall]
clip = "b"
[[machines.air.transitions]]
from = "rise"
to = "fall"
exit_time_normalized = 1.0
)toml";

TEST(GraphNested, NestedMachineRunsInsideItsStateAndResetsOnEntry) {
  auto graph = LoadTestGraph(kNested);
  ASSERT_NE(graph, nullptr);
  GraphInstance instance(graph);
  const int up = graph->FindParam("up");
  instance.SetParam(up, Bool(true));
  instance.Tick();
  EXPECT_TRUE(testing::Started(instance, "base:@calm->air"));
  EXPECT_FLOAT_EQ(StateWeight(instance, 0, "air/rise"), 1.0f);
  for (int k = 0; k < 5; ++k) instance.Tick();  // rise is clip c, 0.5 s = 5 ticks
  EXPECT_TRUE(testing::Started(instance, "base:air/rise->fall"));
  EXPECT_FLOAT_EQ(StateWeight(instance, 0, "air/fall"), 1.0f);
  instance.SetParam(up, Bool(false));
  instance.Tick();
  EXPECT_TRUE(testing::Started(instance, "base:*->ground"));
  instance.SetParam(up, Bool(true));
  instance.Tick();
  EXPECT_FLOAT_EQ(StateWeight(instance, 0, "air/rise"), 1.0f);  // reset to its entry
}

}  // namespace
}  // namespace posecast::graph
