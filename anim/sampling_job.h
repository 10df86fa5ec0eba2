// Samples a Clip at one time into a local pose. Per-instance state (key cursors) lives in a
// caller-owned SamplingContext so that advancing time costs O(1) amortised per track.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "anim/clip.h"

namespace posecast::anim {

enum class WrapMode : uint8_t { kClamp, kLoop, kPingPong };

// Maps time t (seconds, unbounded) into [clip.start_time, clip.end_time] by clamping, looping
// (period = duration; t = end_time wraps to start_time) or ping-pong (period = 2 * duration,
// forwards then backwards). A zero-length clip or a non-finite t returns start_time.
float WrapTime(float t, const Clip& clip, WrapMode mode);

// Key cursors, one per track of the clip it was last used with. Sized once with Resize (the
// only allocation); a cursor is a hint, so a stale one costs a search, never a wrong answer.
struct SamplingContext {
  std::vector<uint32_t> cursors;
  void Resize(int num_tracks);
};

// Evaluates one track at time t (seconds on the file's timeline; outside the track's key range
// the first/last key holds). Writes track.width floats to out (rotation: x,y,z,w, unit).
// STEP holds the previous key (t equal to a key time gives that key); LINEAR lerps, rotations by
// slerp the short way (anim/slerp.h); CUBICSPLINE is the glTF Hermite form with tangents scaled
// by the key interval, rotations normalised after. `cursor` is an in/out hint (index of the key
// at or before t): correct bracket or a few keys ahead costs O(1), otherwise a binary search.
// `track` must belong to `clip`, which passed Clip::Validate.
void SampleTrack(const Clip& clip, const Track& track, float t, uint32_t& cursor, float* out);

// Validate fails when:
// - skeleton, clip or context is null, or context->cursors.size() != clip->num_tracks();
// - output.size() != skeleton->num_slots();
// - morph_weights.size() is neither 0 nor skeleton->num_morph_weights();
// - time is not finite.
// Precondition (checked once at load, not per tick): clip->Validate(*skeleton) passed.
// Run writes every slot: animated T/R/S from the clip, the rest pose elsewhere; morph weights of
// the mesh slot from a kWeights track when present, rest weights otherwise. It does not
// allocate; the job owns no buffer.
// Two arithmetics: a prepared clip (PrepareClip, done by the importer) has its key poses
// interpolated whole (InterpolatePoses: lerp, fast slerp) and its other tracks sampled one by
// one; `reference`, or an unprepared clip, samples every track on its own with SampleTrack
// (exact slerp) -- what the fast form is tested against (within 1e-6 rad per rotation).
struct SamplingJob {
  const Skeleton* skeleton = nullptr;
  const Clip* clip = nullptr;
  float time = 0.0f;  // seconds on the clip's own timeline (already wrapped by the caller)
  SamplingContext* context = nullptr;
  std::span<Transform> output;
  std::span<float> morph_weights;
  bool reference = false;

  bool Validate() const;
  bool Run() const;  // false (and nothing written) when Validate fails
};

}  // namespace posecast::anim
