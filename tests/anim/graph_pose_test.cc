// Poses: blend-space weights, masks, additive layers, no allocation per tick, determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "anim/graph/blend_space.h"
#include "anim/graph/default_graph.h"
#include "anim/graph/graph_rig.h"
#include "tests/anim/graph_test_rig.h"
#include "tests/support/alloc_counter.h"

namespace posecast::graph {
namespace {

using testing::LoadTestGraph;
using testing::SpineAngle;

TEST(GraphBlendSpace, OneDimensionalWeightsAtAndBetweenSamples) {
  const float positions[] = {0.0f, 2.0f, 3.0f};
  float w[3];
  const float probes[] = {-1.0f, 0.0f, 0.5f, 2.0f, 2.25f, 3.0f, 7.0f};
  for (float x : probes) {
    Blend1DWeights(positions, x, w);
    EXPECT_NEAR(w[0] + w[1] + w[2], 1.0f, 1e-6f) << x;
    for (float v : w) EXPECT_GE(v, 0.0f) << x;
  }
  Blend1DWeights(positions, 2.0f, w);
  EXPECT_EQ(w[1], 1.0f);
  Blend1DWeights(positions, 0.5f, w);
  EXPECT_FLOAT_EQ(w[0], 0.75f);
  EXPECT_FLOAT_EQ(w[1], 0.25f);
  Blend1DWeights(positions, 2.25f, w);
  EXPECT_FLOAT_EQ(w[1], 0.75f);
  EXPECT_FLOAT_EQ(w[2], 0.25f);
  Blend1DWeights(positions, 7.0f, w);
  EXPECT_EQ(w[2], 1.0f);
}

TEST(GraphBlendSpace, TwoDimensionalBarycentricWeights) {
  // A unit square plus its centre: four triangles around the centre.
  const Point2 points[] = {{0, 0}, {1, 0}, {0, 1}, {1, 1}, {0.5f, 0.5f}};
  const auto triangles = Triangulate(points);
  ASSERT_EQ(triangles.size(), 4u);
  float w[5];
  for (int i = 0; i < 5; ++i) {  // at a sample: that sample alone
    Blend2DWeights(points, triangles, points[i], w);
    for (int j = 0; j < 5; ++j) EXPECT_NEAR(w[j], i == j ? 1.0f : 0.0f, 1e-6f) << i << j;
  }
  // Between: p = (0.5, 0.25) lies in triangle (0,0),(1,0),(0.5,0.5): 0.25, 0.25, 0.5.
  Blend2DWeights(points, triangles, {0.5f, 0.25f}, w);
  EXPECT_NEAR(w[0], 0.25f, 1e-6f);
  EXPECT_NEAR(w[1], 0.25f, 1e-6f);
  EXPECT_NEAR(w[4], 0.5f, 1e-6f);
  // Outside: projected on the nearest hull edge (y = 0 edge at x = 0.3).
  Blend2DWeights(points, triangles, {0.3f, -2.0f}, w);
  EXPECT_NEAR(w[0], 0.7f, 1e-6f);
  EXPECT_NEAR(w[1], 0.3f, 1e-6f);
  for (float x = -0.5f; x <= 1.5f; x += 0.125f) {
    for (float y = -0.5f; y <= 1.5f; y += 0.125f) {
      Blend2DWeights(points, triangles, {x, y}, w);
      float sum = 0.0f;
      for (float v : w) {
        EXPECT_GE(v, 0.0f);
        sum += v;
      }
      EXPECT_NEAR(sum, 1.0f, 1e-5f) << x << "," << y;
    }
  }
}

constexpr std::string_view kSync = R"toml(
rig = "test"
tick_hz = 10
[params.x]
type = "float"
range = [0.0, 1.0]
default = 0.5
[clips.a]
source = "a"
[clips.b]
source = "b"
[[layers]]
name = "base"
machine = "m"
[machines.m]
entry = "s"
[machines.m.states.s]
blend1d = { by = "x", samples = [{ clip = "a", at = 0.0 }, { clip = "b", at = 1.0 }] }
)toml";

TEST(GraphBlendSpace, ClipsStayPhaseSynchronised) {
  auto graph = LoadTestGraph(kSync);
  ASSERT_NE(graph, nullptr);
  GraphInstance instance(graph);
  for (int k = 0; k < 4; ++k) instance.Tick();
  // Half a (1 s) and half b (2 s): one shared phase at 0.5/1 + 0.5/2 = 0.75 cycles per second.
  // After 3 ticks (0.3 s) the phase is 0.225: a at 0.225 s -> 0.09 rad, b at 0.45 s -> 0.18 rad.
  EXPECT_NEAR(instance.machine_state(0).stack[0].phase, 0.225, 1e-9);
  EXPECT_NEAR(SpineAngle(instance), 0.5f * 0.4f * 0.225f + 0.5f * 0.8f * 0.225f, 1e-5f);
}

constexpr std::string_view kBlend2D = R"toml(
rig = "test"
tick_hz = 10
[params.p]
type = "vec2"
default = [1.0, 0.0]
[clips.a]
source = "a"
[clips.b]
source = "b"
[clips.c]
source = "c"
[[layers]]
name = "base"
machine = "m"
[machines.m]
entry = "s"
[machines.m.states.s]
blend2d = { by = "p", samples = [{ clip = "a", at = [0.0, 0.0] }, { clip = "b", at = [1.0, 0.0] }, { clip = "c", at = [0.0, 1.0] }] }
)toml";

