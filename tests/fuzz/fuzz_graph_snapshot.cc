// Fuzz target for GraphInstance::Restore (anim/graph/snapshot.h): any bytes are refused with a
// message or restore a state that re-encodes to exactly those bytes and can be evaluated, with
// finite palettes. Stages (fuzz_reach.h): "restored"; "restored_old_version" for a version 3
// snapshot (before root motion), which restores at the origin.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "anim/graph/default_graph.h"
#include "anim/graph/graph_instance.h"
#include "anim/graph/graph_rig.h"
#include "anim/graph/snapshot.h"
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
  // The encoding is canonical: the current version re-encodes to exactly these bytes; an older
  // one (version 3, no root motion) to current bytes that are canonical themselves.
  const std::string again = instance.Snapshot();
  if (bytes.size() >= 8 && static_cast<uint8_t>(bytes[4]) == kSnapshotVersion) {
    if (again != bytes) std::abort();
  } else {
    GraphInstance current(graph);
    if (!current.Restore(again, &error) || current.Snapshot() != again) std::abort();
    posecast::fuzzing::Reached("restored_old_version");
  }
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
