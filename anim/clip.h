// Runtime animation clip bound to one Skeleton: tracks address skeleton slots, not glTF nodes.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "anim/skeleton.h"

namespace posecast::anim {

enum class Interpolation : uint8_t { kStep, kLinear, kCubicSpline };
enum class TrackPath : uint8_t { kTranslation, kRotation, kScale, kWeights };

// One glTF channel+sampler. Keys are contiguous in Clip::times [first_key, first_key+num_keys).
// Values are contiguous in Clip::values starting at first_value, `width` floats per element
// (3 for T/S, 4 for R stored x,y,z,w, number of morph targets for weights). For kCubicSpline
// each key holds three elements in glTF order: in-tangent, value, out-tangent.
struct Track {
  int16_t slot = 0;
  TrackPath path = TrackPath::kTranslation;
  Interpolation interpolation = Interpolation::kLinear;
  uint16_t width = 3;
  uint32_t first_key = 0;
  uint32_t num_keys = 0;
  uint32_t first_value = 0;
};

// Load-time sampling layout (PrepareClip): the LINEAR translation, rotation and scale tracks that
// share the clip's most used range of key times, stored as one whole pose per key over the slots
// [first_slot, first_slot + num_slots). Channels without such a track hold the skeleton's rest
// value, so sampling all of them is one InterpolatePoses between two key poses; the tracks not in
// `poses` (other key times, STEP, CUBICSPLINE, weights) are sampled one by one after. Derived
// data: Clip::Validate checks that it is exactly what PrepareClip builds from the tracks.
struct KeyPoses {
  uint32_t first_key = 0;     // the shared range of Clip::times
  uint32_t num_keys = 0;      // 0: no key poses (the SamplingJob samples every track on its own)
  uint32_t cursor_track = 0;  // the track whose context cursor the shared range uses
  int16_t first_slot = 0;
  int16_t num_slots = 0;
  std::vector<Transform> poses;        // num_keys * num_slots, key k at k * num_slots
  std::vector<uint32_t> other_tracks;  // indices into Clip::tracks, in order
};

// Times are seconds on the file's timeline. Rotation values are unit quaternions (x,y,z,w);
// the importer renormalises them. A clip may animate slots that are not skin joints.
struct Clip {
  std::string name;         // glTF name, or "#<animation index>" when unnamed
  float start_time = 0.0f;  // smallest key time over all tracks
  float end_time = 0.0f;    // largest key time over all tracks
  std::vector<Track> tracks;
  std::vector<float> times;
  std::vector<float> values;
  KeyPoses key_poses;  // empty unless PrepareClip ran

  float duration() const { return end_time - start_time; }
  int num_tracks() const { return static_cast<int>(tracks.size()); }

  // Empty when consistent with `skeleton`, else the first problem found: start/end not finite
  // or start > end; a track whose slot is out of range; width not 3 (T/S), 4 (R) or >= 1 (weights),
  // and weights on the mesh slot not num_morph_weights() wide; an unknown path or interpolation;
  // two tracks with the same slot and path; no keys; keys or values past the end of times/values
  // (values: num_keys * width, times 3 for CUBICSPLINE); key times not finite, not strictly
  // increasing or outside [start_time, end_time]; values not finite; rotation key values (not
  // cubic tangents) not unit (IsUnitRotation); key_poses other than what PrepareClip builds
  // from these tracks for this skeleton. The jobs assume a clip that passed this check.
  std::string Validate(const Skeleton& skeleton) const;
};

// Load-time optimisation, optional and result-preserving: tracks whose key times are identical
// (glTF exporters usually give every channel of an animation the same input accessor) are made
// to share one range of `times`, and tracks are reordered so that sharers are adjacent. The
// SamplingJob then finds the key interval once per shared range instead of once per track.
// Samples are bit-identical before and after; contexts must be sized after calling it. It drops
// key_poses (their track indices no longer hold): call PrepareClip instead.
void ShareKeyTimes(Clip& clip);

// The load-time preparation the importer does for every clip: ShareKeyTimes, then key_poses for
// `skeleton` (see KeyPoses). Idempotent. `clip` must have passed Validate(skeleton).
void PrepareClip(Clip& clip, const Skeleton& skeleton);

// The KeyPoses PrepareClip stores for clip and skeleton (clip's tracks as they are).
KeyPoses BuildKeyPoses(const Clip& clip, const Skeleton& skeleton);

}  // namespace posecast::anim
