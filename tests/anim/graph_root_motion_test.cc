// Root motion ([root_motion]; anim/root_motion.h's RootMotionJob): exact across loops, blended
// with the pose's weights, continuous through crossfades and inertialization, match_speed, the
// accumulated placement in snapshots, and the default graph's speed in metres per second.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "anim/graph/snapshot.h"
#include "anim/root_motion.h"
#include "tests/anim/graph_test_rig.h"
#include "tests/test_support.h"

namespace posecast::graph {
namespace {

using testing::LoadTestGraph;
using testing::MakeTestRig;

// The test rig's clips move `root` along +X linearly: a 1 m in 1 s, b 2 m in 2 s, c 3 m in 0.5 s.
anim::RootDelta JobDelta(const anim::Clip& clip, double from, double to,
                         anim::WrapMode wrap = anim::WrapMode::kLoop) {
  anim::RootDelta d;
  anim::RootMotionJob job;
  job.clip = &clip;
  job.slot = 0;
  job.translation_track = anim::FindTrack(clip, 0, anim::TrackPath::kTranslation);
  job.wrap = wrap;
  job.from_cycles = from;
  job.to_cycles = to;
  job.output = &d;
  EXPECT_TRUE(job.Run());
  return d;
}

TEST(RootMotionJob, LoopsAddTheWholeCycleAndNeverJumpBack) {
  const auto rig = MakeTestRig();
  const anim::Clip& a = rig->clips[0];
  EXPECT_NEAR(JobDelta(a, 0.25, 3.25).translation.x, 3.0f, 1e-5f);
  EXPECT_NEAR(JobDelta(a, 0.9, 1.1).translation.x, 0.2f, 1e-5f);  // across the wrap: forward
  EXPECT_NEAR(JobDelta(a, 0.0, 1.0).translation.x, 1.0f, 1e-6f);
  EXPECT_NEAR(JobDelta(a, 2.5, 1.5).translation.x, -1.0f, 1e-5f);  // backwards: the inverse
  EXPECT_NEAR(JobDelta(a, 0.5, 3.0, anim::WrapMode::kClamp).translation.x, 0.5f, 1e-5f);
  EXPECT_NEAR(JobDelta(a, 0.5, 1.5, anim::WrapMode::kPingPong).translation.x, 0.0f, 1e-5f);
  EXPECT_EQ(JobDelta(a, 0.0, 1.0).translation.y, 0.0f);
}

TEST(RootMotionJob, ValidateRefusesBadInput) {
  const auto rig = MakeTestRig();
  anim::RootDelta d;
  anim::RootMotionJob job;
  job.clip = &rig->clips[0];
  job.translation_track = anim::FindTrack(rig->clips[0], 0, anim::TrackPath::kTranslation);
  job.to_cycles = 1.0;
  job.output = &d;
  EXPECT_TRUE(job.Validate());
  anim::RootMotionJob bad = job;
  bad.clip = nullptr;
  EXPECT_FALSE(bad.Run());
  bad = job;
  bad.output = nullptr;
  EXPECT_FALSE(bad.Validate());
  bad = job;
  bad.rotation_track = bad.translation_track;  // a translation track given as the rotation
  EXPECT_FALSE(bad.Validate());
  bad = job;
  bad.slot = 2;  // the track animates slot 0
  EXPECT_FALSE(bad.Validate());
  bad = job;
  bad.to_cycles = std::nan("");
  EXPECT_FALSE(bad.Validate());
  bad = job;
  bad.to_cycles = 1e9;
  EXPECT_FALSE(bad.Validate());
}

TEST(RootMotionJob, YawIsExtractedAndTranslationFollowsTheTurnedFrame) {
  // A joint that turns +90° about Y over the clip while moving 1 m along +Z.
  anim::Clip clip;
  clip.name = "turn";
  clip.end_time = 1.0f;
  anim::Track t;
  t.slot = 0;
  t.path = anim::TrackPath::kTranslation;
  t.num_keys = 2;
  clip.times = {0.0f, 1.0f};
  clip.values = {0, 0, 0, 0, 0, 1};
  clip.tracks.push_back(t);
  anim::Track r;
  r.slot = 0;
  r.path = anim::TrackPath::kRotation;
  r.width = 4;
  r.num_keys = 2;
  r.first_key = 0;
  r.first_value = 6;
  const glm::quat q = glm::angleAxis(1.5707963f, glm::vec3(0, 1, 0));
  clip.values.insert(clip.values.end(), {0, 0, 0, 1, q.x, q.y, q.z, q.w});
  clip.tracks.push_back(r);
  anim::RootDelta d;
  anim::RootMotionJob job;
  job.clip = &clip;
  job.translation_track = 0;
  job.rotation_track = 1;
  job.from_cycles = 0.0;
  job.to_cycles = 2.0;  // two cycles: 180° in all; the second metre goes along the turned +Z
  job.output = &d;
  ASSERT_TRUE(job.Run());
  EXPECT_NEAR(std::fabs(d.yaw), 3.14159265f, 1e-4f);
  EXPECT_NEAR(d.translation.x, 1.0f, 1e-5f);  // R_y(90°) maps +Z to +X
  EXPECT_NEAR(d.translation.z, 1.0f, 1e-5f);
  anim::Transform pose;
  pose.translation = glm::vec3(0.3f, 0.2f, 0.7f);
  pose.rotation =
      glm::angleAxis(0.8f, glm::vec3(0, 1, 0)) * glm::angleAxis(0.3f, glm::vec3(1, 0, 0));
  anim::RemoveHorizontalMotion(anim::Transform{}, pose);
  EXPECT_EQ(pose.translation, glm::vec3(0.0f, 0.2f, 0.0f));
  EXPECT_NEAR(anim::YawOf(pose.rotation), 0.0f, 1e-6f);
  const glm::quat tilt = glm::angleAxis(0.3f, glm::vec3(1, 0, 0));
  EXPECT_NEAR(std::fabs(glm::dot(pose.rotation, tilt)), 1.0f, 1e-6f);
}

std::string ClipGraph(std::string_view extra_state = "") {
  return R"toml(
rig = "test"
tick_hz = 60
[root_motion]
from = "joint"
joint = "root"
[clips.a]
source = "a"
[[layers]]
name = "base"
machine = "m"
[machines.m]
entry = "a"
[machines.m.states.a]
clip = "a"
)toml" + std::string(extra_state);
}

TEST(GraphRootMotion, NLoopsAddNTimesTheClipDisplacementWithoutAJump) {
  auto graph = LoadTestGraph(ClipGraph());
  ASSERT_NE(graph, nullptr);
  GraphInstance g(graph);
  g.Tick();  // tick 0 enters the state: phase 0, no motion yet
  EXPECT_EQ(g.root_motion().translation.x, 0.0f);
  for (int k = 1; k <= 5 * 60; ++k) {
    g.Tick();
    // Every tick moves 1/60 m forward, the ticks that wrap the loop included.
    ASSERT_NEAR(g.root_motion().translation.x, 1.0f / 60.0f, 2e-5f) << k;
    // The character animates in place: the root joint keeps its rest horizontal position.
    ASSERT_EQ(g.local_pose()[0].translation.x, 0.0f) << k;
  }
  EXPECT_NEAR(g.placement().position.x, 5.0f, 1e-3f);  // 5 loops of 1 m
  EXPECT_EQ(g.placement().position.z, 0.0f);
  // Advance(n) skips ticks: the same distance in one step.
  GraphInstance h(graph);
  h.Tick();
  h.Advance(5 * 60);
  EXPECT_NEAR(h.placement().position.x, 5.0f, 1e-4f);
}

TEST(GraphRootMotion, BlendSpaceMovesByThePoseWeights) {
  // 50/50 of a (1 m per 1 s cycle) and c (3 m per 0.5 s cycle): the shared phase runs at
  // 0.5/1 + 0.5/0.5 = 1.5 cycles/s and each cycle moves 0.5 * 1 + 0.5 * 3 = 2 m: 3 m/s.
  auto graph = LoadTestGraph(R"toml(
rig = "test"
[root_motion]
from = "joint"
joint = "root"
[params.x]
type = "float"
default = 0.5
[clips.a]
source = "a"
[clips.c]
source = "c"
[[layers]]
name = "base"
machine = "m"
[machines.m]
entry = "s"
[machines.m.states.s]
blend1d = { by = "x", samples = [{ clip = "a", at = 0.0 }, { clip = "c", at = 1.0 }] }
)toml");
  ASSERT_NE(graph, nullptr);
  GraphInstance g(graph);
  g.Tick();
  for (int k = 1; k <= 120; ++k) {
    g.Tick();
    ASSERT_NEAR(g.root_motion().translation.x, 3.0f / 60.0f, 2e-5f) << k;
  }
  EXPECT_NEAR(g.placement().position.x, 6.0f, 2e-3f);
}

// go switches a (1 m/s) -> c (6 m/s) at tick 30.
std::vector<float> SpeedsThroughSwitch(std::string_view mode, double duration) {
  auto graph = LoadTestGraph(R"toml(
rig = "test"
[root_motion]
from = "joint"
joint = "root"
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
mode = ")toml" + std::string(mode) +
                             "\"\nduration_seconds = " + std::to_string(duration) + "\n");
  std::vector<float> speeds;
  if (graph == nullptr) return speeds;
  GraphInstance g(graph);
  Value on;
  on.i = 1;
  for (int k = 0; k < 120; ++k) {
    if (k == 30) g.SetParam(graph->FindParam("go"), on);
    g.Tick();
    speeds.push_back(g.root_motion().translation.x * 60.0f);
  }
  return speeds;
}

float LargestStep(const std::vector<float>& v, size_t from) {
  float most = 0.0f;
  for (size_t i = from + 1; i < v.size(); ++i) most = std::max(most, std::fabs(v[i] - v[i - 1]));
  return most;
}

TEST(GraphRootMotion, TransitionsChangeSpeedContinuously) {
  const std::vector<float> cut = SpeedsThroughSwitch("crossfade", 0.0);
  const std::vector<float> fade = SpeedsThroughSwitch("crossfade", 0.5);
  const std::vector<float> inert = SpeedsThroughSwitch("inertialize", 0.5);
  ASSERT_EQ(cut.size(), 120u);
  ASSERT_EQ(fade.size(), 120u);
  ASSERT_EQ(inert.size(), 120u);
  EXPECT_NEAR(cut[29], 1.0f, 1e-3f);
  EXPECT_GT(LargestStep(cut, 2), 4.0f);  // a cut jumps from 1 to 6 m/s in one tick
  // A 0.5 s crossfade: linear over 30 ticks, about 5/30 m/s per tick.
  EXPECT_LT(LargestStep(fade, 2), 0.2f);
  // Inertialization: the fire tick keeps the old speed, then the 5 m/s gap decays by the
  // quintic, whose steepest slope is 20 s (1 - s)^3 at s = 1/4, 2.11 per length (29 ticks here):
  // 5 * 2.11 / 29 ≈ 0.36 m/s per tick.
  EXPECT_NEAR(inert[30], inert[29], 1e-3f);
  EXPECT_LT(LargestStep(inert, 2), 0.4f);
  for (const auto* run : {&fade, &inert}) {
    EXPECT_NEAR((*run)[29], 1.0f, 1e-3f);
    EXPECT_NEAR(run->back(), 6.0f, 1e-3f);  // after the transition: c's own speed
  }
}

TEST(GraphRootMotion, MatchSpeedSetsThePlaybackRateToTheTargetSpeed) {
  auto graph = LoadTestGraph(R"toml(
rig = "test"
[root_motion]
from = "joint"
joint = "root"
[params.v]
type = "float"
default = 2.5
[clips.a]
source = "a"
[[layers]]
name = "base"
machine = "m"
[machines.m]
entry = "a"
[machines.m.states.a]
clip = "a"
match_speed = "v"
)toml");
  ASSERT_NE(graph, nullptr);
  GraphInstance g(graph);
  for (int k = 0; k <= 60; ++k) g.Tick();
  EXPECT_NEAR(g.placement().position.x, 2.5f, 1e-3f);  // 1 m clip played 2.5 times a second
}

TEST(GraphRootMotion, SynthesisedFromClipSpeed) {
  auto graph = LoadTestGraph(R"toml(
rig = "test"
[root_motion]
from = "speed"
[clips.a]
source = "a"
root_speed = 1.5
[[layers]]
name = "base"
machine = "m"
[machines.m]
entry = "a"
[machines.m.states.a]
clip = "a"
)toml");
  ASSERT_NE(graph, nullptr);
  GraphInstance g(graph);
  for (int k = 0; k <= 120; ++k) g.Tick();
  EXPECT_NEAR(g.placement().position.z, 3.0f, 1e-3f);  // along the facing (+Z), 2 s at 1.5 m/s
  EXPECT_EQ(g.placement().position.x, 0.0f);
  // Synthesised: the pose is not touched (the clip's own root translation stays).
  EXPECT_GT(g.local_pose()[0].translation.x, 0.0f);
}

TEST(GraphRootMotion, LoaderRefusesBadDeclarations) {
  const auto problems = [](const std::string& text) {
    return LoadGraph(text, "t.graph.toml", MakeTestRig()).problems;
  };
  const auto has = [](const std::vector<std::string>& p, const std::string& what) {
    for (const std::string& s : p) {
      if (s.find(what) != std::string::npos) return true;
    }
    return false;
  };
  const std::string body =
      "[clips.a]\nsource = \"a\"\n[[layers]]\nname = \"b\"\nmachine = \"m\"\n"
      "[machines.m]\nentry = \"a\"\n[machines.m.states.a]\nclip = \"a\"\n";
  EXPECT_TRUE(
      has(problems("rig = \"test\"\n[root_motion]\nfrom = \"joint\"\njoint = \"nope\"\n" + body),
          "unknown joint 'nope'"));
  EXPECT_TRUE(has(problems("rig = \"test\"\n[root_motion]\nfrom = \"hips\"\n" + body),
                  "must be \"joint\" or \"speed\""));
  EXPECT_TRUE(
      has(problems("rig = \"test\"\n" + body + "match_speed = \"1.0\"\n"), "needs [root_motion]"));
}

TEST(GraphRootMotion, SnapshotCarriesThePlacementAndVersion3StillRestores) {
  auto graph = LoadTestGraph(ClipGraph());
  ASSERT_NE(graph, nullptr);
  GraphInstance g(graph);
  for (int k = 0; k < 100; ++k) g.Tick();
  g.SetPlacement({glm::dvec3(2.0, 0.0, -1.0), 0.5});
  const std::string bytes = g.Snapshot();
  GraphInstance r(graph);
  std::string error;
  ASSERT_TRUE(r.Restore(bytes, &error)) << error;
  EXPECT_EQ(r.placement().position, g.placement().position);
  EXPECT_EQ(r.placement().yaw, g.placement().yaw);
  for (int k = 0; k < 50; ++k) {
    g.Tick();
    r.Tick();
  }
  EXPECT_EQ(r.placement().position, g.placement().position);  // bit for bit
  EXPECT_GT(glm::length(g.placement().position - glm::dvec3(2.0, 0.0, -1.0)), 0.5);
  EXPECT_EQ(r.Snapshot(), g.Snapshot());
  // The same snapshot as version 3 wrote it (no root-motion tail; no inertializing slot here):
  // restores, at the origin.
  std::string v3 = bytes.substr(0, bytes.size() - 32);
  v3[4] = 3;
  GraphInstance old(graph);
  ASSERT_TRUE(old.Restore(v3, &error)) << error;
  EXPECT_EQ(old.placement().position, glm::dvec3(0.0));
  std::string v9 = bytes;
  v9[4] = 9;
  EXPECT_FALSE(old.Restore(v9, &error));
  EXPECT_NE(error.find("version 9 is not supported (expected 3 or 4)"), std::string::npos) << error;
}

// `posecast graph run default` with only `speed` set travels straight along the facing (+Z) at
// `speed` m/s once it has reached it.
TEST(GraphRootMotion, DefaultGraphSpeedIsMetresPerSecond) {
  const auto dir = posecast::testing::FreshTempDir("posecast_root_motion");
  for (const double speed : {0.5, 1.4, 2.0, 3.3, 6.0}) {
    const auto inputs = dir / "inputs.jsonl";
    std::ofstream(inputs) << "{\"tick\":0,\"set\":{\"speed\":" << speed << "}}\n";
    const std::string command = (posecast::testing::BinaryDir() / "server/posecast").string() +
                                " graph run default --ticks 300 --inputs " + inputs.string();
    FILE* pipe = ::popen(command.c_str(), "r");
    ASSERT_NE(pipe, nullptr);
    std::vector<nlohmann::json> lines;
    char buffer[8192];
    while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) {
      lines.push_back(nlohmann::json::parse(buffer));
    }
    ASSERT_EQ(::pclose(pipe), 0);
    ASSERT_EQ(lines.size(), 300u);
    // From 1 s in (the start's inertialization has decayed) to the end: 4 s.
    const auto& a = lines[60]["placement"];
    const auto& b = lines[299]["placement"];
    const double seconds = (299 - 60) / 60.0;
    const double vz = (b[2].get<double>() - a[2].get<double>()) / seconds;
    const double vx = (b[0].get<double>() - a[0].get<double>()) / seconds;
    EXPECT_NEAR(vz, speed, 0.1 * speed) << speed;
    EXPECT_NEAR(vx, 0.0, 0.01 * speed) << speed;
    EXPECT_EQ(b[3].get<double>(), 0.0) << speed;  // straight: no yaw
    const auto& d = lines[200]["root_motion"];
    ASSERT_EQ(d.size(), 4u);
    EXPECT_NEAR(d[2].get<double>() * 60.0, speed, 0.1 * speed) << speed;
  }
}

}  // namespace
}  // namespace posecast::graph
