// Snapshots of a GraphInstance's runtime state (GraphInstance::Snapshot / Restore).
//
// Byte layout, all integers and floats little-endian, floats as their IEEE bit patterns (so a
// restore is bit exact):
//   "PCGS" | u32 version (kSnapshotVersion) | u64 GraphIdentityHash | i64 next tick
//   u32 parameter count, then per parameter: smoothed (f32 x, f32 y, i32 i), target (same)
//   u64 pending trigger bits | kMaxTriggers × i32 trigger age
//   u32 machine slot count, then per slot: i32 stack count, i64 last tick, and per stack entry
//     i16 state, i16 transition, f64 elapsed, f64 phase, f64 fade elapsed, f64 fade duration,
//     f32 fade weight
// Nothing may follow. Sampling cursors are not stored: they are search hints and sampling does
// not depend on them. Per-tick outputs (palette, events, reports) are not state: they are
// recomputed by the next tick.
#pragma once

#include <cstdint>

#include "anim/graph/graph_def.h"

namespace posecast::graph {

inline constexpr uint32_t kSnapshotVersion = 1;
inline constexpr char kSnapshotMagic[4] = {'P', 'C', 'G', 'S'};

// FNV-1a 64 over everything a snapshot's meaning depends on: tick rate, parameter names, types
// and trigger bits, clip names and durations, machines' states and transitions, the machine
// slot tree, layers, and the rig's joint names and parents. A snapshot restores only into an
// instance whose graph has the same hash.
uint64_t GraphIdentityHash(const GraphDef& graph);

}  // namespace posecast::graph