TEST(GraphBlendSpace, TwoDimensionalStateSamplesItsTriangle) {
  auto graph = LoadTestGraph(kBlend2D);
  ASSERT_NE(graph, nullptr);
  GraphInstance instance(graph);
  for (int k = 0; k < 3; ++k) instance.Tick();
  // At sample b alone: phase rate 1/2 per second, 2 ticks = 0.2 s -> phase 0.1 -> b at 0.2 s.
  EXPECT_NEAR(instance.machine_state(0).stack[0].phase, 0.1, 1e-9);
  EXPECT_NEAR(SpineAngle(instance), 0.8f * 0.1f, 1e-5f);
  // Centroid: a third each; the phase keeps advancing at the averaged rate.
  Value centre;
  centre.x = 1.0f / 3.0f;
  centre.y = 1.0f / 3.0f;
  instance.SetParam(graph->FindParam("p"), centre);
  instance.Tick();
  const double rate = (1.0 / 1.0 + 1.0 / 2.0 + 1.0 / 0.5) / 3.0;
  const double phase = 0.1 + rate * 0.1;
  EXPECT_NEAR(instance.machine_state(0).stack[0].phase, phase, 1e-6);
  // Three inputs blend by normalised quaternion sum; for rotations about one axis within
  // 0.2 rad of each other that is the weighted mean of their angles to within 1e-4 rad.
  const double wrapped = phase - std::floor(phase);
  const double expected = (0.4 * wrapped + 0.8 * wrapped + 1.2 * wrapped) / 3.0;
  EXPECT_NEAR(SpineAngle(instance), expected, 1e-4);
}

constexpr std::string_view kLayers = R"toml(
rig = "test"
[params.w]
type = "float"
range = [0.0, 1.0]
default = 1.0
[clips.a]
source = "a"
[clips.still]
source = "still"
[masks.head_only]
include = ["head"]
[[layers]]
name = "base"
machine = "base"
[[layers]]
name = "over"
machine = "over"
mask = "head_only"
weight = "w"
[[layers]]
name = "add"
machine = "add"
blend = "additive"
weight = 0.5
[machines.base]
entry = "s"
[machines.base.states.s]
clip = "a"
[machines.over]
entry = "s"
[machines.over.states.s]
clip = "still"
[machines.add]
entry = "s"
[machines.add.states.s]
clip = "still"
)toml";

TEST(GraphLayers, MaskConfinesAnOverrideLayerAndAdditiveAdds) {
  auto graph = LoadTestGraph(kLayers);
  ASSERT_NE(graph, nullptr);
  GraphInstance instance(graph);
  for (int k = 0; k < 31; ++k) instance.Tick();  // 0.5 s at 60 Hz
  // base: clip a at 0.5 s -> spine 0.2 rad, head rest (0). "over" (still: spine and head 0.3)
  // is masked to the head: head becomes 0.3, spine keeps 0.2. "add" adds half of still's
  // difference from rest (0.3 rad on spine and head): +0.15 each.
  EXPECT_NEAR(SpineAngle(instance, 2), 0.2f + 0.15f, 1e-5f);
  EXPECT_NEAR(SpineAngle(instance, 3), 0.3f + 0.15f, 1e-5f);
  // Root translation comes from the base layer alone (still has no root track: rest = 0).
  EXPECT_NEAR(instance.local_pose()[0].translation.x, 0.5f, 1e-5f);
  // A half-weight override on the head: slerp halfway from base (0) to 0.3.
  Value half;
  half.x = 0.5f;
  instance.SetParam(graph->FindParam("w"), half);
  instance.Tick();
  EXPECT_NEAR(SpineAngle(instance, 3), 0.15f + 0.15f, 1e-5f);
}

