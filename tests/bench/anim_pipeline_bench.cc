// Per-tick runtime cost: for every instance, sample two clips (each with its own key cursors),
// blend them 2-way, run FK and build the skinning palette. Reported as ns per skin joint per
// tick ("per_joint"), one thread, for 1, 100, 1000 and 10000 instances of CesiumMan (one clip,
// blended with itself half a period later) and Fox (Walk blended with Run). Each instance has
// its own contexts and buffers and its own time offset; one benchmark iteration is one tick
// of 1/60 s for all instances. per_joint is CPU time / (instances * joints).
//
// Reproduce (Release build):
//   cmake --build build --target anim_pipeline_bench
//   build/tests/bench/anim_pipeline_bench --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true     (one command line)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "anim/blending_job.h"
#include "anim/import/gltf_import.h"
#include "anim/local_to_model_job.h"
#include "anim/palette_job.h"
#include "anim/sampling_job.h"

namespace posecast::anim {
namespace {

struct Character {
  Skeleton skeleton;
  Clip clip_a;
  Clip clip_b;
  float offset_b = 0.0f;  // clip_b's time offset relative to clip_a, seconds
};

// Everything one instance owns; sized once.
struct Instance {
  SamplingContext context_a;
  SamplingContext context_b;
  std::vector<Transform> pose_a;
  std::vector<Transform> pose_b;
  std::vector<Transform> blended;
  std::vector<glm::mat4> models;
  std::vector<glm::mat4> palette;
  float time = 0.0f;
};

const Clip* FindClip(const import::Rig& rig, const std::string& name) {
  for (const Clip& clip : rig.clips) {
    if (clip.name == name) return &clip;
  }
  return nullptr;
}

// Loads the shared asset; aborts the benchmark with a message when it cannot.
std::unique_ptr<Character> LoadCharacter(const std::string& file, const std::string& clip_a,
                                         const std::string& clip_b) {
  const std::filesystem::path path = std::filesystem::path(POSECAST_SHARED_DIR) / "assets" / file;
  import::Asset asset;
  std::string error;
  if (!import::ImportFile(path, &asset, &error)) {
    std::fprintf(stderr, "cannot load %s: %s\n", path.c_str(), error.c_str());
    return nullptr;
  }
  if (asset.skins.empty()) {
    std::fprintf(stderr, "%s has no skin\n", path.c_str());
    return nullptr;
  }
  const import::Rig& rig = asset.skins[0];
  auto character = std::make_unique<Character>();
  character->skeleton = rig.skeleton;
  const Clip* a =
      clip_a.empty() ? (rig.clips.empty() ? nullptr : &rig.clips[0]) : FindClip(rig, clip_a);
  const Clip* b = clip_b.empty() ? a : FindClip(rig, clip_b);
  if (a == nullptr || b == nullptr) {
    std::fprintf(stderr, "%s: clips '%s'/'%s' not found\n", path.c_str(), clip_a.c_str(),
                 clip_b.c_str());
    return nullptr;
  }
  character->clip_a = *a;
  character->clip_b = *b;
  // The importer prepared the clips (PrepareClip: shared key times, key poses).
  character->offset_b = clip_b.empty() ? 0.5f * a->duration() : 0.0f;
  return character;
}

const Character* CesiumMan() {
  static const std::unique_ptr<Character> character = LoadCharacter("cesium_man.gltf", "", "");
  return character.get();
}

const Character* Fox() {
  static const std::unique_ptr<Character> character = LoadCharacter("Fox.glb", "Walk", "Run");
  return character.get();
}

void RunPipeline(benchmark::State& state, const Character* character) {
  if (character == nullptr) {
    state.SkipWithError("asset not loaded (see stderr)");
    return;
  }
  const Skeleton& skeleton = character->skeleton;
  const size_t slots = static_cast<size_t>(skeleton.num_slots());
  const size_t joints = static_cast<size_t>(skeleton.num_joints());
  const int count = static_cast<int>(state.range(0));
  std::vector<Instance> instances(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) {
    Instance& instance = instances[static_cast<size_t>(i)];
    instance.context_a.Resize(character->clip_a.num_tracks());
    instance.context_b.Resize(character->clip_b.num_tracks());
    instance.pose_a.resize(slots);
    instance.pose_b.resize(slots);
    instance.blended.resize(slots);
    instance.models.resize(slots);
    instance.palette.resize(joints);
    instance.time = 0.013f * static_cast<float>(i);  // different phases
  }
  const float dt = 1.0f / 60.0f;
  const float weight_b = 0.35f;
  bool ok = true;
  for (auto _ : state) {
    for (Instance& instance : instances) {
      instance.time += dt;
      SamplingJob sample_a;
      sample_a.skeleton = &skeleton;
      sample_a.clip = &character->clip_a;
      sample_a.context = &instance.context_a;
      sample_a.time = WrapTime(instance.time, character->clip_a, WrapMode::kLoop);
      sample_a.output = instance.pose_a;
      SamplingJob sample_b;
      sample_b.skeleton = &skeleton;
      sample_b.clip = &character->clip_b;
      sample_b.context = &instance.context_b;
      sample_b.time =
          WrapTime(instance.time + character->offset_b, character->clip_b, WrapMode::kLoop);
      sample_b.output = instance.pose_b;
      const BlendLayer layers[2] = {{instance.pose_a, 1.0f - weight_b, {}, {}},
                                    {instance.pose_b, weight_b, {}, {}}};
      BlendingJob blend;
      blend.layers = layers;
      blend.rest_pose = skeleton.rest_pose;
      blend.output = instance.blended;
      LocalToModelJob fk;
      fk.skeleton = &skeleton;
      fk.input = instance.blended;
      fk.output = instance.models;
      PaletteJob palette;
      palette.skeleton = &skeleton;
      palette.models = instance.models;
      palette.palette = instance.palette;
      ok &= sample_a.Run();
      ok &= sample_b.Run();
      ok &= blend.Run();
      ok &= fk.Run();
      ok &= palette.Run();
      benchmark::DoNotOptimize(instance.palette.data());
    }
    benchmark::ClobberMemory();
  }
  if (!ok) state.SkipWithError("a job failed");
  state.counters["per_joint"] = benchmark::Counter(
      static_cast<double>(count) * static_cast<double>(joints),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["joints"] = static_cast<double>(joints);
  state.counters["slots"] = static_cast<double>(slots);
}

void BM_CesiumMan(benchmark::State& state) { RunPipeline(state, CesiumMan()); }
void BM_Fox(benchmark::State& state) { RunPipeline(state, Fox()); }

// On a shared machine the least-disturbed repetition is informative next to the median.
double Min(const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); }

BENCHMARK(BM_CesiumMan)
    ->Arg(1)
    ->Arg(100)
    ->Arg(1000)
    ->Arg(10000)
    ->Unit(benchmark::kMicrosecond)
    ->ComputeStatistics("min", Min);
BENCHMARK(BM_Fox)
    ->Arg(1)
    ->Arg(100)
    ->Arg(1000)
    ->Arg(10000)
    ->Unit(benchmark::kMicrosecond)
    ->ComputeStatistics("min", Min);

}  // namespace
}  // namespace posecast::anim

BENCHMARK_MAIN();
