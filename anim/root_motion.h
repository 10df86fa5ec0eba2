// Root motion: a joint's horizontal motion (translation in x, z and yaw about +Y, in its
// parent's frame) taken out of a clip so the character animates in place and the displacement
// moves the entity instead. The arithmetic is on 2D rigid transforms (position on the ground,
// yaw); it is exact across loops: a repeating clip's unwrapped time n + f is n whole cycles
// (each the clip's end relative to its start) followed by the part up to f, so a loop adds the
// full cycle displacement and never jumps back. Semantics in anim/graph/README ("Root motion").
#pragma once

#include <cstdint>

#include "anim/clip.h"
#include "anim/sampling_job.h"
#include "anim/transform.h"

namespace posecast::anim {

// Motion over some time in the frame of its start: translation (metres; y is 0 for extracted
// motion) and yaw (radians about +Y). Deltas of one instant blend linearly (Lerp, Add).
struct RootDelta {
  glm::vec3 translation{0.0f};
  float yaw = 0.0f;
};

RootDelta Lerp(const RootDelta& a, const RootDelta& b, float u);
RootDelta Scaled(const RootDelta& a, float w);
RootDelta Added(const RootDelta& a, const RootDelta& b);

// A placement on the ground: position (world, metres) and yaw about +Y. In double: it sums a
// delta per tick for as long as the entity lives (in float, 10 minutes of walking drift 0.13 m).
struct RootPlacement {
  glm::dvec3 position{0.0};
  double yaw = 0.0;
};
// `delta` (in the frame of `p`) applied to `p`: position += R(yaw) * translation, yaw += dyaw
// (wrapped to (-pi, pi]).
RootPlacement Apply(const RootPlacement& p, const RootDelta& delta);
// The placement as a matrix (T * R_y), model -> world.
glm::mat4 ToMatrix(const RootPlacement& p);

// Yaw of a rotation: the angle of its twist about +Y.
float YawOf(const glm::quat& q);
// The joint's transform with its horizontal translation set to the rest pose's and its yaw
// removed: what extraction leaves in the pose (the vertical motion and the tilt stay).
void RemoveHorizontalMotion(const Transform& rest, Transform& joint);

// The extracted motion of one joint of a clip between two unwrapped normalised times
// (0 = start_time, 1 = end_time, 2.5 = halfway through the third cycle), in the frame of the
// joint's horizontal placement at `from_cycles`.
//   kLoop: whole cycles compose the clip's end-relative-to-start motion, as above.
//   kClamp: both times clamped to [0, 1] (a clip played once stops moving at its end).
//   kPingPong: both times folded into [0, 1] (forth and back: no net motion over a period).
// Validate fails when: clip is null; translation_track / rotation_track is neither -1 nor a
// track of the clip with that path and slot == slot; from or to is not finite or they are more
// than kMaxCycles apart (a delta spans a tick, not a lifetime); the clip's duration is not > 0;
// output is null. A joint with neither track has no motion (output zero). Precondition (checked
// at load): clip->Validate(skeleton) passed. No allocation; the job owns no buffer.
struct RootMotionJob {
  static constexpr double kMaxCycles = 1 << 16;
  const Clip* clip = nullptr;
  int slot = 0;
  int translation_track = -1;  // index into clip->tracks, or -1
  int rotation_track = -1;
  Transform rest;  // the joint's rest pose (for the channels without a track)
  WrapMode wrap = WrapMode::kLoop;
  double from_cycles = 0.0;
  double to_cycles = 0.0;
  RootDelta* output = nullptr;

  bool Validate() const;
  bool Run() const;  // false (output untouched) when Validate fails
};

// The joint's horizontal placement in the clip at `time` (seconds on the file's timeline).
RootPlacement SampleRootPlacement(const Clip& clip, int translation_track, int rotation_track,
                                  const Transform& rest, float time);
// The clip's translation/rotation track of `slot`, or -1.
int FindTrack(const Clip& clip, int slot, TrackPath path);

}  // namespace posecast::anim
