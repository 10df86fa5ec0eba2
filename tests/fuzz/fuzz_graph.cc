// Fuzz target for the graph loader (anim/graph/graph_loader.h) and expression compiler: any
// bytes must give problems or a graph, never a crash; a graph that loads must run, with finite
// palettes. Stages (fuzz_reach.h): "expression" (compiled), "loaded", "ran".
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>

#include "anim/graph/graph_instance.h"
#include "anim/graph/graph_loader.h"
#include "tests/anim/graph_test_rig.h"
#include "tests/fuzz/fuzz_reach.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace posecast::graph;
  static const std::shared_ptr<const Rig> rig = testing::MakeTestRig();
  const std::string_view text(reinterpret_cast<const char*>(data), size);

  std::vector<ParamSignature> params(3);
  params[0] = {"speed", ValueType::kFloat, {}, -1};
  params[1] = {"mode", ValueType::kEnum, {"a", "b"}, -1};
  params[2] = {"jump", ValueType::kTrigger, {}, 0};
  std::vector<bool> used(params.size(), false);
  Expression expression;
  std::string error;
  if (size < 4096 && expression.Compile(text, params, &error, &used)) {
    posecast::fuzzing::Reached("expression");
    std::vector<Value> values(params.size());
    values[0].x = 1.5f;
    EvalContext ctx;
    ctx.params = values;
    ctx.pending_triggers = 1;
    uint64_t consumed = 0;
    ctx.consumed = &consumed;
    expression.Evaluate(ctx);
  }

  const LoadResult result = LoadGraph(text, "fuzz.graph.toml", rig);
  if (result.graph == nullptr) return 0;
  posecast::fuzzing::Reached("loaded");
  GraphInstance instance(result.graph);
  const GraphDef& g = *result.graph;
  for (int tick = 0; tick < 40; ++tick) {
    for (size_t p = 0; p < g.params.size(); ++p) {
      Value v;
      const bool high = ((tick / 7 + static_cast<int>(p)) & 1) != 0;
      v.x = high ? std::numeric_limits<float>::max() : -1e9f;
      v.y = high ? 3.0f : -3.0f;
      v.z = high ? -1e30f : 2.0f;
      v.i = high ? 1 : 0;
      if (g.params[p].signature.type == ValueType::kTrigger) {
        if (tick % 5 == 0) instance.Fire(static_cast<int>(p));
      } else {
        instance.SetParam(static_cast<int>(p), v);
      }
    }
    // IK target slots: far, degenerate (on joints) and cleared targets.
    for (int slot = 0; slot < instance.num_targets(); ++slot) {
      if (tick % 4 == 3) {
        instance.ClearTarget(slot);
      } else {
        const float f = static_cast<float>(tick % 4);
        instance.SetTarget(slot, glm::vec3(0.0f, f * (tick % 9 == 0 ? 1e6f : 1.0f), 0.0f),
                           0.5f * f);
      }
    }
    instance.Advance(tick % 11 == 10 ? 13 : 1);
    instance.PoseHash();
    for (const glm::mat4& m : instance.palette()) {
      for (int c = 0; c < 4; ++c) {
        for (int r = 0; r < 4; ++r) {
          if (!std::isfinite(m[c][r])) __builtin_trap();
        }
      }
    }
    const posecast::anim::RootPlacement& p = instance.placement();
    if (!std::isfinite(p.position.x) || !std::isfinite(p.position.z) || !std::isfinite(p.yaw)) {
      __builtin_trap();
    }
    if (g.root_motion.source != RootMotionDef::Source::kNone) {
      posecast::fuzzing::Reached("root_motion");
    }
  }
  posecast::fuzzing::Reached("ran");
  return 0;
}
