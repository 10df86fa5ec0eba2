// Per-solve cost of TwoBoneIkJob over moving targets, and Snapshot/Restore of a default-graph
// instance (see ik.cmake for the command).
#include <benchmark/benchmark.h>

#include <cmath>
#include <string>

#include "anim/graph/default_graph.h"
#include "anim/graph/graph_instance.h"
#include "anim/graph/graph_rig.h"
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

}  // namespace

BENCHMARK_MAIN();
