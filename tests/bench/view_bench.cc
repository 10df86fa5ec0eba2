// CPU skinning vertices per second (one thread; linear blend and dual quaternion) and headless
// frame time (EGL, llvmpipe, 640x480, render + glFinish) for 1, 16 and 100 entities.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "client/skinning/skinning.h"
#include "client/view/gl.h"
#include "client/view/headless_context.h"
#include "client/view/renderer.h"
#include "client/view/scene.h"
#include "view/view_test_util.h"

namespace {

using posecast::testing::PosedRig;
namespace skinning = posecast::skinning;
namespace view = posecast::view;

const PosedRig& Rig(const std::string& which) {
  static std::map<std::string, PosedRig> rigs;
  auto it = rigs.find(which);
  if (it == rigs.end()) {
    PosedRig rig;
    const std::string file = which == "default" ? "default" : std::string(POSECAST_SHARED_DIR) + "/assets/" + which;
    if (!posecast::testing::PoseRig(file, 0, 0.3f, &rig)) std::abort();
    it = rigs.emplace(which, std::move(rig)).first;
  }
  return it->second;
}

void CpuSkinning(benchmark::State& state, const std::string& which, skinning::Method method) {
  if (which != "default" && !std::filesystem::exists(std::string(POSECAST_SHARED_DIR) + "/assets/" + which)) {
    state.SkipWithError("shared asset missing");
    return;
  }
  const PosedRig& rig = Rig(which);
  skinning::SkinningScratch scratch;
  scratch.Resize(static_cast<int>(rig.palette.size()));
  const size_t n = rig.mesh.mesh.positions.size();
  std::vector<glm::vec3> positions(n), normals(n);
  skinning::SkinningJob job;
  job.mesh = &rig.mesh.mesh;
  job.palette = rig.palette;
  job.morph_weights = rig.morph_weights;
  job.method = method;
  job.scratch = &scratch;
  job.positions = positions;
  if (!rig.mesh.mesh.normals.empty()) job.normals = normals;
  for (auto _ : state) {
    benchmark::DoNotOptimize(job.Run());
    benchmark::ClobberMemory();
  }
  state.counters["vertices/s"] =
      benchmark::Counter(static_cast<double>(n) * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["vertices"] = static_cast<double>(n);
}

BENCHMARK_CAPTURE(CpuSkinning, default_lbs, std::string("default"), skinning::Method::kLinearBlend);
BENCHMARK_CAPTURE(CpuSkinning, default_dqs, std::string("default"), skinning::Method::kDualQuaternion);
BENCHMARK_CAPTURE(CpuSkinning, fox_lbs, std::string("Fox.glb"), skinning::Method::kLinearBlend);
BENCHMARK_CAPTURE(CpuSkinning, cesium_man_lbs, std::string("cesium_man.gltf"), skinning::Method::kLinearBlend);
BENCHMARK_CAPTURE(CpuSkinning, cesium_man_dqs, std::string("cesium_man.gltf"), skinning::Method::kDualQuaternion);

void HeadlessFrame(benchmark::State& state) {
  static view::HeadlessContext context;
  static view::Renderer renderer;
  static view::Offscreen target;
  static bool ready = false, tried = false;
  std::string error;
  if (!tried) {
    tried = true;
    ready = context.Create(&error) && renderer.Init(&error) && target.Create(640, 480, &error);
  }
  if (!ready) {
    state.SkipWithError("headless OpenGL unavailable");
    return;
  }
  static int mesh = -1;
  const PosedRig& rig = Rig("default");
  if (mesh < 0) mesh = renderer.AddMesh(rig.mesh, &error);
  const int count = static_cast<int>(state.range(0));
  std::vector<view::DrawItem> items(static_cast<size_t>(count));
  view::Bounds bounds;
  for (int i = 0; i < count; ++i) {
    view::DrawItem& item = items[static_cast<size_t>(i)];
    item.mesh = mesh;
    item.model = view::GridPlacement(rig.model, i, count, 1.2f);
    item.palette = rig.palette;
    item.morph_weights = rig.morph_weights;
    bounds.AddBox(rig.mesh.min, rig.mesh.max, item.model);
  }
  glm::mat4 v, p;
  view::OrbitCamera{}.Frame(bounds, 640.0f / 480.0f, &v, &p);
  target.Bind();
  for (auto _ : state) {
    renderer.Draw(items, v, p, 640, 480, glm::vec3(0.1f));
    glFinish();
  }
  state.counters["entities"] = count;
}
BENCHMARK(HeadlessFrame)->Arg(1)->Arg(16)->Arg(100)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
