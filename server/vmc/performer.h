// VMC out: posecast as a Performer. One tick's pose of an entity becomes the VMC messages an
// avatar app (a Marionette) expects, in this order, split into complete bundles of at most
// kMaxDatagramBytes: /VMC/Ext/OK 1, /VMC/Ext/T (seconds), /VMC/Ext/Root/Pos, /VMC/Ext/Bone/Pos
// for every mapped bone (normalised local rotations, humanoid_rig.h), /VMC/Ext/Blend/Val for
// every morph weight, /VMC/Ext/Blend/Apply last. Unity's frame on the wire (unity_frame.h).
// No sockets: the datagrams go to a callback (vmc_link.h sends them).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "anim/transform.h"
#include "server/vmc/humanoid_rig.h"
#include "server/vmc/osc_codec.h"

namespace posecast::vmc {

// What the tick hands over: a copy of the entity's pose (sized once, so copying never
// allocates) and when it was made.
struct PerformerFrame {
  int64_t tick = -1;
  int64_t tick_start_ns = 0;           // the tick's start (latency measurements)
  int64_t input_ns = 0;                // receive time of the newest VMC input applied so far, or 0
  double seconds = 0.0;                // /VMC/Ext/T: the tick's time since the daemon started
  std::vector<anim::Transform> local;  // one per skeleton slot
  std::vector<float> morphs;
  glm::vec3 placement_position{0.0f};
  glm::quat placement_rotation{1.0f, 0.0f, 0.0f, 0.0f};
};

class Performer {
 public:
  // `blend_names[i]` is the /VMC/Ext/Blend/Val name of morph weight i.
  Performer(const HumanoidRig& rig, std::vector<std::string> blend_names,
            size_t max_datagram = kMaxDatagramBytes);
  PerformerFrame MakeFrame() const;  // sized for the rig
  // Encodes one frame; every datagram goes to `emit`. Returns the bytes of the tick.
  size_t Encode(const PerformerFrame& frame, const BundleWriter::Emit& emit);
  int last_datagrams() const { return last_datagrams_; }

 private:
  const HumanoidRig* rig_;
  std::vector<std::string> blend_names_;
  size_t max_datagram_;
  HumanoidRig::Scratch scratch_;
  NormalizedPose pose_;
  int last_datagrams_ = 0;
};

}  // namespace posecast::vmc
