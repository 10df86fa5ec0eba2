// Phase arithmetic shared by the machine step (events) and pose evaluation (sampling).
// A state's phase is its normalised time, unwrapped: it starts at 0 when the state is entered
// and counts loops (1.5 = half-way through the second cycle). In a marker-synchronised blend
// space the phase counts sync-marker cycles instead, so every clip is at the same fraction of the
// same marker interval (feet down together).
#pragma once

#include "anim/graph/graph_def.h"

namespace posecast::graph {

// Phase to the clip's unwrapped normalised time (before cycle offset and loop mode). Identity
// unless `marker_sync`, in which case phase 0 is the clip's first marker. Strictly increasing.
double PhaseToClipCycles(const ClipDef& clip, bool marker_sync, double phase);
// Inverse of PhaseToClipCycles.
double ClipCyclesToPhase(const ClipDef& clip, bool marker_sync, double cycles);

// Unwrapped normalised time (after cycle offset) to the normalised time sampled, by loop mode:
// once clamps to [0, 1], repeat wraps to [0, 1), pingpong bounces.
double WrapNormalized(LoopMode loop, double cycles);

// Calls emit(cycles) for every crossing of `event.at` by the clip's wrapped time when its
// unwrapped time moves over (from, to] (or exactly `from` when `include_from`), in increasing
// order. At most `limit` calls; returns the number of crossings found beyond the limit.
template <class Emit>
int ForEachCrossing(LoopMode loop, double at, double from, double to, bool include_from, int limit,
                    Emit&& emit);

}  // namespace posecast::graph

#include "anim/graph/clip_time_inl.h"
