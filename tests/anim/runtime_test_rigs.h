// Hand-built skeletons and clips for the runtime job tests (no importer involved).
#pragma once

#include <algorithm>
#include <cmath>
#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>
#include <initializer_list>
#include <string>
#include <vector>

#include "anim/clip.h"
#include "anim/skeleton.h"

namespace posecast::anim::testing {

inline glm::quat AxisAngle(float radians, const glm::vec3& axis) {
  return glm::angleAxis(radians, glm::normalize(axis));
}

// A chain of `count` slots, each the child of the previous one and translated by `offset`.
// Every slot is a joint (palette order = slot order), inverse binds identity.
inline Skeleton MakeChain(int count, const glm::vec3& offset = {1.0f, 0.0f, 0.0f}) {
  Skeleton s;
  for (int i = 0; i < count; ++i) {
    s.parents.push_back(static_cast<int16_t>(i - 1));
    s.names.push_back("joint" + std::to_string(i));
    s.source_nodes.push_back(i);
    Transform rest;
    rest.translation = i == 0 ? glm::vec3(0.0f) : offset;
    s.rest_pose.push_back(rest);
    s.joint_slots.push_back(static_cast<int16_t>(i));
    s.inverse_binds.push_back(glm::mat4(1.0f));
  }
  return s;
}

// A rig of `count` slots shaped like a character: a spine with branches, every slot a joint,
// listed in the palette in reverse slot order (as glTF skins may list them), with non-trivial
// rest poses and inverse binds equal to the inverse rest world matrices.
inline Skeleton MakeBranchingRig(int count) {
  Skeleton s;
  std::vector<glm::mat4> world;
  for (int i = 0; i < count; ++i) {
    // Slots 0..4 form a spine; later slots hang off the spine in turn, chains of three.
    const int parent = i == 0 ? -1 : i < 5 ? i - 1 : (i - 5) % 3 == 0 ? (i - 5) / 3 % 5 : i - 1;
    s.parents.push_back(static_cast<int16_t>(parent));
    s.names.push_back("slot" + std::to_string(i));
    s.source_nodes.push_back(i);
    Transform rest;
    rest.translation =
        glm::vec3(0.1f * static_cast<float>(i % 3), 0.2f, 0.05f * (i % 2 ? 1.f : -1.f));
    rest.rotation = AxisAngle(0.1f * static_cast<float>(i), glm::vec3(1.0f, 0.5f, 0.25f));
    rest.scale = glm::vec3(1.0f + 0.01f * static_cast<float>(i % 4));
    s.rest_pose.push_back(rest);
    const glm::mat4 local = ToMatrix(rest);
    world.push_back(parent < 0 ? local : world[static_cast<size_t>(parent)] * local);
  }
  for (int j = count - 1; j >= 0; --j) {
    s.joint_slots.push_back(static_cast<int16_t>(j));
    s.inverse_binds.push_back(glm::inverse(world[static_cast<size_t>(j)]));
  }
  return s;
}

// Adds a track to `clip` with the given key times and flat values (width floats per element,
// three elements per key for CUBICSPLINE) and widens the clip's time range to cover it.
inline void AddTrack(Clip& clip, int slot, TrackPath path, Interpolation interpolation,
                     const std::vector<float>& times, const std::vector<float>& values) {
  Track track;
  track.slot = static_cast<int16_t>(slot);
  track.path = path;
  track.interpolation = interpolation;
  const size_t elements = times.size() * (interpolation == Interpolation::kCubicSpline ? 3 : 1);
  track.width = static_cast<uint16_t>(path == TrackPath::kRotation  ? 4
                                      : path == TrackPath::kWeights ? values.size() / elements
                                                                    : 3);
  track.first_key = static_cast<uint32_t>(clip.times.size());
  track.num_keys = static_cast<uint32_t>(times.size());
  track.first_value = static_cast<uint32_t>(clip.values.size());
  if (clip.tracks.empty()) {
    clip.start_time = times.front();
    clip.end_time = times.back();
  }
  clip.start_time = std::min(clip.start_time, times.front());
  clip.end_time = std::max(clip.end_time, times.back());
  clip.times.insert(clip.times.end(), times.begin(), times.end());
  clip.values.insert(clip.values.end(), values.begin(), values.end());
  clip.tracks.push_back(track);
}

// Rotation values x,y,z,w of a quaternion, for AddTrack.
inline void AppendQuat(std::vector<float>& values, const glm::quat& q) {
  values.insert(values.end(), {q.x, q.y, q.z, q.w});
}

// A looping-style clip for `skeleton`: every slot gets LINEAR translation and rotation tracks
// with `keys` keys over `duration` seconds (phase-shifted sines, so instances differ).
inline Clip MakeWaveClip(const Skeleton& skeleton, int keys, float duration, float phase) {
  Clip clip;
  clip.name = "wave";
  std::vector<float> times;
  for (int k = 0; k < keys; ++k) {
    times.push_back(duration * static_cast<float>(k) / static_cast<float>(keys - 1));
  }
  for (int slot = 0; slot < skeleton.num_slots(); ++slot) {
    std::vector<float> translations;
    std::vector<float> rotations;
    for (int k = 0; k < keys; ++k) {
      const float a = phase + 6.2831853f * static_cast<float>(k) / static_cast<float>(keys - 1) +
                      0.3f * static_cast<float>(slot);
      const glm::vec3 t = skeleton.rest_pose[static_cast<size_t>(slot)].translation +
                          0.05f * glm::vec3(std::sin(a), std::cos(a), 0.0f);
      translations.insert(translations.end(), {t.x, t.y, t.z});
      AppendQuat(rotations, AxisAngle(0.6f * std::sin(a), glm::vec3(0.3f, 1.0f, 0.2f)));
    }
    AddTrack(clip, slot, TrackPath::kTranslation, Interpolation::kLinear, times, translations);
    AddTrack(clip, slot, TrackPath::kRotation, Interpolation::kLinear, times, rotations);
  }
  return clip;
}

}  // namespace posecast::anim::testing
