// Procedural channels of a GraphInstance (ChannelDef; anim/README.md, "Procedural channels"):
// after the layers are composed, each channel in declaration order sets its joint's local
// rotation to base * angleAxis(angle, axis) and its translation to base + (x, y, z), blended
// from the pose by the channel's weight. The expressions read the smoothed parameters.
#include <algorithm>

#include "anim/graph/graph_instance.h"
#include "anim/slerp.h"

namespace posecast::graph {

void GraphInstance::ApplyChannels(std::span<anim::Transform> pose) {
  const GraphDef& g = *graph_;
  if (g.channels.empty()) return;
  const EvalContext ctx = Context(nullptr, nullptr);
  for (const ChannelDef& c : g.channels) {
    const float w = std::clamp(c.weight.EvaluateNumber(ctx), 0.0f, 1.0f);
    if (!(w > 0.0f)) continue;
    anim::Transform& local = pose[c.slot];
    const anim::Transform& rest = skeleton_->rest_pose[c.slot];
    if (c.has_rotation) {
      const glm::quat q = glm::angleAxis(c.angle.EvaluateNumber(ctx), c.axis);
      glm::quat target = q;
      if (c.base == ChannelBase::kRest) target = rest.rotation * q;
      if (c.base == ChannelBase::kPose) target = local.rotation * q;
      local.rotation = w >= 1.0f ? target : anim::SlerpShortWay(local.rotation, target, w);
    }
    if (c.has_translation) {
      glm::vec3 target(c.translation[0].EvaluateNumber(ctx), c.translation[1].EvaluateNumber(ctx),
                       c.translation[2].EvaluateNumber(ctx));
      if (c.base == ChannelBase::kRest) target += rest.translation;
      if (c.base == ChannelBase::kPose) target += local.translation;
      local.translation = w >= 1.0f ? target : local.translation + (target - local.translation) * w;
    }
  }
}

}  // namespace posecast::graph
