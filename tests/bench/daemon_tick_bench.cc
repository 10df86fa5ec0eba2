// The daemon's tick without sockets (the real Engine on a manual clock, one thread): CPU per
// entity per tick with nobody subscribed (to hold against graph_bench's Fox figure of the same
// session: the daemon's overhead over the animation itself), and CPU per (viewer, entity) pair
// per tick with V viewers streaming E entities each (compact, acknowledged two ticks later, as a
// client on loopback does): the stream's cost per subscription. See daemon_tick.cmake.
#include <benchmark/benchmark.h>

#include <time.h>

#include <memory>
#include <string>
#include <vector>

#include "server/daemon/engine.h"

namespace {

using posecast::daemon::Command;
using posecast::daemon::Engine;
using posecast::daemon::EngineOptions;
using posecast::daemon::EntityConfig;
using posecast::daemon::ManualClock;
using posecast::daemon::Outbox;

double ThreadCpuNs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e9 + static_cast<double>(ts.tv_nsec);
}

struct FoxDaemon {
  ManualClock clock{1'000'000'000};
  std::unique_ptr<Engine> engine;
  std::vector<uint32_t> ids;
  bool ok = false;

  explicit FoxDaemon(int entities) {
    EngineOptions options;
    options.workers = 0;  // everything on this thread: CPU time is the tick's
    options.limits.max_entities = std::max(entities, 1);
    options.limits.max_clients = 512;
    engine = std::make_unique<Engine>(clock, options, nullptr);
    std::string error;
    std::vector<std::string> problems;
    if (!engine->AddRig({"fox", std::string(POSECAST_SHARED_DIR) + "/assets/Fox.glb"}, &error) ||
        !engine->AddGraph({"fox", std::string(POSECAST_SOURCE_DIR) + "/tests/graphs/fox.graph.toml", "fox"},
                          &problems)) {
      return;
    }
    for (int i = 0; i < entities; ++i) {
      EntityConfig e;
      e.id = "fox";
      e.id += std::to_string(i);
      e.graph = "fox";
      e.wander = true;  // as the capacity benchmark's entities
      e.seed = static_cast<uint64_t>(i + 1);
      e.position[0] = static_cast<float>(i % 64) * 300.0f;
      e.position[2] = static_cast<float>(i / 64) * 300.0f;
      const uint32_t id = engine->CreateEntity(e, 0, &error);
      if (id == 0) return;
      ids.push_back(id);
    }
    ok = true;
  }
};

struct Viewer {
  std::shared_ptr<Outbox> outbox = std::make_shared<Outbox>(8, 4096);
  std::vector<posecast::protocol::FrameAckEntry> acks;
};

int64_t g_tick = 0;

void Tick(FoxDaemon& d, std::vector<Viewer>& viewers) {
  d.engine->RunTick(g_tick, 1);
  for (Viewer& v : viewers) {
    while (Outbox::Slot* s = v.outbox->TakeOldest()) v.outbox->Release(s);
    // Every block of two ticks ago acknowledged (ticks not sent are ignored by the senders).
    for (auto& a : v.acks) a.tick = static_cast<uint32_t>(g_tick - 2);
    if (g_tick >= 2) v.outbox->PushAcks(v.acks);
  }
  ++g_tick;
}

void BM_NoSubscriber(benchmark::State& state) {
  FoxDaemon d(static_cast<int>(state.range(0)));
  if (!d.ok) {
    state.SkipWithError("Fox or its graph failed to load (is POSECAST_SHARED_DIR set?)");
    return;
  }
  std::vector<Viewer> none;
  for (int i = 0; i < 120; ++i) Tick(d, none);  // warm-up: histories fill
  for (auto _ : state) Tick(d, none);
  state.counters["ns_per_entity_tick"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * static_cast<double>(state.range(0)),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// ns per (viewer, entity) pair per tick: the tick with the viewers minus the tick without them,
// measured in the same run.
void BM_Pairs(benchmark::State& state) {
  const int entities = static_cast<int>(state.range(0));
  const int viewers_n = static_cast<int>(state.range(1));
  const int per_viewer = static_cast<int>(state.range(2));
  FoxDaemon d(entities);
  if (!d.ok) {
    state.SkipWithError("Fox or its graph failed to load (is POSECAST_SHARED_DIR set?)");
    return;
  }
  std::vector<Viewer> none;
  for (int i = 0; i < 120; ++i) Tick(d, none);
  constexpr int kBaseTicks = 120;
  const double base_start = ThreadCpuNs();
  for (int i = 0; i < kBaseTicks; ++i) Tick(d, none);
  const double base_ns = (ThreadCpuNs() - base_start) / kBaseTicks;
  std::vector<Viewer> viewers(static_cast<size_t>(viewers_n));
  for (int v = 0; v < viewers_n; ++v) {
    Command c;
    c.kind = Command::Kind::kSubscribe;
    c.session_id = static_cast<uint64_t>(v + 1);
    c.outbox = viewers[static_cast<size_t>(v)].outbox;
    for (int k = 0; k < per_viewer; ++k) {
      const uint32_t id = d.ids[static_cast<size_t>((v * per_viewer + k) % entities)];
      c.entity_ids.push_back(id);
      viewers[static_cast<size_t>(v)].acks.push_back({id, 0});
    }
    d.engine->Push(std::move(c));
  }
  for (int i = 0; i < 10; ++i) Tick(d, viewers);  // keyframes, then deltas
  double spent = 0.0;
  for (auto _ : state) {
    const double start = ThreadCpuNs();
    Tick(d, viewers);
    spent += ThreadCpuNs() - start;
  }
  const double per_tick = spent / static_cast<double>(state.iterations());
  state.counters["tick_us"] = per_tick / 1000.0;
  state.counters["no_subscriber_tick_us"] = base_ns / 1000.0;
  state.counters["ns_per_pair"] = (per_tick - base_ns) / static_cast<double>(viewers_n * per_viewer);
}

BENCHMARK(BM_NoSubscriber)->Arg(100)->Arg(1000)->Arg(2048)->ArgName("entities")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Pairs)
    ->Args({2048, 100, 100})
    ->Args({240, 100, 100})
    ->ArgNames({"entities", "viewers", "per_viewer"})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
