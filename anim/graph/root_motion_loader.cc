// [root_motion]: where an instance's root motion comes from (anim/README.md, "Root motion").
#include <cmath>

#include "anim/graph/loader_internal.h"

namespace posecast::graph::internal {

void Loader::ReadRootMotion(const toml::table& root) {
  const toml::node* node = root.get("root_motion");
  if (node == nullptr) return;
  const toml::table* t = node->as_table();
  const std::string where = "root_motion";
  if (t == nullptr) {
    problems_.Add(where, "must be a table");
    return;
  }
  CheckKeys(*t, {"from", "joint"}, where, problems_);
  const auto from = ReadString(*t, "from", where, problems_, true);
  const auto joint = ReadString(*t, "joint", where, problems_, false);
  if (!from) return;
  RootMotionDef& rm = def_->root_motion;
  if (*from == "speed") {
    if (joint) problems_.Add(Join(where, "joint"), "only with from = \"joint\"");
    rm.source = RootMotionDef::Source::kSpeed;
    for (ClipDef& clip : def_->clips) {
      clip.root_cycle.translation = glm::vec3(0.0f, 0.0f, clip.root_speed * clip.duration);
    }
    return;
  }
  if (*from != "joint") {
    problems_.Add(Join(where, "from"), "must be \"joint\" or \"speed\", got '" + *from + "'");
    return;
  }
  if (!joint) {
    problems_.Add(Join(where, "joint"), "missing (the joint whose motion is extracted)");
    return;
  }
  const int slot = FindJoint(*joint);
  if (slot < 0) {
    problems_.Add(Join(where, "joint"), "unknown joint '" + *joint + "'");
    return;
  }
  rm.source = RootMotionDef::Source::kJoint;
  rm.slot = slot;
  for (ClipDef& clip : def_->clips) {
    if (clip.rig_clip < 0) continue;
    if (clip.root_speed != 0.0f) {
      problems_.Add(Join(Join("clips", clip.name), "root_speed"),
                    "only with [root_motion] from = \"speed\"");
    }
    const anim::Clip& c = rig_->clips[clip.rig_clip];
    clip.root_translation_track = anim::FindTrack(c, slot, anim::TrackPath::kTranslation);
    clip.root_rotation_track = anim::FindTrack(c, slot, anim::TrackPath::kRotation);
    anim::RootMotionJob job;
    job.clip = &c;
    job.slot = slot;
    job.translation_track = clip.root_translation_track;
    job.rotation_track = clip.root_rotation_track;
    job.rest = rig_->skeleton.rest_pose[slot];
    job.from_cycles = 0.0;
    job.to_cycles = 1.0;
    job.output = &clip.root_cycle;
    if (!job.Run()) problems_.Add(Join("clips", clip.name), "root motion cannot be extracted");
  }
}

}  // namespace posecast::graph::internal
