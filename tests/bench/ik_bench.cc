// Per-solve cost of the IK jobs (TwoBoneIkJob, AimIkJob, ChainIkJob on the default character's
// arm and spine) over moving targets, the cost of one graph IK node per tick (a default-graph
// tick with the node active minus the same tick with it idle), and Snapshot/Restore of a
// default-graph instance (see ik.cmake for the command).
#include <benchmark/benchmark.h>

#include <cmath>
#include <string>
#include <vector>

#include "anim/aim_ik_job.h"
#include "anim/chain_ik_job.h"
#include "anim/graph/default_graph.h"
#include "anim/graph/graph_instance.h"
#include "anim/graph/graph_rig.h"
#include "anim/local_to_model_job.h"
#include "anim/transform.h"
#include "anim/two_bone_ik_job.h"

namespace {

using namespace posecast;

void BM_TwoBoneIk(benchmark::State& state) {
  anim::Transform start, mid, end;
  mid.translation = {0, 0.3f, 0};
  end.translation = {0, 0.28f, 0};
  mid.rotation = glm::angleAxis(0.4f, glm::vec3(1, 0, 0));
  const glm::mat4 ms = anim::ToMatrix(start);
  const glm::mat4 mm = ms * anim::ToMatrix(mid);
  const glm::mat4 me = mm * anim::ToMatrix(end);
  glm::quat c1, c2;
  anim::TwoBoneIkJob job;
  job.start_joint = &ms;
  job.mid_joint = &mm;
  job.end_joint = &me;
  job.pole = {0, 0, 1};
  job.soften = 0.97f;
  job.start_correction = &c1;
  job.mid_correction = &c2;
  int i = 0;
  for (auto _ : state) {
    const float t = 0.01f * static_cast<float>(i++ & 1023);
    job.target = {0.3f * std::sin(t), 0.4f + 0.2f * std::cos(t), 0.1f};
    benchmark::DoNotOptimize(job.Run());
    benchmark::DoNotOptimize(c1);
    benchmark::DoNotOptimize(c2);
  }
}
BENCHMARK(BM_TwoBoneIk);

void BM_SnapshotRestore(benchmark::State& state) {
  const auto loaded =
      graph::LoadGraphWithRig(graph::DefaultGraphToml(), "default.graph.toml", ".", "");
  graph::GraphInstance a(loaded.graph), b(loaded.graph);
  a.SetFloat(loaded.graph->FindParam("speed"), 2.0f);
  for (int t = 0; t < 30; ++t) a.Tick();
  std::string error;
  for (auto _ : state) {
    const std::string bytes = a.Snapshot();
    benchmark::DoNotOptimize(b.Restore(bytes, &error));
  }
}
BENCHMARK(BM_SnapshotRestore);

// Model matrices of the default character's rest pose, and a chain of its slots.
struct DefaultChain {
  std::vector<glm::mat4> joints;
  glm::vec3 end;
  DefaultChain(const char* start, const char* end_name) {
    std::string error;
    const auto rig = graph::LoadRig("default", ".", &error);
    const anim::Skeleton& s = rig->skeleton;
    std::vector<glm::mat4> models(s.num_slots());
    anim::LocalToModelJob fk;
    fk.skeleton = &s;
    fk.input = s.rest_pose;
    fk.output = models;
    fk.Run();
    auto slot = [&](const char* name) {
      for (size_t i = 0; i < s.names.size(); ++i) {
        if (s.names[i] == name) return static_cast<int>(i);
      }
      return -1;
    };
    const int first = slot(start);
    for (int j = slot(end_name); j >= 0; j = s.parents[j]) {
      joints.insert(joints.begin(), models[j]);
      if (j == first) break;
    }
    end = glm::vec3(joints.back()[3]);
  }
};

// One solve per iteration (cold, or warm-started from the previous one) towards a target moving
// around the end effector; state.range(0) is the iteration cap.
void ChainIk(benchmark::State& state, const char* start, const char* end, bool warm) {
  const DefaultChain chain(start, end);
  std::vector<glm::quat> corrections(chain.joints.size() - 1),
      solution(corrections.size(), glm::quat(1.0f, 0.0f, 0.0f, 0.0f));
  anim::ChainIkResult result;
  anim::ChainIkJob job;
  job.joints = chain.joints;
  job.max_iterations = static_cast<int>(state.range(0));
  job.corrections = corrections;
  job.solution = solution;
  if (warm) job.warm_start = solution;
  job.result = &result;
  int i = 0;
  long iterations = 0;
  for (auto _ : state) {
    const float t = 0.02f * static_cast<float>(i++ & 1023);
    job.target = chain.end + glm::vec3(0.12f * std::sin(t), 0.1f * std::cos(1.3f * t) - 0.05f,
                                       0.1f + 0.05f * std::sin(0.7f * t));
    if (!job.Run()) {
      state.SkipWithError("ChainIkJob refused its input");
      break;
    }
    benchmark::DoNotOptimize(corrections.data());
    iterations += result.iterations;
  }
  state.counters["solver_iterations"] =
      benchmark::Counter(static_cast<double>(iterations), benchmark::Counter::kAvgIterations);
}
void BM_ChainIkArm(benchmark::State& state) { ChainIk(state, "clavicle_l", "hand_l", false); }
void BM_ChainIkSpine(benchmark::State& state) { ChainIk(state, "pelvis", "head", false); }
void BM_ChainIkSpineWarm(benchmark::State& state) { ChainIk(state, "pelvis", "head", true); }
BENCHMARK(BM_ChainIkArm)->Arg(24);
BENCHMARK(BM_ChainIkSpine)->Arg(24);
BENCHMARK(BM_ChainIkSpineWarm)->Arg(24);

void BM_AimIk(benchmark::State& state) {
  const DefaultChain head("head", "head");
  glm::quat c;
  anim::AimIkJob job;
  job.joint = &head.joints[0];
  job.max_angle = 1.0f;
  job.correction = &c;
  int i = 0;
  for (auto _ : state) {
    const float t = 0.01f * static_cast<float>(i++ & 1023);
    job.target = head.end + glm::vec3(std::sin(t), 0.2f * std::cos(t), 1.0f);
    benchmark::DoNotOptimize(job.Run());
    benchmark::DoNotOptimize(c);
  }
}
BENCHMARK(BM_AimIk);

// A default-graph tick (walking) with one IK node, its target slot set (arg 1) or not (arg 0):
// the difference is the node's cost per tick, FK of its subtree included.
constexpr std::string_view kNodes[] = {
    R"toml(
[[ik]]
name = "n"
kind = "two_bone"
start = "upperarm_l"
mid = "lowerarm_l"
end = "hand_l"
soften = 0.98
target = { slot = "t" }
)toml",
    R"toml(
[[ik]]
name = "n"
kind = "aim"
joint = "head"
max_angle_degrees = 60
target = { slot = "t" }
)toml",
    R"toml(
