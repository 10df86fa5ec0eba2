// Rigs for graphs: the embedded default character, or a glTF file (first skin, else the node
// hierarchy), and the whole "read graph file, load its rig, load the graph" sequence.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "anim/graph/graph_loader.h"

namespace posecast::graph {

// `name` is "default" or a glTF path (relative paths resolve against base_dir). Returns null
// and sets *error (one line) on failure.
std::shared_ptr<const Rig> LoadRig(std::string_view name, const std::filesystem::path& base_dir,
                                   std::string* error);

// Loads a graph from text: its `rig` key (or rig_override when non-empty) picks the rig,
// relative paths against base_dir. label names the graph in problems.
LoadResult LoadGraphWithRig(std::string_view text, std::string_view label,
                            const std::filesystem::path& base_dir, std::string_view rig_override);

// Reads `path` and loads it as above (label = the file name).
LoadResult LoadGraphFile(const std::filesystem::path& path, std::string_view rig_override);

}  // namespace posecast::graph
