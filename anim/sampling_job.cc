#include "anim/sampling_job.h"

#include <algorithm>
#include <cmath>

#include "anim/interpolate.h"
#include "anim/slerp.h"

namespace posecast::anim {
namespace {

// Forward steps a cursor tries before falling back to a binary search. At a tick rate above
// the key rate the bracket is the cursor's or the next one, so this almost never searches.
constexpr int kCursorForwardSteps = 4;

// Index k of the key interval with times[k] <= t < times[k+1], for times[0] < t < times[n-1]
// (so n >= 2 and the answer is in [0, n-2]). `hint` is the previous answer, possibly stale.
inline uint32_t FindKeyInterval(const float* times, uint32_t n, float t, uint32_t hint) {
  if (hint < n - 1 && times[hint] <= t) {
    for (int step = 0; step < kCursorForwardSteps && hint < n - 1; ++step, ++hint) {
      if (t < times[hint + 1]) return hint;
    }
  }
  // Largest k with times[k] <= t; t < times[n-1] keeps it at most n-2.
  const float* after = std::upper_bound(times, times + n, t);
  return static_cast<uint32_t>(after - times) - 1;
}

inline void Copy(const float* in, uint32_t width, float* out) {
  for (uint32_t c = 0; c < width; ++c) out[c] = in[c];
}

inline void Normalize4(float* q, const float* fallback) {
  const float length2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
  if (!(length2 > 1e-24f)) {
    Copy(fallback, 4, q);
    return;
  }
  const float inv_length = 1.0f / std::sqrt(length2);
  for (int c = 0; c < 4; ++c) q[c] *= inv_length;
}

inline void SlerpKeys(const float* a, const float* b, float u, float* out) {
  slerp_detail::SlerpLane<float>(a, b, u, out);
}

// glTF 2.0 Appendix C (cubic spline): with s in [0,1] and td = t1 - t0,
// p(s) = (2s^3 - 3s^2 + 1) v0 + td (s^3 - 2s^2 + s) b0 + (-2s^3 + 3s^2) v1 + td (s^3 - s^2) a1,
// where key k stores (a_k in-tangent, v_k value, b_k out-tangent).
inline void Hermite(const float* key0, const float* key1, uint32_t width, float s, float td,
                    float* out) {
  const float s2 = s * s;
  const float s3 = s2 * s;
  const float h_v0 = 2.0f * s3 - 3.0f * s2 + 1.0f;
  const float h_b0 = td * (s3 - 2.0f * s2 + s);
  const float h_v1 = -2.0f * s3 + 3.0f * s2;
  const float h_a1 = td * (s3 - s2);
  const float* v0 = key0 + width;
  const float* b0 = key0 + 2 * width;
  const float* a1 = key1;
  const float* v1 = key1 + width;
  for (uint32_t c = 0; c < width; ++c) {
    out[c] = h_v0 * v0[c] + h_b0 * b0[c] + h_v1 * v1[c] + h_a1 * a1[c];
  }
}

}  // namespace

float WrapTime(float t, const Clip& clip, WrapMode mode) {
  const float start = clip.start_time;
  const float duration = clip.end_time - clip.start_time;
  if (!std::isfinite(t) || !(duration > 0.0f)) return start;
  switch (mode) {
    case WrapMode::kClamp:
      return std::clamp(t, start, clip.end_time);
    case WrapMode::kLoop: {
      float local = std::fmod(t - start, duration);
      if (local < 0.0f) local += duration;
      // fmod is exact, but local + duration above may round up to the period itself.
      if (local >= duration) local = 0.0f;
      return start + local;
    }
    case WrapMode::kPingPong: {
      const float period = 2.0f * duration;
      float local = std::fmod(t - start, period);
      if (local < 0.0f) local += period;
      if (local >= period) local = 0.0f;
      if (local > duration) local = period - local;
      return start + local;
    }
  }
  return start;
}

void SamplingContext::Resize(int num_tracks) {
  cursors.assign(static_cast<size_t>(std::max(num_tracks, 0)), 0u);
}

void SampleTrack(const Clip& clip, const Track& track, float t, uint32_t& cursor, float* out) {
  const float* times = clip.times.data() + track.first_key;
  const float* values = clip.values.data() + track.first_value;
  const uint32_t n = track.num_keys;
  const uint32_t width = track.width;
  const bool cubic = track.interpolation == Interpolation::kCubicSpline;
  const uint32_t key_stride = cubic ? 3 * width : width;
  const uint32_t value_in_key = cubic ? width : 0;  // the value sits between the tangents

  if (n == 1 || !(t > times[0])) {
    cursor = 0;
    Copy(values + value_in_key, width, out);
    return;
  }
  if (t >= times[n - 1]) {
    cursor = n - 1;
    Copy(values + (n - 1) * key_stride + value_in_key, width, out);
    return;
  }
  const uint32_t k = FindKeyInterval(times, n, t, cursor);
  cursor = k;
  const float* key0 = values + k * key_stride;
  const float* key1 = key0 + key_stride;
  switch (track.interpolation) {
    case Interpolation::kStep:
      Copy(key0, width, out);
      return;
    case Interpolation::kLinear: {
      const float u = (t - times[k]) / (times[k + 1] - times[k]);
      if (track.path == TrackPath::kRotation) {
        SlerpKeys(key0, key1, u, out);
      } else {
        const float one_minus_u = 1.0f - u;
        for (uint32_t c = 0; c < width; ++c) out[c] = one_minus_u * key0[c] + u * key1[c];
      }
      return;
    }
    case Interpolation::kCubicSpline: {
      const float td = times[k + 1] - times[k];
      Hermite(key0, key1, width, (t - times[k]) / td, td, out);
      if (track.path == TrackPath::kRotation) Normalize4(out, key0 + width);
      return;
    }
  }
}

bool SamplingJob::Validate() const {
  bool valid = skeleton != nullptr && clip != nullptr && context != nullptr;
  if (!valid) return false;
  valid &= context->cursors.size() == clip->tracks.size();
  valid &= output.size() == static_cast<size_t>(skeleton->num_slots());
  valid &= morph_weights.empty() ||
           morph_weights.size() == static_cast<size_t>(skeleton->num_morph_weights());
  valid &= std::isfinite(time);
  return valid;
}

namespace {

// Where a track's values go in the pose, or null for morph weights.
float* ChannelOf(const Track& track, std::span<Transform> output) {
  Transform& slot = output[static_cast<size_t>(track.slot)];
  switch (track.path) {
    case TrackPath::kTranslation:
      return &slot.translation.x;
    case TrackPath::kRotation:
      return &slot.rotation.x;
    case TrackPath::kScale:
      return &slot.scale.x;
    case TrackPath::kWeights:
      break;
  }
  return nullptr;
}

// Track `index` of the job's clip on its own (SampleTrack), into the pose or the morph weights.
void SampleOneTrack(const SamplingJob& job, size_t index) {
  const Track& track = job.clip->tracks[index];
  uint32_t& cursor = job.context->cursors[index];
  if (float* out = ChannelOf(track, job.output)) {
    SampleTrack(*job.clip, track, job.time, cursor, out);
  } else if (!job.morph_weights.empty() && track.slot == job.skeleton->mesh_slot) {
    // Only the skinned mesh's weights are part of the pose; other nodes' are ignored here.
    SampleTrack(*job.clip, track, job.time, cursor, job.morph_weights.data());
  }
}

// The key poses' slots: the bracketing key poses interpolated, or one of them held outside the
// key range (as SampleTrack holds the first / last key).
void SampleKeyPoses(const SamplingJob& job) {
  const KeyPoses& keys = job.clip->key_poses;
  const float* times = job.clip->times.data() + keys.first_key;
  const uint32_t n = keys.num_keys;
  const size_t count = static_cast<size_t>(keys.num_slots);
  const std::span<Transform> out = job.output.subspan(static_cast<size_t>(keys.first_slot), count);
  const Transform* poses = keys.poses.data();
  uint32_t& cursor = job.context->cursors[keys.cursor_track];
  const float t = job.time;
  uint32_t held = UINT32_MAX;
  if (n == 1 || !(t > times[0])) {
    held = 0;
  } else if (t >= times[n - 1]) {
    held = n - 1;
  }
  if (held != UINT32_MAX) {
    cursor = held;
    std::copy_n(poses + size_t{held} * count, count, out.begin());
    return;
  }
  const uint32_t k = FindKeyInterval(times, n, t, cursor);
  cursor = k;
  const float u = (t - times[k]) / (times[k + 1] - times[k]);
  InterpolatePoses(std::span<const Transform>(poses + size_t{k} * count, count),
                   std::span<const Transform>(poses + size_t{k + 1} * count, count), u, out);
}

}  // namespace

bool SamplingJob::Run() const {
  if (!Validate()) return false;
  if (!morph_weights.empty()) {
    std::copy(skeleton->rest_morph_weights.begin(), skeleton->rest_morph_weights.end(),
              morph_weights.begin());
  }
  const std::span<const Transform> rest = skeleton->rest_pose;
  const KeyPoses& keys = clip->key_poses;
  if (reference || keys.num_keys == 0) {
    std::copy(rest.begin(), rest.end(), output.begin());
    for (size_t i = 0; i < clip->tracks.size(); ++i) SampleOneTrack(*this, i);
    return true;
  }
  // Slots outside the key poses take the rest pose; tracks outside them are sampled after.
  const size_t first = static_cast<size_t>(keys.first_slot);
  const size_t end = first + static_cast<size_t>(keys.num_slots);
  std::copy(rest.begin(), rest.begin() + first, output.begin());
  std::copy(rest.begin() + end, rest.end(), output.begin() + end);
  SampleKeyPoses(*this);
  for (const uint32_t i : keys.other_tracks) SampleOneTrack(*this, i);
  return true;
}

}  // namespace posecast::anim
