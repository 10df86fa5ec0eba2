// Fuzz target for GraphInstance::Restore (anim/graph/snapshot.h): any bytes are refused with a
// message or restore a state that re-encodes to exactly those bytes and can be evaluated, with
// finite palettes. Stage (fuzz_reach.h): "restored".
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "anim/graph/default_graph.h"
#include "anim/graph/graph_instance.h"
#include "anim/graph/graph_rig.h"
#include "tests/fuzz/fuzz_reach.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace posecast::graph;
  static const std::shared_ptr<const GraphDef> graph =
      LoadGraphWithRig(DefaultGraphToml(), "default.graph.toml", ".", "").graph;
  if (graph == nullptr) std::abort();
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  GraphInstance instance(graph);
  std::string error;
  if (!instance.Restore(bytes, &error)) {
    if (error.empty()) std::abort();  // a refusal always says why
    return 0;
  }
  if (instance.Snapshot() != bytes) std::abort();  // the encoding is canonical
  posecast::fuzzing::Reached("restored");
  instance.Advance(1);
  instance.Advance(7);
  for (const auto& m : instance.palette()) {
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 4; ++r) {
        if (!std::isfinite(m[c][r])) std::abort();
      }
    }
  }
  return 0;
}
