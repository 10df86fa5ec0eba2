// Snapshots of a GraphInstance's runtime state (GraphInstance::Snapshot / Restore).
//
// Byte layout, all integers and floats little-endian, floats as their IEEE bit patterns (so a
// restore is bit exact):
//   "PCGS" | u32 version (kSnapshotVersion) | u64 GraphIdentityHash | i64 next tick
//   u32 parameter count, then per parameter: smoothed (f32 x, f32 y, f32 z, i32 i), target (same)
//   u64 pending trigger bits | kMaxTriggers × i32 trigger age
//   u32 machine slot count, then per slot: i32 stack count, i64 last tick, and per stack entry
//     i16 state, i16 transition, f64 elapsed, f64 phase, f64 fade elapsed, f64 fade duration,
//     f32 fade weight
//   u32 IK target slot count, then per slot: u8 set, f32 x, f32 y, f32 z, f32 weight (all 0 when
//     not set) | u32 IK warm-start count, then per quaternion f32 w, x, y, z (chain nodes in
//     declaration order, each joint of the chain but its end)
//   u32 skeleton slot count, then per slot: u8 override set, and when set f32 rotation w, x, y,
//     z, f32 translation x, y, z, u8 has_translation, u8 model_space, f32 weight
//   u32 inertializing machine slot count (slots with an inertializing transition, in slot
//     order), then per one: u8 phase (0 idle, 1 extrapolating, 2 decaying), i16 transition,
//     i64 fire tick, i64 output ticks [2], i64 target tick, f64 duration, elapsed, quintic
//     length, tau; per stored output (tick >= 0) and, when extrapolating, the target: per
//     skeleton slot f32 translation x, y, z, rotation w, x, y, z; when decaying, per skeleton
//     slot rotation then translation offset x0 and its velocity v0 (f32 x, y, z each)
//   (version 4) f64 placement x, y, z, yaw; per inertializing machine slot (same order) f32
//     root velocity x, y, z, yaw and root velocity offset x, y, z, yaw
// Nothing may follow. Version 3 (no root motion) is still read: placement at the origin. Sampling
// cursors are not stored: they are search hints and sampling does not depend on them. Per-tick
// outputs (palette, events, reports) are not state: they are recomputed by the next tick.
#pragma once

#include <cstdint>

#include "anim/graph/graph_def.h"

namespace posecast::graph {

// 2: vec3 parameters (z), IK target slots and chain warm starts.
// 3: joint overrides and inertialization state.
// 4: root motion: the accumulated placement and the inertializations' root velocities.
inline constexpr uint32_t kSnapshotVersion = 4;
inline constexpr uint32_t kSnapshotVersionNoRootMotion = 3;  // still read
inline constexpr char kSnapshotMagic[4] = {'P', 'C', 'G', 'S'};

// FNV-1a 64 over everything a snapshot's meaning depends on: tick rate, parameter names, types
// and trigger bits, clip names and durations, machines' states and transitions, the machine
// slot tree, layers, and the rig's joint names and parents. A snapshot restores only into an
// instance whose graph has the same hash.
uint64_t GraphIdentityHash(const GraphDef& graph);

}  // namespace posecast::graph
