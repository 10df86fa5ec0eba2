// Graph files (TOML) to a validated GraphDef bound to a rig. Every problem is reported at once,
// each as "<label>: <place>: <message>", e.g.
//   fox.graph.toml: machines.loco.transitions[2].when: unknown parameter 'sped'
// The file format is described in anim/README.md.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "anim/graph/graph_def.h"

namespace posecast::graph {

struct LoadResult {
  std::shared_ptr<const GraphDef> graph;  // null when any problem was found
  std::vector<std::string> problems;      // formatted, in file order where possible
};

// Reads only the top-level `rig` key ("default" or a glTF path relative to the graph file), so
// a caller can load the rig before LoadGraph. Returns false and appends problems when the text
// does not parse or has no string `rig`.
bool ReadRigName(std::string_view text, std::string_view label, std::string* rig,
                 std::vector<std::string>* problems);

// Parses, validates and binds `text` against `rig` (which must outlive nothing: it is shared).
// Never throws; a null rig is reported as a problem.
LoadResult LoadGraph(std::string_view text, std::string_view label, std::shared_ptr<const Rig> rig);

}  // namespace posecast::graph
