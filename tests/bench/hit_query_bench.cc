// Hit queries (server/daemon/hit_scene.h) on the default character's capsules, entities 2 m
// apart on a square with random headings, in their rest pose, recorded in real pose histories:
//   BM_HitQuery/entities:N       one query (the scene of its tick kept, as after the first
//                                query at that tick): items_per_second is queries per second on
//                                one core. Rays start 1-1.8 m high at random places over the
//                                square and aim at a random entity's head, jittered by up to
//                                0.5 m, so about half of them hit.
//   BM_HitSceneBuild/entities:N  the first query at a tick: posing every entity's capsules from
//                                its history and building the grid.
// Run by hand: build/tests/bench/hit_query_bench --benchmark_repetitions=3
#include <benchmark/benchmark.h>

#include <glm/gtc/matrix_transform.hpp>
#include <memory>
#include <random>
#include <vector>

#include "anim/local_to_model_job.h"
#include "anim/palette_job.h"
#include "server/daemon/hit_scene.h"
#include "server/daemon/rig_asset.h"

namespace {

using posecast::daemon::HitRay;
using posecast::daemon::HitSceneCache;
using posecast::daemon::HitTarget;
using posecast::daemon::PosedScene;
using posecast::daemon::WorldHistory;

constexpr uint32_t kTick = 100;

struct Crowd {
  std::shared_ptr<const posecast::daemon::LoadedRig> rig;
  std::vector<std::unique_ptr<WorldHistory>> histories;
  std::vector<HitTarget> targets;
  std::vector<glm::vec3> heads;
  float side = 0.0f;
};

bool MakeCrowd(benchmark::State& state, int n, Crowd& crowd) {
  std::string error;
  crowd.rig = posecast::daemon::LoadRigAsset("default", "default", &error);
  if (crowd.rig == nullptr || crowd.rig->capsules.empty()) {
    state.SkipWithError(("default rig: " + error).c_str());
    return false;
  }
  const posecast::anim::Skeleton& skeleton = crowd.rig->rig->skeleton;
  std::vector<glm::mat4> models(static_cast<size_t>(skeleton.num_slots()));
  std::vector<glm::mat4> palette(static_cast<size_t>(skeleton.num_joints()));
  posecast::anim::LocalToModelJob fk;
  fk.skeleton = &skeleton;
  fk.input = skeleton.rest_pose;
  fk.output = models;
  posecast::anim::PaletteJob pj;
  pj.skeleton = &skeleton;
  pj.models = models;
  pj.palette = palette;
  if (!fk.Run() || !pj.Run()) {
    state.SkipWithError("rest pose");
    return false;
  }
  const glm::mat4 mesh_world =
      skeleton.mesh_slot >= 0 ? models[static_cast<size_t>(skeleton.mesh_slot)] : glm::mat4(1.0f);
  std::vector<glm::mat4> binds;
  for (const glm::mat4& ib : skeleton.inverse_binds) binds.push_back(glm::inverse(ib));
  size_t head = 0;
  while (head < crowd.rig->joint_names.size() && crowd.rig->joint_names[head] != "head") ++head;
  const int per_row = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  crowd.side = 2.0f * static_cast<float>(per_row);
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> yaw(0.0f, 6.2831853f);
  for (int i = 0; i < n; ++i) {
    const glm::vec3 at(2.0f * static_cast<float>(i % per_row), 0.0f,
                       2.0f * static_cast<float>(i / per_row));
    const glm::mat4 placement =
        glm::rotate(glm::translate(glm::mat4(1.0f), at), yaw(rng), glm::vec3(0, 1, 0));
    const glm::mat4 model = placement * mesh_world;
    crowd.histories.push_back(std::make_unique<WorldHistory>(binds, 120));
    crowd.histories.back()->Record(kTick, model, palette);
    crowd.targets.push_back(
        {static_cast<uint32_t>(i + 1), crowd.histories.back().get(), crowd.rig->capsules});
    crowd.heads.push_back(glm::vec3(model * palette[head] * binds[head][3]));
  }
  return true;
}

std::vector<HitRay> Rays(const Crowd& crowd, size_t count) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> over(0.0f, crowd.side), height(1.0f, 1.8f),
      jitter(-0.5f, 0.5f);
  std::uniform_int_distribution<size_t> pick(0, crowd.heads.size() - 1);
  std::vector<HitRay> rays(count);
  for (HitRay& r : rays) {
    r.origin = glm::vec3(over(rng), height(rng), over(rng));
    const glm::vec3 target = crowd.heads[pick(rng)] + glm::vec3(jitter(rng), jitter(rng), 0.0f);
    r.direction = glm::normalize(target - r.origin);
    r.max_distance = 1000.0f;
  }
  return rays;
}

void BM_HitQuery(benchmark::State& state) {
  Crowd crowd;
  if (!MakeCrowd(state, static_cast<int>(state.range(0)), crowd)) return;
  HitSceneCache cache;
  const auto targets = [&] { return std::span<const HitTarget>(crowd.targets); };
  cache.At(kTick, targets);
  const std::vector<HitRay> rays = Rays(crowd, 4096);
  size_t k = 0, hits = 0;
  for (auto _ : state) {
    const auto scene = cache.At(kTick, targets);
    const posecast::daemon::HitResult r = scene->Cast(rays[k++ % rays.size()]);
    hits += r.hit ? 1 : 0;
    benchmark::DoNotOptimize(r);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["hit_fraction"] =
      static_cast<double>(hits) / static_cast<double>(std::max<int64_t>(1, state.iterations()));
}
BENCHMARK(BM_HitQuery)->ArgName("entities")->Arg(100)->Arg(10000);

void BM_HitSceneBuild(benchmark::State& state) {
  Crowd crowd;
  if (!MakeCrowd(state, static_cast<int>(state.range(0)), crowd)) return;
  for (auto _ : state) {
    PosedScene scene;
    scene.Build(kTick, crowd.targets);
    benchmark::DoNotOptimize(scene.entities());
  }
  PosedScene scene;
  scene.Build(kTick, crowd.targets);
  state.counters["scene_bytes"] = static_cast<double>(scene.bytes());
  state.counters["history_bytes_per_entity"] = static_cast<double>(crowd.histories[0]->bytes());
}
BENCHMARK(BM_HitSceneBuild)
    ->ArgName("entities")
    ->Arg(100)
    ->Arg(10000)
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