TEST(GraphRuntime, TicksNeverAllocate) {
  LoadResult result = LoadGraphWithRig(DefaultGraphToml(), "default.graph.toml", ".", "");
  ASSERT_NE(result.graph, nullptr);
  GraphInstance instance(result.graph);
  const int speed = result.graph->FindParam("speed");
  const int wave = result.graph->FindParam("wave");
  instance.Tick();
  const long before = posecast::test::AllocationCount();
  for (int k = 0; k < 1000; ++k) {
    if (k % 200 == 10) instance.Fire(wave);
    instance.SetFloat(speed, static_cast<float>((k / 50) % 5) * 1.5f);
    if (k % 97 == 0) {
      instance.Advance(3);
    } else {
      instance.Tick();
    }
  }
  EXPECT_EQ(posecast::test::AllocationCount() - before, 0);
}

std::vector<uint64_t> RunDefault(int ticks) {
  LoadResult result = LoadGraphWithRig(DefaultGraphToml(), "default.graph.toml", ".", "");
  EXPECT_NE(result.graph, nullptr);
  std::vector<uint64_t> hashes;
  if (result.graph == nullptr) return hashes;
  GraphInstance instance(result.graph);
  const int speed = result.graph->FindParam("speed");
  for (int k = 0; k < ticks; ++k) {
    if (k == 10) instance.SetFloat(speed, 2.5f);
    if (k == 40) instance.Fire(result.graph->FindParam("wave"));
    if (k == 150) instance.SetFloat(speed, 0.0f);
    instance.Tick();
    hashes.push_back(instance.PoseHash());
  }
  return hashes;
}

TEST(GraphRuntime, TwoRunsGiveIdenticalPoses) {
  const std::vector<uint64_t> first = RunDefault(200);
  const std::vector<uint64_t> second = RunDefault(200);
  EXPECT_EQ(first, second);
  // The pose really changes over the run (the hash is not a constant).
  EXPECT_NE(first[5], first[100]);
}

// A job that refuses its input is counted, not ignored: here a clip scales the hips, and the
// mesh node below them, to zero at its end, so the palette (inverse of the mesh's world) cannot
// be built on that tick and the last palette stays.
TEST(GraphRuntime, AJobThatRefusesItsInputIsCountedAndKeepsTheLastPalette) {
  auto rig = std::make_shared<Rig>(*testing::MakeTestRig());
  rig->skeleton.mesh_slot = 4;  // the leg, below the hips
  anim::Clip shrink;
  shrink.name = "shrink";
  shrink.end_time = 1.0f;
  anim::Track track;
  track.slot = 1;
  track.path = anim::TrackPath::kScale;
  track.interpolation = anim::Interpolation::kLinear;
  track.width = 3;
  track.num_keys = 2;
  shrink.tracks.push_back(track);
  shrink.times = {0.0f, 1.0f};
  shrink.values = {1.0f, 1.0f, 1.0f, 0.0f, 0.0f, 0.0f};
  ASSERT_EQ(shrink.Validate(rig->skeleton), "");
  rig->clips.push_back(shrink);
  LoadResult result = LoadGraph(R"toml(
rig = "test"
[clips.shrink]
source = "shrink"
loop = "once"
[[layers]]
name = "base"
machine = "base"
[machines.base]
entry = "s"
[machines.base.states.s]
clip = "shrink"
)toml",
                                "shrink.graph.toml", rig);
  ASSERT_NE(result.graph, nullptr) << (result.problems.empty() ? "" : result.problems[0]);
  GraphInstance instance(result.graph);
  std::vector<glm::mat4> last;
  for (int k = 0; k < 60; ++k) {  // the clip ends at tick 60 (1 s)
    instance.Tick();
    EXPECT_EQ(instance.failed_jobs(), 0) << k;
    last.assign(instance.palette().begin(), instance.palette().end());
  }
  instance.Tick();
  EXPECT_EQ(instance.failed_jobs(), 1);
  ASSERT_EQ(instance.palette().size(), last.size());
  for (size_t j = 0; j < last.size(); ++j) EXPECT_EQ(instance.palette()[j], last[j]) << j;
}

}  // namespace
}  // namespace posecast::graph
