// The demo behaviour of an entity (config `wander = true`): its `speed` parameter drifts to a
// new target every 3 s (idle every fourth segment) and its `wave` trigger fires every 7 s. A pure
// function of the entity's seed and the tick, so the same seed and tick give the same inputs on
// any run, restart or machine. With root motion it also turns the character back toward where
// it started (WanderSteer), from its placement, which snapshots carry.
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

// The wander's steering, for graphs with root motion (the character travels): beyond
// kWanderRadius metres from the origin of its placement frame and not heading back, it turns
// toward the origin at up to kWanderTurnRate, so it stays within a bounded area (at the default
// graph's top speed, 8 m/s, a turn takes a circle of 3.2 m radius: under 12 m from the origin).
// Returns `placement` turned for a step of `seconds`.
inline constexpr float kWanderRadius = 5.0f;    // metres
inline constexpr float kWanderTurnRate = 2.5f;  // radians per second
anim::RootPlacement WanderSteer(const anim::RootPlacement& placement, double seconds);

}  // namespace posecast::daemon
