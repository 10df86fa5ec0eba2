// IK nodes of a graph file ([[ik]]; syntax and semantics in anim/README.md, "IK nodes").
#include <algorithm>
#include <cmath>

#include "anim/chain_ik_job.h"
#include "anim/graph/loader_internal.h"

namespace posecast::graph::internal {
namespace {

// Up to 3 finite numbers as an array ([x, y, z]); n = 3.
std::optional<glm::vec3> ReadVec3(const toml::node& node) {
  const toml::array* a = node.as_array();
  if (a == nullptr || a->size() != 3) return std::nullopt;
  glm::vec3 v;
  for (size_t k = 0; k < 3; ++k) {
    std::optional<double> x = NodeNumber(*a->get(k));
    if (!x || !std::isfinite(*x) || std::fabs(*x) > 1e6) return std::nullopt;
    v[static_cast<int>(k)] = static_cast<float>(*x);
  }
  return v;
}

}  // namespace

bool Loader::IsAncestor(int ancestor, int slot) const {
  for (int s = slot; s >= 0; s = rig_->skeleton.parents[s]) {
    if (s == ancestor) return true;
  }
  return false;
}

// A point: [x, y, z] (a constant), or a table { slot, param, joint, offset, plane }.
bool Loader::ReadPointSource(const toml::node& n, const std::string& where, bool allow_slot,
                             IkPointSource& out, std::string* slot) {
  if (n.as_array() != nullptr) {
    std::optional<glm::vec3> v = ReadVec3(n);
    if (!v) {
      problems_.Add(where, "must be [x, y, z] (finite, |v| <= 1e6) or a table");
      return false;
    }
    out.kind = IkPointSource::Kind::kConstant;
    out.offset = *v;
    return true;
  }
  const toml::table* t = n.as_table();
  if (t == nullptr) {
    problems_.Add(where, allow_slot
                             ? "must be a table { slot, param, joint, offset, plane } or "
                               "[x, y, z]"
                             : "must be a table { param, joint, offset, plane } or [x, y, z]");
    return false;
  }
  if (allow_slot) {
    CheckKeys(*t, {"slot", "param", "joint", "offset", "plane"}, where, problems_);
  } else {
    CheckKeys(*t, {"param", "joint", "offset", "plane"}, where, problems_);
  }
  bool ok = true;
  if (allow_slot) {
    if (auto s = ReadString(*t, "slot", where, problems_, false)) {
      if (s->empty()) {
        problems_.Add(Join(where, "slot"), "must not be empty");
        ok = false;
      }
      *slot = *s;
    }
  }
  const auto param = ReadString(*t, "param", where, problems_, false);
  const auto joint = ReadString(*t, "joint", where, problems_, false);
  if (const toml::node* offset = t->get("offset")) {
    if (std::optional<glm::vec3> v = ReadVec3(*offset)) {
      out.offset = *v;
    } else {
      problems_.Add(Join(where, "offset"), "must be [x, y, z] (finite, |v| <= 1e6)");
      ok = false;
    }
  }
  if (param && joint) {
    problems_.Add(where, "give param or joint, not both");
    return false;
  }
  const toml::node* plane = t->get("plane");
  if (param) {
    const int index = def_->FindParam(*param);
    if (index < 0) {
      problems_.Add(Join(where, "param"), "unknown parameter '" + *param + "'");
      return false;
    }
    param_used_[index] = true;
    const ValueType type = def_->params[index].signature.type;
    if (type != ValueType::kVec3 && type != ValueType::kVec2) {
      problems_.Add(Join(where, "param"), "'" + *param + "' is " + std::string(ToString(type)) +
                                              ", a target needs a vec3 or vec2 parameter");
      return false;
    }
    out.kind = IkPointSource::Kind::kParam;
    out.param = index;
    if (plane != nullptr) {
      const auto* p = plane->as_string();
      static const char* kPlanes[] = {"xy", "xz", "yz", "yx", "zx", "zy"};
      int found = -1;
      for (int k = 0; p != nullptr && k < 6; ++k) {
        if (p->get() == kPlanes[k]) found = k;
      }
      if (type != ValueType::kVec2) {
        problems_.Add(Join(where, "plane"), "only for a vec2 parameter");
        ok = false;
      } else if (found < 0) {
        problems_.Add(Join(where, "plane"), "must be two of x, y, z, e.g. \"xy\" or \"xz\"");
        ok = false;
      } else {
        out.axis_u = kPlanes[found][0] - 'x';
        out.axis_v = kPlanes[found][1] - 'x';
      }
    }
  } else if (plane != nullptr) {
    problems_.Add(Join(where, "plane"), "only for a vec2 parameter");
    ok = false;
  }
  if (joint) {
    out.joint = FindJoint(*joint);
    if (out.joint < 0) {
      problems_.Add(Join(where, "joint"), "unknown joint '" + *joint + "'");
      return false;
    }
    out.kind = IkPointSource::Kind::kJoint;
  }
  if (!param && !joint && t->get("offset") != nullptr) out.kind = IkPointSource::Kind::kConstant;
  return ok;
}

void Loader::ReadIk(const toml::table& root) {
  const toml::node* node = root.get("ik");
  if (node == nullptr) return;
  const toml::array* nodes = node->as_array();
  if (nodes == nullptr) {
    problems_.Add("ik", "must be an array of tables ([[ik]])");
    return;
  }
  for (size_t i = 0; i < nodes->size(); ++i) {
    const std::string where = Index("ik", i);
    const toml::table* t = nodes->get(i)->as_table();
    if (t == nullptr) {
      problems_.Add(where, "must be a table");
      continue;
    }
    IkNodeDef ik;
    ReadIkNode(*t, where, ik);
    if (ik.kind == IkKind::kChain) {
      ik.warm_offset = def_->ik_warm_quats;
      def_->ik_warm_quats += static_cast<int>(ik.joints.size()) - 1;
      def_->ik_max_chain = std::max(def_->ik_max_chain, static_cast<int>(ik.joints.size()));
    }
    def_->ik.push_back(std::move(ik));
  }
}

void Loader::ReadIkNode(const toml::table& t, const std::string& where, IkNodeDef& ik) {
  const auto kind = ReadString(t, "kind", where, problems_, true);
  if (!kind) return;
  if (*kind == "two_bone") {
    ik.kind = IkKind::kTwoBone;
    CheckKeys(t, {"name", "kind", "target", "weight", "start", "mid", "end", "pole", "soften"},
              where, problems_);
  } else if (*kind == "aim") {
    ik.kind = IkKind::kAim;
    CheckKeys(t, {"name", "kind", "target", "weight", "joint", "forward", "max_angle_degrees"},
              where, problems_);
  } else if (*kind == "chain") {
    ik.kind = IkKind::kChain;
    CheckKeys(t,
              {"name", "kind", "target", "weight", "start", "end", "max_iterations", "tolerance",
               "damping", "warm_start"},
              where, problems_);
  } else {
    problems_.Add(Join(where, "kind"), "unknown kind '" + *kind + "' (two_bone, aim, chain)");
    return;
  }
  if (auto name = ReadString(t, "name", where, problems_, true)) {
    ik.name = *name;
    for (const IkNodeDef& other : def_->ik) {
      if (other.name == ik.name) {
        problems_.Add(Join(where, "name"), "duplicate IK node name '" + ik.name + "'");
      }
    }
  }
  // Joints.
  auto joint = [&](std::string_view key) {
    auto name = ReadString(t, key, where, problems_, true);
    if (!name) return -1;
    const int slot = FindJoint(*name);
    if (slot < 0) problems_.Add(Join(where, key), "unknown joint '" + *name + "'");
    return slot;
  };
  if (ik.kind == IkKind::kTwoBone) {
    const int start = joint("start"), mid = joint("mid"), end = joint("end");
    if (start >= 0 && mid >= 0 && mid != start && !IsAncestor(start, mid)) {
      problems_.Add(Join(where, "mid"), "must be below start in the hierarchy");
    } else if (start >= 0 && mid == start) {
      problems_.Add(Join(where, "mid"), "must be below start in the hierarchy");
    }
    if (mid >= 0 && end >= 0 && (end == mid || !IsAncestor(mid, end))) {
      problems_.Add(Join(where, "end"), "must be below mid in the hierarchy");
    }
    ik.joints = {static_cast<int16_t>(start), static_cast<int16_t>(mid), static_cast<int16_t>(end)};
    if (auto soften = ReadNumber(t, "soften", where, problems_, false, 0.0, 1.0)) {
      if (!(*soften > 0.0))
        problems_.Add(Join(where, "soften"), "must be in (0, 1]");
      else
        ik.soften = static_cast<float>(*soften);
    }
    if (const toml::node* pole = t.get("pole")) {
      ReadPointSource(*pole, Join(where, "pole"), false, ik.pole, nullptr);
    }
  } else if (ik.kind == IkKind::kAim) {
    ik.joints = {static_cast<int16_t>(joint("joint"))};
    if (const toml::node* forward = t.get("forward")) {
      std::optional<glm::vec3> v = ReadVec3(*forward);
      if (!v || !(glm::length(*v) > 1e-6f)) {
        problems_.Add(Join(where, "forward"), "must be a non-zero [x, y, z]");
      } else {
        ik.forward = *v;
      }
    }
    if (auto angle = ReadNumber(t, "max_angle_degrees", where, problems_, false, 0.0, 180.0)) {
      ik.max_angle =
          std::min(static_cast<float>(*angle * (3.14159265358979323846 / 180.0)), glm::pi<float>());
    }
  } else {
    const int start = joint("start"), end = joint("end");
    if (start >= 0 && end >= 0) {
      if (end == start || !IsAncestor(start, end)) {
        problems_.Add(Join(where, "end"), "must be below start in the hierarchy");
      } else {
        for (int s = end; s != start; s = rig_->skeleton.parents[s]) {
          ik.joints.insert(ik.joints.begin(), static_cast<int16_t>(s));
        }
        ik.joints.insert(ik.joints.begin(), static_cast<int16_t>(start));
        if (ik.joints.size() > static_cast<size_t>(anim::kMaxChainIkJoints) + 1) {
          problems_.Add(where, "chain of " + std::to_string(ik.joints.size() - 1) +
                                   " rotating joints; at most " +
                                   std::to_string(anim::kMaxChainIkJoints));
          ik.joints.clear();
        }
      }
    }
    if (auto n = ReadNumber(t, "max_iterations", where, problems_, false, 1, 256)) {
      ik.max_iterations = static_cast<int>(*n);
      if (*n != ik.max_iterations) problems_.Add(Join(where, "max_iterations"), "must be whole");
    }
    if (auto tol = ReadNumber(t, "tolerance", where, problems_, false, 1e-7, 0.1)) {
      ik.tolerance = static_cast<float>(*tol);
    }
    if (auto d = ReadNumber(t, "damping", where, problems_, false, 1e-4, 10.0)) {
      ik.damping = static_cast<float>(*d);
    }
    if (const toml::node* warm = t.get("warm_start")) {
      if (const auto* b = warm->as_boolean())
        ik.warm_start = b->get();
      else
        problems_.Add(Join(where, "warm_start"), "must be true or false");
    }
  }
  // Target: an input slot and/or a declared source.
  if (const toml::node* target = t.get("target")) {
    std::string slot;
    if (ReadPointSource(*target, Join(where, "target"), true, ik.target, &slot)) {
      if (slot.empty() && ik.target.kind == IkPointSource::Kind::kNone) {
        problems_.Add(Join(where, "target"), "give a slot, param, joint or offset");
      }
    }
    if (!slot.empty()) {
      auto& slots = def_->target_slots;
      auto it = std::find(slots.begin(), slots.end(), slot);
      ik.slot = static_cast<int>(it - slots.begin());
      if (it == slots.end()) slots.push_back(slot);
    }
  } else {
    problems_.Add(Join(where, "target"),
                  "missing (a table { slot, param, joint, offset } or [x, y, z])");
  }
  // Weight: a number in [0, 1] or a float expression (as for layers).
  ik.weight.SetConstant(1.0f);
  if (const toml::node* weight = t.get("weight")) {
    if (auto x = NodeNumber(*weight)) {
      if (!(*x >= 0.0 && *x <= 1.0))
        problems_.Add(Join(where, "weight"), "must be in [0, 1]");
      else
        ik.weight.SetConstant(static_cast<float>(*x));
    } else if (const auto* s = weight->as_string()) {
      if (CompileExpression(s->get(), Join(where, "weight"), ik.weight) &&
          ik.weight.type() != ValueType::kFloat && ik.weight.type() != ValueType::kInt) {
        problems_.Add(Join(where, "weight"),
                      "must be a float expression, got " + std::string(ToString(ik.weight.type())));
      }
    } else {
      problems_.Add(Join(where, "weight"), "must be a number in [0, 1] or an expression");
    }
  }
  // The subtree below the first rotated joint: its model matrices change with the node.
  if (!ik.joints.empty() && ik.joints[0] >= 0) {
    const auto& parents = rig_->skeleton.parents;
    std::vector<bool> below(parents.size(), false);
    const int root = ik.joints[0];
    below[root] = true;
    ik.update_slots.push_back(static_cast<int16_t>(root));
    for (size_t s = root + 1; s < parents.size(); ++s) {
      if (parents[s] >= 0 && below[parents[s]]) {
        below[s] = true;
        ik.update_slots.push_back(static_cast<int16_t>(s));
      }
    }
  }
}

}  // namespace posecast::graph::internal
