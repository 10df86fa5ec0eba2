// IK post-processing of a GraphInstance: target input slots and the [[ik]] nodes (two-bone,
// aim, chain), run in declaration order on the final local pose after blending and joint
// overrides. Each node reads the model matrices as left by the nodes before it, multiplies its
// corrections onto local rotations and redoes FK for its subtree only. Semantics:
// anim/README.md, "IK nodes".
#include <algorithm>
#include <cmath>

#include "anim/affine.h"
#include "anim/aim_ik_job.h"
#include "anim/chain_ik_job.h"
#include "anim/graph/graph_instance.h"
#include "anim/two_bone_ik_job.h"

namespace posecast::graph {
namespace {

// Coordinates beyond this (metres) are clamped: far past any scene, and they keep every square
// in the solvers finite.
constexpr float kMaxTargetCoordinate = 1e5f;

}  // namespace

void GraphInstance::InitIk() {
  const GraphDef& g = *graph_;
  target_slots_.assign(g.target_slots.size(), TargetSlot{});
  ik_warm_.assign(static_cast<size_t>(g.ik_warm_quats), glm::quat(1.0f, 0.0f, 0.0f, 0.0f));
  ik_reports_.assign(g.ik.size(), IkReport{});
  ik_joints_.resize(static_cast<size_t>(g.ik_max_chain));
  ik_corrections_.resize(static_cast<size_t>(std::max(0, g.ik_max_chain - 1)));
}

int GraphInstance::FindTarget(std::string_view name) const {
  const auto& slots = graph_->target_slots;
  for (size_t i = 0; i < slots.size(); ++i) {
    if (slots[i] == name) return static_cast<int>(i);
  }
  return -1;
}

SetStatus GraphInstance::SetTarget(int slot, const glm::vec3& model_target, float weight) {
  if (slot < 0 || slot >= num_targets()) return SetStatus::kUnknown;
  for (int c = 0; c < 3; ++c) {
    if (!std::isfinite(model_target[c])) return SetStatus::kWrongType;
  }
  SetStatus status = SetStatus::kOk;
  TargetSlot& t = target_slots_[slot];
  for (int c = 0; c < 3; ++c) {
    t.target[c] = std::clamp(model_target[c], -kMaxTargetCoordinate, kMaxTargetCoordinate);
    if (t.target[c] != model_target[c]) status = SetStatus::kClamped;
  }
  if (!std::isfinite(weight)) {
    weight = 0.0f;
    status = SetStatus::kClamped;
  } else if (weight < 0.0f || weight > 1.0f) {
    weight = std::clamp(weight, 0.0f, 1.0f);
    status = SetStatus::kClamped;
  }
  t.weight = weight;
  t.set = 1;
  return status;
}

void GraphInstance::ClearTarget(int slot) {
  if (slot < 0 || slot >= num_targets()) return;
  target_slots_[slot] = TargetSlot{};
}

bool GraphInstance::ResolvePoint(const IkPointSource& source, glm::vec3* out) const {
  switch (source.kind) {
    case IkPointSource::Kind::kNone:
      return false;
    case IkPointSource::Kind::kConstant:
      *out = source.offset;
      return true;
    case IkPointSource::Kind::kParam: {
      const Value& v = values_[source.param];
      glm::vec3 p(v.x, v.y, v.z);
      if (graph_->params[source.param].signature.type == ValueType::kVec2) {
        p = glm::vec3(0.0f);
        p[source.axis_u] = v.x;
        p[source.axis_v] = v.y;
      }
      *out = p + source.offset;
      return true;
    }
    case IkPointSource::Kind::kJoint:
      *out = glm::vec3(models_[source.joint] * glm::vec4(source.offset, 1.0f));
      return true;
  }
  return false;
}

void GraphInstance::ApplyIk(std::span<anim::Transform> pose) {
  const GraphDef& g = *graph_;
  if (g.ik.empty()) return;
  const EvalContext ctx = Context(nullptr, nullptr);
  const glm::quat identity(1.0f, 0.0f, 0.0f, 0.0f);
  for (size_t i = 0; i < g.ik.size(); ++i) {
    const IkNodeDef& node = g.ik[i];
    IkReport& report = ik_reports_[i];
    report = IkReport{};
    float weight = std::clamp(node.weight.EvaluateNumber(ctx), 0.0f, 1.0f);
    glm::vec3 target(0.0f);
    bool has_target = false;
    if (node.slot >= 0 && target_slots_[node.slot].set != 0) {
      target = target_slots_[node.slot].target;
      weight *= target_slots_[node.slot].weight;
      has_target = true;
    } else {
      has_target = ResolvePoint(node.target, &target);
    }
    if (!has_target || !(weight > 0.0f)) {
      // An idle chain forgets its warm start, so switching it back on does not depend on how
      // long ago it last ran.
      if (node.kind == IkKind::kChain) {
        std::fill_n(ik_warm_.begin() + node.warm_offset, node.joints.size() - 1, identity);
      }
      continue;
    }
    report.active = true;
    report.weight = weight;
    report.target = target;
    switch (node.kind) {
      case IkKind::kTwoBone: {
        const int a = node.joints[0], b = node.joints[1], c = node.joints[2];
        glm::vec3 pole(models_[b][3]);
        ResolvePoint(node.pole, &pole);
        glm::quat ca, cb;
        anim::TwoBoneIkJob job;
        job.start_joint = &models_[a];
        job.mid_joint = &models_[b];
        job.end_joint = &models_[c];
        job.target = target;
        job.pole = pole;
        job.soften = node.soften;
        job.weight = weight;
        job.start_correction = &ca;
        job.mid_correction = &cb;
        job.reached = &report.reached;
        if (!job.Run()) break;
        pose[a].rotation = glm::normalize(pose[a].rotation * ca);
        pose[b].rotation = glm::normalize(pose[b].rotation * cb);
        break;
      }
      case IkKind::kAim: {
        const int j = node.joints[0];
        glm::quat c;
        anim::AimIkJob job;
        job.joint = &models_[j];
        job.forward = node.forward;
        job.target = target;
        job.max_angle = node.max_angle;
        job.weight = weight;
        job.correction = &c;
        job.aligned = &report.reached;
        if (!job.Run()) break;
        pose[j].rotation = glm::normalize(pose[j].rotation * c);
        break;
      }
      case IkKind::kChain: {
        const size_t count = node.joints.size();
        for (size_t k = 0; k < count; ++k) ik_joints_[k] = models_[node.joints[k]];
        const std::span<glm::quat> warm(ik_warm_.data() + node.warm_offset, count - 1);
        const std::span<glm::quat> corrections(ik_corrections_.data(), count - 1);
        anim::ChainIkResult result;
        anim::ChainIkJob job;
        job.joints = std::span<const glm::mat4>(ik_joints_.data(), count);
        job.target = target;
        if (node.warm_start) {
          job.warm_start = warm;
          job.solution = warm;
        }
        job.max_iterations = node.max_iterations;
        job.tolerance = node.tolerance;
        job.damping = node.damping;
        job.weight = weight;
        job.corrections = corrections;
        job.result = &result;
        if (!job.Run()) break;
        report.reached = result.reached;
        report.iterations = result.iterations;
        for (size_t k = 0; k + 1 < count; ++k) {
          anim::Transform& t = pose[node.joints[k]];
          t.rotation = glm::normalize(t.rotation * corrections[k]);
        }
        break;
      }
    }
    // FK again below the node's first joint, exactly as LocalToModelJob does it.
    const glm::mat4 root(1.0f);
    for (const int16_t s : node.update_slots) {
      const int parent = skeleton_->parents[s];
      models_[s] = anim::MultiplyByTrs(parent == anim::kNoParent ? root : models_[parent], pose[s]);
    }
  }
}

}  // namespace posecast::graph
