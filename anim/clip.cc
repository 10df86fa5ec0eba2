#include "anim/clip.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

namespace posecast::anim {
namespace {

const char* PathName(TrackPath path) {
  switch (path) {
    case TrackPath::kTranslation:
      return "translation";
    case TrackPath::kRotation:
      return "rotation";
    case TrackPath::kScale:
      return "scale";
    case TrackPath::kWeights:
      return "weights";
  }
  return "unknown path";
}

bool InKeyPoses(const Track& track) {
  return track.interpolation == Interpolation::kLinear && track.path != TrackPath::kWeights;
}

bool SameKeyPoses(const KeyPoses& a, const KeyPoses& b) {
  return a.first_key == b.first_key && a.num_keys == b.num_keys &&
         a.cursor_track == b.cursor_track && a.first_slot == b.first_slot &&
         a.num_slots == b.num_slots && a.other_tracks == b.other_tracks &&
         a.poses.size() == b.poses.size() &&
         (a.poses.empty() ||
          std::memcmp(a.poses.data(), b.poses.data(), a.poses.size() * sizeof(Transform)) == 0);
}

std::string TrackError(const Clip& clip, size_t index, const std::string& what) {
  return "clip '" + clip.name + "': tracks[" + std::to_string(index) + "]: " + what;
}

}  // namespace

std::string Clip::Validate(const Skeleton& skeleton) const {
  if (!std::isfinite(start_time) || !std::isfinite(end_time) || start_time > end_time) {
    return "clip '" + name + "': start_time " + std::to_string(start_time) + " and end_time " +
           std::to_string(end_time) + " are not a finite, ordered range";
  }
  const int num_slots = skeleton.num_slots();
  // One bit per (slot, path): glTF forbids two channels with the same target in one animation.
  std::vector<uint8_t> targeted(static_cast<size_t>(num_slots), 0);
  for (size_t i = 0; i < tracks.size(); ++i) {
    const Track& track = tracks[i];
    const std::string path = PathName(track.path);
    if (track.slot < 0 || track.slot >= num_slots) {
      return TrackError(*this, i,
                        "slot " + std::to_string(track.slot) + " is outside the " +
                            std::to_string(num_slots) + " skeleton slots");
    }
    switch (track.path) {
      case TrackPath::kTranslation:
      case TrackPath::kScale:
        if (track.width != 3) return TrackError(*this, i, path + " width must be 3");
        break;
      case TrackPath::kRotation:
        if (track.width != 4) return TrackError(*this, i, "rotation width must be 4");
        break;
      case TrackPath::kWeights:
        if (track.width == 0) return TrackError(*this, i, "weights width must be at least 1");
        if (track.slot == skeleton.mesh_slot && track.width != skeleton.num_morph_weights()) {
          return TrackError(*this, i,
                            "weights width " + std::to_string(track.width) +
                                " differs from the mesh's " +
                                std::to_string(skeleton.num_morph_weights()) + " morph targets");
        }
        break;
      default:
        return TrackError(*this, i, "unknown path");
    }
    if (track.interpolation != Interpolation::kStep &&
        track.interpolation != Interpolation::kLinear &&
        track.interpolation != Interpolation::kCubicSpline) {
      return TrackError(*this, i, "unknown interpolation");
    }
    const uint8_t bit = static_cast<uint8_t>(1u << static_cast<unsigned>(track.path));
    if (targeted[static_cast<size_t>(track.slot)] & bit) {
      return TrackError(*this, i,
                        "a second " + path + " track for slot " + std::to_string(track.slot));
    }
    targeted[static_cast<size_t>(track.slot)] |= bit;

    if (track.num_keys == 0) return TrackError(*this, i, "has no keys");
    const uint64_t key_end = uint64_t{track.first_key} + track.num_keys;
    if (key_end > times.size()) {
      return TrackError(*this, i,
                        "keys [" + std::to_string(track.first_key) + ", " +
                            std::to_string(key_end) + ") run past the " +
                            std::to_string(times.size()) + " key times");
    }
    const uint64_t elements_per_key = track.interpolation == Interpolation::kCubicSpline ? 3 : 1;
    const uint64_t value_count = uint64_t{track.num_keys} * elements_per_key * track.width;
    const uint64_t value_end = uint64_t{track.first_value} + value_count;
    if (value_end > values.size()) {
      return TrackError(*this, i,
                        "needs " + std::to_string(value_count) + " values from " +
                            std::to_string(track.first_value) + " but the clip has " +
                            std::to_string(values.size()));
    }
    for (uint32_t k = 0; k < track.num_keys; ++k) {
      const float t = times[track.first_key + k];
      if (!std::isfinite(t)) {
        return TrackError(*this, i, "key " + std::to_string(k) + " time is not finite");
      }
      if (k > 0 && !(t > times[track.first_key + k - 1])) {
        return TrackError(*this, i,
                          "key " + std::to_string(k) + " time " + std::to_string(t) +
                              " is not after the previous key");
      }
      if (t < start_time || t > end_time) {
        return TrackError(*this, i,
                          "key " + std::to_string(k) + " time " + std::to_string(t) +
                              " is outside the clip's [start_time, end_time]");
      }
    }
    const float* v = values.data() + track.first_value;
    for (uint64_t e = 0; e < value_count; ++e) {
      if (!std::isfinite(v[e])) {
        return TrackError(*this, i, "value " + std::to_string(e) + " is not finite");
      }
    }
    if (track.path == TrackPath::kRotation) {
      // Tangents of a cubic spline are free; the key values themselves must be unit.
      for (uint32_t k = 0; k < track.num_keys; ++k) {
        const float* q = v + (k * elements_per_key + (elements_per_key == 3 ? 1 : 0)) * 4;
        if (!IsUnitRotation(glm::quat(q[3], q[0], q[1], q[2]))) {
          return TrackError(*this, i,
                            "rotation key " + std::to_string(k) + " is not a unit quaternion");
        }
      }
    }
  }
  // Unprepared clips (no key poses at all) are sampled track by track.
  const bool prepared =
      key_poses.num_keys > 0 || !key_poses.poses.empty() || !key_poses.other_tracks.empty();
  if (prepared && !SameKeyPoses(key_poses, BuildKeyPoses(*this, skeleton))) {
    return "clip '" + name + "': key_poses do not match its tracks (run PrepareClip again)";
  }
  return {};
}

KeyPoses BuildKeyPoses(const Clip& clip, const Skeleton& skeleton) {
  KeyPoses result;
  // The range of key times with the most tracks that can go in key poses (first one on ties).
  std::vector<std::pair<std::pair<uint32_t, uint32_t>, size_t>> ranges;
  for (const Track& track : clip.tracks) {
    if (!InKeyPoses(track)) continue;
    const std::pair<uint32_t, uint32_t> range(track.first_key, track.num_keys);
    auto it = std::find_if(ranges.begin(), ranges.end(),
                           [&](const auto& entry) { return entry.first == range; });
    if (it == ranges.end()) {
      ranges.emplace_back(range, 1);
    } else {
      ++it->second;
    }
  }
  if (ranges.empty()) return result;
  auto best = ranges.begin();
  for (auto it = ranges.begin(); it != ranges.end(); ++it) {
    if (it->second > best->second) best = it;
  }
  const uint32_t first_key = best->first.first;
  const uint32_t num_keys = best->first.second;
  const auto covered = [&](const Track& track) {
    return InKeyPoses(track) && track.first_key == first_key && track.num_keys == num_keys;
  };
  int lowest = skeleton.num_slots(), highest = -1;
  bool cursor_set = false;
  for (size_t i = 0; i < clip.tracks.size(); ++i) {
    const Track& track = clip.tracks[i];
    if (!covered(track)) {
      result.other_tracks.push_back(static_cast<uint32_t>(i));
      continue;
    }
    if (!cursor_set) result.cursor_track = static_cast<uint32_t>(i);
    cursor_set = true;
    lowest = std::min<int>(lowest, track.slot);
    highest = std::max<int>(highest, track.slot);
  }
  result.first_key = first_key;
  result.num_keys = num_keys;
  result.first_slot = static_cast<int16_t>(lowest);
  result.num_slots = static_cast<int16_t>(highest - lowest + 1);
  const size_t width = static_cast<size_t>(result.num_slots);
  result.poses.resize(num_keys * width);
  for (uint32_t k = 0; k < num_keys; ++k) {
    std::copy_n(skeleton.rest_pose.begin() + lowest, width, result.poses.begin() + k * width);
  }
  for (const Track& track : clip.tracks) {
    if (!covered(track)) continue;
    for (uint32_t k = 0; k < num_keys; ++k) {
      const float* v = clip.values.data() + track.first_value + size_t{k} * track.width;
      Transform& pose = result.poses[k * width + static_cast<size_t>(track.slot - lowest)];
      switch (track.path) {
        case TrackPath::kTranslation:
          pose.translation = glm::vec3(v[0], v[1], v[2]);
          break;
        case TrackPath::kRotation:
          pose.rotation = glm::quat(v[3], v[0], v[1], v[2]);
          break;
        case TrackPath::kScale:
          pose.scale = glm::vec3(v[0], v[1], v[2]);
          break;
        case TrackPath::kWeights:
          break;
      }
    }
  }
  return result;
}

void PrepareClip(Clip& clip, const Skeleton& skeleton) {
  ShareKeyTimes(clip);
  clip.key_poses = BuildKeyPoses(clip, skeleton);
}

void ShareKeyTimes(Clip& clip) {
  std::vector<float> shared_times;
  // Distinct ranges so far, as (first, count) in shared_times; few per clip, so a linear scan.
  std::vector<std::pair<uint32_t, uint32_t>> ranges;
  for (Track& track : clip.tracks) {
    const float* times = clip.times.data() + track.first_key;
    uint32_t found = UINT32_MAX;
    for (const auto& [first, count] : ranges) {
      if (count == track.num_keys &&
          std::equal(times, times + count, shared_times.begin() + first)) {
        found = first;
        break;
      }
    }
    if (found == UINT32_MAX) {
      found = static_cast<uint32_t>(shared_times.size());
      ranges.emplace_back(found, track.num_keys);
      shared_times.insert(shared_times.end(), times, times + track.num_keys);
    }
    track.first_key = found;
  }
  clip.times = std::move(shared_times);
  clip.key_poses = KeyPoses{};
  std::stable_sort(clip.tracks.begin(), clip.tracks.end(),
                   [](const Track& a, const Track& b) { return a.first_key < b.first_key; });
}

}  // namespace posecast::anim
