// The TOML half of VmcEntityConfig (config.h), for config.cc only (toml++ stays private).
#pragma once

#include <toml++/toml.h>

#include <string>

#include "server/daemon/bindings_toml.h"
#include "server/daemon/config.h"

namespace posecast::daemon {

// The entity key `vmc`: an inline table or an [entities.vmc] table with
//   in = "HOST:PORT" | "PORT"   out = "HOST:PORT"   sources = ["127.0.0.1", ...]
//   weight = 0..1   mask = ["LeftShoulder/*", "Neck", ...]   hold = "2s"   fade = "500ms"
//   bones = { Hips = "joint", ... }   blendshapes = { A = "mouth_open", ... }
// Names are checked against HumanBodyBones here, joints and morphs once rigs are loaded.
// `place` is "entities[i].vmc"; problems go through `problem` with "line N: " before it.
void ParseEntityVmc(const toml::node& node, const std::string& place, const ProblemFn& problem,
                    VmcEntityConfig& out);

}  // namespace posecast::daemon
