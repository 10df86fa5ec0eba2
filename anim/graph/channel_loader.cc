// Procedural channels of a graph file ([[channels]]; see loader_internal.h and anim/README.md).
#include <cmath>

#include "anim/graph/loader_internal.h"

namespace posecast::graph::internal {

// A number, or a string holding a float (or int) expression.
bool Loader::ReadFloatOrExpression(const toml::node& node, const std::string& where,
                                   Expression& out) {
  if (auto x = NodeNumber(node)) {
    if (!std::isfinite(*x) || std::fabs(*x) > 1e9) {
      problems_.Add(where, "must be a finite number");
      return false;
    }
    out.SetConstant(static_cast<float>(*x));
    return true;
  }
  if (const auto* s = node.as_string()) {
    if (!CompileExpression(s->get(), where, out)) return false;
    if (out.type() != ValueType::kFloat && out.type() != ValueType::kInt) {
      problems_.Add(where, "must be a float expression, got " + std::string(ToString(out.type())));
      return false;
    }
    return true;
  }
  problems_.Add(where, "must be a number or a float expression");
  return false;
}

void Loader::ReadChannels(const toml::table& root) {
  const toml::node* node = root.get("channels");
  if (node == nullptr) return;
  const toml::array* channels = node->as_array();
  if (channels == nullptr) {
    problems_.Add("channels", "must be an array of tables ([[channels]])");
    return;
  }
  for (size_t i = 0; i < channels->size(); ++i) {
    const std::string where = Index("channels", i);
    const toml::table* t = channels->get(i)->as_table();
    if (t == nullptr) {
      problems_.Add(where, "must be a table");
      continue;
    }
    CheckKeys(*t, {"joint", "base", "rotation", "translation", "weight"}, where, problems_);
    ChannelDef channel;
    if (auto joint = ReadString(*t, "joint", where, problems_, true)) {
      channel.slot = FindJoint(*joint);
      if (channel.slot < 0) problems_.Add(Join(where, "joint"), "unknown joint '" + *joint + "'");
    }
    if (auto base = ReadString(*t, "base", where, problems_, false)) {
      if (*base == "rest")
        channel.base = ChannelBase::kRest;
      else if (*base == "pose")
        channel.base = ChannelBase::kPose;
      else if (*base == "none")
        channel.base = ChannelBase::kNone;
      else
        problems_.Add(Join(where, "base"), "unknown base '" + *base + "' (rest, pose, none)");
    }
    if (const toml::node* rotation = t->get("rotation")) {
      const std::string at = Join(where, "rotation");
      const toml::table* r = rotation->as_table();
      if (r == nullptr) {
        problems_.Add(at, "must be { axis = [x, y, z], angle = <radians or expression> }");
      } else {
        CheckKeys(*r, {"axis", "angle"}, at, problems_);
        const toml::array* axis = r->get("axis") != nullptr ? r->get("axis")->as_array() : nullptr;
        bool axis_ok = axis != nullptr && axis->size() == 3;
        glm::vec3 a(0.0f);
        for (size_t k = 0; axis_ok && k < 3; ++k) {
          auto c = NodeNumber(*axis->get(k));
          axis_ok = c && std::isfinite(*c) && std::fabs(*c) <= 1e6;
          if (axis_ok) a[static_cast<int>(k)] = static_cast<float>(*c);
        }
        if (!axis_ok || !(glm::length(a) > 1e-6f)) {
          problems_.Add(Join(at, "axis"), "must be a non-zero [x, y, z]");
        } else {
          channel.axis = glm::normalize(a);
        }
        if (const toml::node* angle = r->get("angle")) {
          channel.has_rotation = ReadFloatOrExpression(*angle, Join(at, "angle"), channel.angle);
        } else {
          problems_.Add(Join(at, "angle"), "missing (radians, a number or a float expression)");
        }
      }
    }
    if (const toml::node* translation = t->get("translation")) {
      const std::string at = Join(where, "translation");
      const toml::array* a = translation->as_array();
      if (a == nullptr || a->size() != 3) {
        problems_.Add(at, "must be [x, y, z] of numbers or float expressions");
      } else {
        bool ok = true;
        for (size_t k = 0; k < 3; ++k) {
          ok = ReadFloatOrExpression(*a->get(k), Index(at, k), channel.translation[k]) && ok;
        }
        channel.has_translation = ok;
      }
    }
    channel.weight.SetConstant(1.0f);
    if (const toml::node* weight = t->get("weight")) {
      if (auto x = NodeNumber(*weight); x && !(*x >= 0.0 && *x <= 1.0)) {
        problems_.Add(Join(where, "weight"), "must be in [0, 1]");
      } else {
        ReadFloatOrExpression(*weight, Join(where, "weight"), channel.weight);
      }
    }
    if (t->get("rotation") == nullptr && t->get("translation") == nullptr) {
      problems_.Add(where, "needs a rotation or a translation");
    }
    def_->channels.push_back(std::move(channel));
  }
}

}  // namespace posecast::graph::internal
