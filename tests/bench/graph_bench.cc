// ns per instance per tick for graph instances (see graph.cmake). Every instance gets its own
// speed pattern, offset in time, so machines keep crossing transitions and blend spaces move.
#include <benchmark/benchmark.h>

#include <memory>
#include <thread>
#include <vector>

#include "anim/graph/default_graph.h"
#include "anim/graph/graph_instance.h"
#include "anim/graph/graph_rig.h"

namespace {

using posecast::graph::GraphDef;
using posecast::graph::GraphInstance;

std::shared_ptr<const GraphDef> LoadDefault() {
  static const auto graph = posecast::graph::LoadGraphWithRig(posecast::graph::DefaultGraphToml(),
                                                              "default.graph.toml", ".", "")
                                .graph;
  return graph;
}

std::shared_ptr<const GraphDef> LoadFox() {
  static const auto graph = posecast::graph::LoadGraphFile(
                                std::string(POSECAST_SOURCE_DIR) + "/tests/graphs/fox.graph.toml",
                                std::string(POSECAST_SHARED_DIR) + "/assets/Fox.glb")
                                .graph;
  return graph;
}

// Speed in [0, max] as a 4-second triangle wave with idle pauses (ticks at 60 Hz).
float SpeedAt(int64_t tick, float max) {
  const int64_t t = tick % 240;
  if (t < 40) return 0.0f;
  const float u = static_cast<float>(t - 40) / 200.0f;
  return max * (u < 0.5f ? 2.0f * u : 2.0f * (1.0f - u));
}

void TickRange(std::vector<GraphInstance>& instances, size_t begin, size_t end, int64_t tick,
               int speed, int wave, float max_speed) {
  for (size_t i = begin; i < end; ++i) {
    const int64_t t = tick + static_cast<int64_t>(i) * 37;
    instances[i].SetFloat(speed, SpeedAt(t, max_speed));
    if (wave >= 0 && t % 300 == 0) instances[i].Fire(wave);
    instances[i].Tick();
  }
}

void RunGraph(benchmark::State& state, const std::shared_ptr<const GraphDef>& graph,
              float max_speed) {
  if (graph == nullptr) {
    state.SkipWithError("graph or rig failed to load (is POSECAST_SHARED_DIR set?)");
    return;
  }
  const size_t count = static_cast<size_t>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  std::vector<GraphInstance> instances;
  instances.reserve(count);
  for (size_t i = 0; i < count; ++i) instances.emplace_back(graph);
  const int speed = graph->FindParam("speed");
  const int wave = graph->FindParam("wave");
  int64_t tick = 0;
  for (size_t i = 0; i < count; ++i) instances[i].Tick();  // warm-up: first tick enters states
  for (auto _ : state) {
    ++tick;
    if (threads == 1) {
      TickRange(instances, 0, count, tick, speed, wave, max_speed);
    } else {
      const size_t half = count / 2;
      std::thread other([&] { TickRange(instances, half, count, tick, speed, wave, max_speed); });
      TickRange(instances, 0, half, tick, speed, wave, max_speed);
      other.join();
    }
    benchmark::DoNotOptimize(instances[0].palette().data());
  }
  state.counters["ns_per_instance_tick"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * static_cast<double>(count),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["joints"] = graph->rig->skeleton.num_joints();
}

void BM_DefaultGraph(benchmark::State& state) { RunGraph(state, LoadDefault(), 6.0f); }
void BM_FoxGraph(benchmark::State& state) { RunGraph(state, LoadFox(), 250.0f); }

void Sizes(benchmark::internal::Benchmark* b) {
  for (int threads : {1, 2}) {
    for (int count : {1, 10, 100, 1000, 10000}) b->Args({count, threads});
  }
  b->ArgNames({"instances", "threads"})->UseRealTime()->Unit(benchmark::kMicrosecond);
}

BENCHMARK(BM_DefaultGraph)->Apply(Sizes);
BENCHMARK(BM_FoxGraph)->Apply(Sizes);

}  // namespace

BENCHMARK_MAIN();
