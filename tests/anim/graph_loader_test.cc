// Loading and validation: every problem is reported at once with its place; good graphs load.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "anim/graph/default_graph.h"
#include "anim/graph/graph_rig.h"
#include "tests/anim/graph_test_rig.h"
#include "tests/test_support.h"

namespace posecast::graph {
namespace {

std::vector<std::string> Problems(std::string_view text) {
  LoadResult result = LoadGraph(text, "bad.graph.toml", testing::MakeTestRig());
  EXPECT_EQ(result.graph, nullptr) << "a graph with problems must be refused";
  return result.problems;
}

bool Has(const std::vector<std::string>& problems, const std::string& line) {
  return std::find(problems.begin(), problems.end(), line) != problems.end();
}

std::string Dump(const std::vector<std::string>& problems) {
  std::string out;
  for (const std::string& p : problems) out += p + "\n";
  return out;
}

// One file with one of each listed mistake: all of them are reported in a single load.
constexpr std::string_view kManyMistakes = R"toml(
rig = "test"
[params.speed]
type = "float"
range = [0.0, 8.0]
[params.unused_one]
type = "bool"
[params.jump]
type = "trigger"
[clips.walk]
source = "walk_missing"
[clips.a]
source = "a"
loop = "once"
[clips.b]
index = 1
[masks.upper]
include = [{ joint = "spline", taper = 1 }]
[[layers]]
name = "base"
machine = "loco"
mask = "upper"
[machines.loco]
entry = "idle"
[machines.loco.states.idle]
clip = "a"
[machines.loco.states.move]
clip = "b"
[machines.loco.states.island]
clip = "b"
[machines.loco.states.ghost]
clip = "nope"
[[machines.loco.transitions]]
from = "idle"
to = "move"
when = "speed > 0.1 && consume(jump)"
[[machines.loco.transitions]]
from = "move"
to = "idle"
when = "speed + 1"
[[machines.loco.transitions]]
from = "move"
to = "idle"
when = "sped < 0.05"
[[machines.loco.transitions]]
from = "idle"
to = "move"
exit_time_normalized = 1.5
[[machines.loco.transitions]]
from = "idle"
to = "move"
exit_time_seconds = 2.0
exit_time = 0.5
)toml";

TEST(GraphLoad, ReportsEveryProblemAtOnceWithItsPlace) {
  const std::vector<std::string> p = Problems(kManyMistakes);
  const std::string all = Dump(p);
  EXPECT_TRUE(Has(p, "bad.graph.toml: clips.walk.source: unknown clip 'walk_missing' in the rig"))
      << all;
  EXPECT_TRUE(Has(p, "bad.graph.toml: machines.loco.states.ghost.clip: unknown clip 'nope'"))
      << all;
  EXPECT_TRUE(Has(p, "bad.graph.toml: masks.upper.include[0]: unknown joint 'spline'")) << all;
  EXPECT_TRUE(Has(p, "bad.graph.toml: machines.loco.transitions[2].when: unknown parameter 'sped'"))
      << all;
  EXPECT_TRUE(Has(p,
                  "bad.graph.toml: machines.loco.transitions[1].when: must be a bool "
                  "expression, got float"))
      << all;
  EXPECT_TRUE(Has(p,
                  "bad.graph.toml: machines.loco.states.island: unreachable from entry state "
                  "'idle'"))
      << all;
  EXPECT_TRUE(Has(p,
                  "bad.graph.toml: machines.loco.states.ghost: unreachable from entry state "
                  "'idle'"))
      << all;
  EXPECT_TRUE(Has(p,
                  "bad.graph.toml: machines.loco.transitions[3].exit_time_normalized: 1.5 is "
                  "past the end of state 'idle' (its motion does not loop)"))
      << all;
  EXPECT_TRUE(Has(p,
                  "bad.graph.toml: machines.loco.transitions[4].exit_time_seconds: 2 s is "
                  "past the end of clip 'a' (1 s at this speed)"))
      << all;
  EXPECT_TRUE(Has(p, "bad.graph.toml: machines.loco.transitions[4].exit_time: unknown key")) << all;
  EXPECT_TRUE(Has(p,
                  "bad.graph.toml: params.unused_one: parameter 'unused_one' is declared but "
                  "never used"))
      << all;
  EXPECT_FALSE(Has(p,
                   "bad.graph.toml: params.speed: parameter 'speed' is declared but never "
                   "used"))
      << all;
}

TEST(GraphLoad, StructuralProblems) {
  auto p = Problems("rig = \"test\"\n[[layers]]\nname = \"x\"\nmachine = \"none\"\n");
  EXPECT_TRUE(Has(p, "bad.graph.toml: layers[0].machine: unknown machine 'none'")) << Dump(p);
  p = Problems(
      "rig = \"test\"\ntick_hz = 500\n[[layers]]\nname = \"x\"\nmachine = \"m\"\n"
      "[machines.m]\nentry = \"s\"\n[machines.m.states.s]\nmachine = \"m\"\n");
  EXPECT_TRUE(Has(p, "bad.graph.toml: tick_hz: out of range [10, 240]: 500")) << Dump(p);
  EXPECT_TRUE(Has(p,
                  "bad.graph.toml: machines.m.states.s.machine: machines nest in a cycle: "
                  "m -> m"))
      << Dump(p);
  p = Problems(
      "rig = \"test\"\n[clips.a]\nsource = \"a\"\n[[layers]]\nname = \"x\"\n"
      "machine = \"m\"\n[machines.m]\nentry = \"s\"\n[machines.m.states.s]\n"
      "blend2d = { by = \"1.0\", samples = [{ clip = \"a\", at = [0, 0] }, "
      "{ clip = \"a\", at = [1, 1] }, { clip = \"a\", at = [2, 2] }] }\n"
      "[machines.unused]\nentry = \"t\"\n[machines.unused.states.t]\n");
  EXPECT_TRUE(Has(p,
                  "bad.graph.toml: machines.m.states.s.blend2d.by: must be a vec2 expression, "
                  "got float"))
      << Dump(p);
  EXPECT_TRUE(Has(p,
                  "bad.graph.toml: machines.m.states.s.blend2d.samples: all samples are "
                  "collinear: no triangle to blend on"))
      << Dump(p);
  EXPECT_TRUE(Has(p,
                  "bad.graph.toml: machines.unused: machine 'unused' is not used by any layer "
                  "or state"))
      << Dump(p);
  p = Problems("rig = \"test\"\n[[layers]\n");
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].rfind("bad.graph.toml: line 2: ", 0), 0u) << p[0];
}

