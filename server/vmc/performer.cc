#include "server/vmc/performer.h"

#include "server/vmc/unity_frame.h"

namespace posecast::vmc {

Performer::Performer(const HumanoidRig& rig, std::vector<std::string> blend_names,
                     size_t max_datagram)
    : rig_(&rig), blend_names_(std::move(blend_names)), max_datagram_(max_datagram) {
  scratch_.Resize(rig.num_slots());
}

PerformerFrame Performer::MakeFrame() const {
  PerformerFrame f;
  f.local.assign(rig_->tpose().begin(), rig_->tpose().end());
  f.morphs.assign(blend_names_.size(), 0.0f);
  return f;
}

size_t Performer::Encode(const PerformerFrame& frame, const BundleWriter::Emit& emit) {
  if (frame.local.size() != static_cast<size_t>(rig_->num_slots())) return 0;
  rig_->Normalize(frame.local, frame.placement_position, frame.placement_rotation, scratch_,
                  &pose_);
  BundleWriter writer(max_datagram_, emit);
  writer.Ok(1);
  writer.Time(static_cast<float>(frame.seconds));
  writer.RootPos(GltfToUnity(pose_.root.position), GltfToUnity(pose_.root.rotation));
  for (int b = 0; b < kHumanBoneCount; ++b) {
    if (!pose_.present[static_cast<size_t>(b)]) continue;
    const BonePose& bone = pose_.bones[static_cast<size_t>(b)];
    writer.BonePos(HumanBoneName(b), GltfToUnity(bone.position), GltfToUnity(bone.rotation));
  }
  const size_t morphs = std::min(frame.morphs.size(), blend_names_.size());
  for (size_t i = 0; i < morphs; ++i) writer.BlendVal(blend_names_[i], frame.morphs[i]);
  writer.BlendApply();
  const size_t bytes = writer.Finish();
  last_datagrams_ = writer.datagrams();
  return bytes;
}

}  // namespace posecast::vmc