[[ik]]
name = "n"
kind = "chain"
start = "clavicle_l"
end = "hand_l"
target = { slot = "t" }
)toml"};

void GraphNode(benchmark::State& state, int kind) {
  const auto loaded = graph::LoadGraphWithRig(
      std::string(graph::DefaultGraphToml()) + std::string(kNodes[kind]), "ik.graph.toml", ".", "");
  graph::GraphInstance instance(loaded.graph);
  instance.SetFloat(loaded.graph->FindParam("speed"), 1.4f);
  const bool active = state.range(0) != 0;
  const int slot = instance.FindTarget("t");  // the default graph's own "look" slot stays unset
  int i = 0;
  for (auto _ : state) {
    const float t = 0.05f * static_cast<float>(i++ & 1023);
    if (active) {
      const glm::vec3 target = kind == 1 ? glm::vec3(std::sin(t), 1.6f, 1.0f)
                                         : glm::vec3(0.3f + 0.05f * std::sin(t), 1.1f, 0.25f);
      instance.SetTarget(slot, target);
    }
    instance.Tick();
    benchmark::DoNotOptimize(instance.palette().data());
  }
}
void BM_GraphTickTwoBone(benchmark::State& state) { GraphNode(state, 0); }
void BM_GraphTickAim(benchmark::State& state) { GraphNode(state, 1); }
void BM_GraphTickChain(benchmark::State& state) { GraphNode(state, 2); }
BENCHMARK(BM_GraphTickTwoBone)->Arg(0)->Arg(1);
BENCHMARK(BM_GraphTickAim)->Arg(0)->Arg(1);
BENCHMARK(BM_GraphTickChain)->Arg(0)->Arg(1);

}  // namespace

BENCHMARK_MAIN();
