// A small synthetic rig for graph tests, so machine logic is tested on known clip durations and
// poses without any file:
//   slots: root(0) -> hips(1) -> spine(2) -> head(3); hips -> leg(4). Every slot is a joint.
//   clips (by name): each rotates `spine` about Z from 0 to `angle` linearly over its duration
//   and moves `root` along X from 0 to `distance`:
//     a: 1.0 s, 0 -> 0.4 rad     b: 2.0 s, 0 -> 0.8 rad    c: 0.5 s, 0 -> 1.2 rad
//     still: 1.0 s, constant 0.3 rad on spine and head (for mask / additive tests)
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <string_view>

#include "anim/graph/graph_instance.h"
#include "anim/graph/graph_loader.h"

namespace posecast::graph::testing {

inline void AddLinearRotationTrack(anim::Clip& clip, int slot, float duration, float from,
                                   float to) {
  anim::Track track;
  track.slot = static_cast<int16_t>(slot);
  track.path = anim::TrackPath::kRotation;
  track.interpolation = anim::Interpolation::kLinear;
  track.width = 4;
  track.first_key = static_cast<uint32_t>(clip.times.size());
  track.first_value = static_cast<uint32_t>(clip.values.size());
  track.num_keys = 2;
  for (int k = 0; k < 2; ++k) {
    const float angle = k == 0 ? from : to;
    clip.times.push_back(k == 0 ? 0.0f : duration);
    const glm::quat q = glm::angleAxis(angle, glm::vec3(0, 0, 1));
    clip.values.insert(clip.values.end(), {q.x, q.y, q.z, q.w});
  }
  clip.tracks.push_back(track);
}

inline void AddLinearTranslationTrack(anim::Clip& clip, int slot, float duration, float to) {
  anim::Track track;
  track.slot = static_cast<int16_t>(slot);
  track.path = anim::TrackPath::kTranslation;
  track.interpolation = anim::Interpolation::kLinear;
  track.width = 3;
  track.first_key = static_cast<uint32_t>(clip.times.size());
  track.first_value = static_cast<uint32_t>(clip.values.size());
  track.num_keys = 2;
  clip.times.insert(clip.times.end(), {0.0f, duration});
  clip.values.insert(clip.values.end(), {0.0f, 0.0f, 0.0f, to, 0.0f, 0.0f});
  clip.tracks.push_back(track);
}

inline anim::Clip MakeClip(std::string name, float duration, float angle, float distance) {
  anim::Clip clip;
  clip.name = std::move(name);
  clip.start_time = 0.0f;
  clip.end_time = duration;
  AddLinearRotationTrack(clip, 2, duration, 0.0f, angle);
  AddLinearTranslationTrack(clip, 0, duration, distance);
  return clip;
}

inline std::shared_ptr<const Rig> MakeTestRig() {
  auto rig = std::make_shared<Rig>();
  anim::Skeleton& s = rig->skeleton;
  s.parents = {anim::kNoParent, 0, 1, 2, 1};
  s.names = {"root", "hips", "spine", "head", "leg"};
  s.source_nodes = {-1, -1, -1, -1, -1};
  s.rest_pose.resize(5);
  for (int i = 1; i < 5; ++i) s.rest_pose[i].translation = glm::vec3(0.0f, 1.0f, 0.0f);
  s.joint_slots = {0, 1, 2, 3, 4};
  s.inverse_binds.assign(5, glm::mat4(1.0f));
  rig->clips.push_back(MakeClip("a", 1.0f, 0.4f, 1.0f));
  rig->clips.push_back(MakeClip("b", 2.0f, 0.8f, 2.0f));
  rig->clips.push_back(MakeClip("c", 0.5f, 1.2f, 3.0f));
  anim::Clip still;
  still.name = "still";
  still.end_time = 1.0f;
  AddLinearRotationTrack(still, 2, 1.0f, 0.3f, 0.3f);
  AddLinearRotationTrack(still, 3, 1.0f, 0.3f, 0.3f);
  rig->clips.push_back(std::move(still));
  return rig;
}

#if defined(ADD_FAILURE)  // the GoogleTest helpers below (the fuzzer uses only the rig)
// Loads `text` against the test rig; fails the test (and returns null) on any problem.
inline std::shared_ptr<const GraphDef> LoadTestGraph(std::string_view text) {
  LoadResult result = LoadGraph(text, "test.graph.toml", MakeTestRig());
  for (const std::string& p : result.problems) ADD_FAILURE() << p;
  return result.graph;
}
#endif

inline float StateWeight(const GraphInstance& instance, int layer, std::string_view name) {
  float w = 0.0f;
  for (const ReportedState& s : instance.layer_report(layer).states) {
    if (*s.name == name) w += s.weight;
  }
  return w;
}

inline bool Started(const GraphInstance& instance, std::string_view name) {
  for (const std::string* s : instance.started()) {
    if (*s == name) return true;
  }
  return false;
}

inline bool Finished(const GraphInstance& instance, std::string_view name) {
  for (const std::string* s : instance.finished()) {
    if (*s == name) return true;
  }
  return false;
}

// Angle about Z of the spine's local rotation in the instance's final local pose.
inline float SpineAngle(const GraphInstance& instance, int slot = 2) {
  const glm::quat q = instance.local_pose()[slot].rotation;
  return 2.0f * std::atan2(q.z, q.w);
}

}  // namespace posecast::graph::testing
