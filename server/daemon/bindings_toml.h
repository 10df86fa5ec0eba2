// The TOML half of bindings.h, for config.cc and bindings.cc only (toml++ stays private).
#pragma once

#include <toml++/toml.h>

#include <functional>
#include <string>
#include <string_view>

#include "server/daemon/bindings.h"

namespace posecast::daemon {

using ProblemFn = std::function<void(std::string_view place, std::string_view message)>;

// Handles the entity keys `controller`, `record` and `bindings` (config.cc calls it for them).
// `place` is "entities[i].KEY"; problems go through `problem` with "line N: " before the place.
void ParseEntityInput(std::string_view key, const toml::node& node, const std::string& place,
                      const ProblemFn& problem, EntityInputConfig& out);

}  // namespace posecast::daemon
