// Procedural channels ([[channels]]): a joint's rotation / translation as a function of a
// parameter, followed exactly; weight and base; load errors.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "tests/anim/graph_test_rig.h"

namespace posecast::graph {
namespace {

using testing::LoadTestGraph;

// The seed's clock: one "seconds" value drives two hands (spine: a minute hand, absolute;
// head: an hour hand on top of its rest rotation) and the leg slides with it. Clip a animates
// the spine underneath, which the channel replaces.
constexpr std::string_view kClock = R"toml(
rig = "test"
[params.seconds]
type = "float"
range = [0.0, 100000.0]
[params.blend]
type = "float"
default = 1.0
range = [0.0, 1.0]
[clips.a]
source = "a"
[[layers]]
name = "base"
machine = "m"
[machines.m]
entry = "s"
[machines.m.states.s]
clip = "a"
[[channels]]
joint = "spine"
base = "none"
rotation = { axis = [0, 0, -1], angle = "seconds * 6.2831855 / 60" }
[[channels]]
joint = "head"
rotation = { axis = [0, 0, -2], angle = "seconds * 6.2831855 / 3600" }
[[channels]]
joint = "leg"
translation = [0.5, "seconds * 0.01", "-seconds"]
weight = "blend"
)toml";

TEST(GraphChannels, FollowTheirParameterExactly) {
  auto graph = LoadTestGraph(kClock);
  ASSERT_NE(graph, nullptr);
  GraphInstance g(graph);
  const int seconds = graph->FindParam("seconds");
  const anim::Transform& head_rest = graph->rig->skeleton.rest_pose[3];
  const anim::Transform& leg_rest = graph->rig->skeleton.rest_pose[4];
  const float values[] = {0.0f, 1.0f, 7.25f, 15.0f, 59.999f, 61.0f, 3599.5f, 43200.0f, 3.0f};
  for (float s : values) {
    ASSERT_EQ(g.SetFloat(seconds, s), SetStatus::kOk);
    g.Tick();
    const glm::quat minute = glm::angleAxis(s * 6.2831855f / 60.0f, glm::vec3(0, 0, -1));
    const glm::quat hour =
        head_rest.rotation * glm::angleAxis(s * 6.2831855f / 3600.0f, glm::vec3(0, 0, -1));
    EXPECT_EQ(g.local_pose()[2].rotation, minute) << s;
    EXPECT_EQ(g.local_pose()[3].rotation, hour) << s;
    const glm::vec3 leg = leg_rest.translation + glm::vec3(0.5f, s * 0.01f, -s);
    EXPECT_EQ(g.local_pose()[4].translation, leg) << s;
    // Joints without channels keep the clip's pose (root moves with clip a).
    EXPECT_GT(g.local_pose()[0].translation.x + 1.0f, 0.0f);
  }
}

TEST(GraphChannels, WeightBlendsFromThePose) {
  auto graph = LoadTestGraph(kClock);
  ASSERT_NE(graph, nullptr);
  GraphInstance g(graph);
  g.SetFloat(graph->FindParam("seconds"), 10.0f);
  g.SetFloat(graph->FindParam("blend"), 0.0f);
  g.Tick();
  EXPECT_EQ(g.local_pose()[4].translation, graph->rig->skeleton.rest_pose[4].translation);
  g.SetFloat(graph->FindParam("blend"), 0.5f);
  g.Tick();
  const glm::vec3 full =
      graph->rig->skeleton.rest_pose[4].translation + glm::vec3(0.5f, 0.1f, -10.0f);
  const glm::vec3 half = graph->rig->skeleton.rest_pose[4].translation +
                         (full - graph->rig->skeleton.rest_pose[4].translation) * 0.5f;
  EXPECT_EQ(g.local_pose()[4].translation, half);
}

TEST(GraphChannels, ProblemsAreReported) {
  const std::string bad = std::string(kClock) + R"toml(
[[channels]]
joint = "tail"
[[channels]]
joint = "head"
rotation = { axis = [0, 0, 0], angle = "seconds > 1" }
)toml";
  LoadResult r = LoadGraph(bad, "t.toml", testing::MakeTestRig());
  EXPECT_EQ(r.graph, nullptr);
  auto has = [&](std::string_view text) {
    for (const std::string& p : r.problems) {
      if (p.find(text) != std::string::npos) return true;
    }
    return false;
  };
  EXPECT_TRUE(has("channels[3].joint: unknown joint 'tail'"));
  EXPECT_TRUE(has("channels[3]: needs a rotation or a translation"));
  EXPECT_TRUE(has("channels[4].rotation.axis"));
  EXPECT_TRUE(has("channels[4].rotation.angle: must be a float expression"));
}

}  // namespace
}  // namespace posecast::graph
