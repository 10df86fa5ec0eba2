// The daemon's pose-query history (server/daemon/pose_history.h) against what it records:
//   BM_FoxEntityTick/record:0|1  ns per Fox entity per tick of the graph tick alone, and of the
//                                graph tick plus WorldHistory::Record (history_ticks = 120): the
//                                difference is what recording costs (goal: <= 10%).
//   BM_WorldHistoryRecord        Record alone (ns per entity tick, and per joint).
//   BM_WorldHistoryFind          one pose query (rebuild of every joint's world matrix).
// Run by hand: build/tests/bench/pose_history_bench --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "anim/graph/graph_instance.h"
#include "anim/graph/graph_rig.h"
#include "server/daemon/pose_history.h"

namespace {

using posecast::daemon::WorldHistory;
using posecast::graph::GraphDef;
using posecast::graph::GraphInstance;

constexpr int kEntities = 64;
constexpr int kHistoryTicks = 120;

std::shared_ptr<const GraphDef> LoadFox() {
  static const auto graph = posecast::graph::LoadGraphFile(
                                std::string(POSECAST_SOURCE_DIR) + "/tests/graphs/fox.graph.toml",
                                std::string(POSECAST_SHARED_DIR) + "/assets/Fox.glb")
                                .graph;
  return graph;
}

std::vector<glm::mat4> Binds(const GraphDef& graph) {
  std::vector<glm::mat4> binds;
  for (const glm::mat4& ib : graph.rig->skeleton.inverse_binds) binds.push_back(glm::inverse(ib));
  return binds;
}

struct Fleet {
  std::vector<GraphInstance> instances;
  std::vector<std::unique_ptr<WorldHistory>> histories;
  int speed = -1;
};

bool MakeFleet(benchmark::State& state, Fleet& fleet) {
  const std::shared_ptr<const GraphDef> graph = LoadFox();
  if (graph == nullptr) {
    state.SkipWithError("Fox graph or asset failed to load (is POSECAST_SHARED_DIR set?)");
    return false;
  }
  const std::vector<glm::mat4> binds = Binds(*graph);
  fleet.instances.reserve(kEntities);
  for (int i = 0; i < kEntities; ++i) {
    fleet.instances.emplace_back(graph);
    fleet.histories.push_back(std::make_unique<WorldHistory>(binds, kHistoryTicks));
  }
  fleet.speed = graph->FindParam("speed");
  for (GraphInstance& g : fleet.instances) g.Tick();
  return true;
}

void BM_FoxEntityTick(benchmark::State& state) {
  Fleet fleet;
  if (!MakeFleet(state, fleet)) return;
  const bool record = state.range(0) != 0;
  uint32_t tick = 1;
  const glm::mat4 model(1.0f);
  for (auto _ : state) {
    ++tick;
    for (int i = 0; i < kEntities; ++i) {
      GraphInstance& g = fleet.instances[static_cast<size_t>(i)];
      if (fleet.speed >= 0)
        g.SetFloat(fleet.speed, 60.0f + 3.0f * static_cast<float>((tick + 17 * i) % 60));
      g.Tick();
      if (record) fleet.histories[static_cast<size_t>(i)]->Record(tick, model, g.palette());
    }
    benchmark::DoNotOptimize(fleet.instances[0].palette().data());
  }
  state.counters["ns_per_entity_tick"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * kEntities,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_FoxEntityTick)->ArgName("record")->Arg(0)->Arg(1);

void BM_WorldHistoryRecord(benchmark::State& state) {
  Fleet fleet;
  if (!MakeFleet(state, fleet)) return;
  uint32_t tick = 1;
  const glm::mat4 model(1.0f);
  for (auto _ : state) {
    ++tick;
    for (int i = 0; i < kEntities; ++i) {
      fleet.histories[static_cast<size_t>(i)]->Record(
          tick, model, fleet.instances[static_cast<size_t>(i)].palette());
    }
    benchmark::ClobberMemory();
  }
  const double joints = static_cast<double>(fleet.histories[0]->joints());
  state.counters["ns_per_entity_tick"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * kEntities,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["ns_per_joint"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * kEntities * joints,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["bytes_per_entity"] = static_cast<double>(fleet.histories[0]->bytes());
}
BENCHMARK(BM_WorldHistoryRecord);

void BM_WorldHistoryFind(benchmark::State& state) {
  Fleet fleet;
  if (!MakeFleet(state, fleet)) return;
  for (uint32_t tick = 1; tick <= kHistoryTicks; ++tick) {
    fleet.histories[0]->Record(tick, glm::mat4(1.0f), fleet.instances[0].palette());
  }
  std::vector<std::array<float, 12>> answer;
  uint32_t tick = 1;
  for (auto _ : state) {
    benchmark::DoNotOptimize(fleet.histories[0]->Find(tick, answer));
    tick = tick % kHistoryTicks + 1;
  }
}
BENCHMARK(BM_WorldHistoryFind);

}  // namespace

BENCHMARK_MAIN();