TEST(GraphLoad, DefaultGraphLoadsOnTheDefaultCharacter) {
  LoadResult result = LoadGraphWithRig(DefaultGraphToml(), "default.graph.toml", ".", "");
  ASSERT_NE(result.graph, nullptr) << Dump(result.problems);
  const GraphDef& g = *result.graph;
  const int speed = g.FindParam("speed");
  ASSERT_GE(speed, 0);
  EXPECT_EQ(g.params[speed].signature.type, ValueType::kFloat);
  EXPECT_EQ(g.params[speed].min, 0.0f);
  EXPECT_EQ(g.params[speed].max, 8.0f);
  ASSERT_EQ(g.layers.size(), 2u);
  EXPECT_EQ(g.layers[0].name, "base");
  const MachineDef& base = g.machines[g.layers[0].machine];
  EXPECT_EQ(base.states[base.entry].name, "idle");
}

TEST(GraphLoad, FoxExampleLoadsOnFox) {
  POSECAST_REQUIRE_SHARED("assets");
  const auto graph_path = posecast::testing::SourceDir() / "tests/graphs/fox.graph.toml";
  const auto fox = posecast::testing::SharedDir() / "assets/Fox.glb";
  LoadResult result = LoadGraphFile(graph_path, fox.string());
  ASSERT_NE(result.graph, nullptr) << Dump(result.problems);
  EXPECT_EQ(result.graph->rig->skeleton.num_joints(), 24);
}

}  // namespace
}  // namespace posecast::graph
