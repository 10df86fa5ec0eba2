// The demo behaviour of an entity (config `wander = true`): its `speed` parameter drifts to a
// new target every 3 s (idle every fourth segment) and its `wave` trigger fires every 7 s. A pure
// function of the entity's seed and the tick, so the same seed and tick give the same inputs on
// any run, restart or machine.
#pragma once

#include <cstdint>

#include "anim/graph/graph_def.h"

namespace posecast::daemon {

struct Wander {
  bool on = false;
  uint64_t seed = 1;
  int speed_param = -1;  // float parameter `speed`, or -1
  int wave_param = -1;   // trigger `wave`, or -1
};

// The wander of a graph: its `speed` (float) and `wave` (trigger) parameters when it has them.
Wander BindWander(const graph::GraphDef& def, bool on, uint64_t seed);

struct WanderStep {
  bool set_speed = false;
  float speed = 0.0f;
  bool fire_wave = false;
};
// What the wander applies at `tick`.
WanderStep WanderAt(const Wander& wander, const graph::GraphDef& def, int64_t tick,
                    int tick_rate_hz);

}  // namespace posecast::daemon
