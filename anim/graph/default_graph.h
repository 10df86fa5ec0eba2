// The default graph for the embedded default character (`posecast graph show default`).
// Names relied on outside the project: parameter `speed` (float, m/s, [0, 8], default 0) and
// trigger `wave`; layer `base` with states `idle` and `locomotion` (1D blend of walk and run by
// speed); layer `upper_body` with states `none` and `wave`.
#pragma once

#include <string_view>

namespace posecast::graph {

// The graph as TOML text (rig = "default").
std::string_view DefaultGraphToml();

}  // namespace posecast::graph
