#include "server/daemon/bindings.h"

#include <charconv>
#include <cmath>

#include "server/daemon/bindings_toml.h"
#include "server/input/device_source.h"
#include "server/input/pad_mapping.h"

namespace posecast::daemon {
namespace {

// Joins parts with append (GCC 12 warns falsely on `"literal" + std::string`, bug 105329).
std::string Cat(std::initializer_list<std::string_view> parts) {
  std::string out;
  for (std::string_view p : parts) out.append(p);
  return out;
}

}  // namespace

bool ControlRef::Parse(std::string_view text, ControlRef* out, std::string* error) {
  ControlRef c;
  if (const int axis = input::FindPadAxis(text); axis >= 0) {
    c.kind = Kind::kPadAxis;
    c.index = axis;
  } else if (const int button = input::FindPadButton(text); button >= 0) {
    c.kind = Kind::kPadButton;
    c.index = button;
  } else if (text.starts_with("usage.") && text.size() > 6 && text.size() < 6 + 32) {
    c.kind = Kind::kUsage;
    c.name = std::string(text.substr(6));
  } else if (text.starts_with("button.")) {
    const std::string_view digits = text.substr(7);
    int n = 0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), n);
    if (ec != std::errc() || end != digits.data() + digits.size() || n < 1 || n > 32) {
      *error = Cat({"'", text, "': button numbers are 1..32"});
      return false;
    }
    c.kind = Kind::kRawButton;
    c.index = n;
  } else if (text.starts_with("hat.")) {
    static constexpr std::string_view kDirections[] = {"up", "right", "down", "left"};
    c.kind = Kind::kHat;
    c.index = -1;
    for (int d = 0; d < 4; ++d) {
      if (text.substr(4) == kDirections[d]) c.index = d;
    }
    if (c.index < 0) {
      *error = Cat({"'", text, "': hat directions are up, right, down, left"});
      return false;
    }
  } else {
    *error = Cat({"unknown control '", text,
                  "' (a standard pad axis or button such as leftx or a, usage.NAME, button.N or "
                  "hat.up)"});
    return false;
  }
  *out = std::move(c);
  return true;
}

namespace {

std::string Line(const toml::node& node) {
  const auto& source = node.source();
  return source.begin.line > 0 ? Cat({"line ", std::to_string(source.begin.line), ": "}) : "";
}

class BindingParser {
 public:
  BindingParser(const ProblemFn& problem) : problem_(problem) {}
  bool ok() const { return ok_; }

  void Problem(const toml::node& node, const std::string& place, std::string_view message) {
    problem_(Line(node) + place, message);
    ok_ = false;
  }
  bool Number(const toml::node& node, const std::string& place, float lo, float hi, float* out) {
    double v = 0;
    if (const auto* f = node.as_floating_point())
      v = f->get();
    else if (const auto* i = node.as_integer())
      v = static_cast<double>(i->get());
    else {
      Problem(node, place, "expected a number");
      return false;
    }
    if (!std::isfinite(v) || v < lo || v > hi) {
      Problem(node, place, "must be a number in [" + Short(lo) + ", " + Short(hi) + "]");
      return false;
    }
    *out = static_cast<float>(v);
    return true;
  }
  bool Floats(const toml::node& node, const std::string& place, float* out, size_t n) {
    const auto* array = node.as_array();
    if (array == nullptr || array->size() != n) {
      Problem(node, place, "expected an array of " + std::to_string(n) + " numbers");
      return false;
    }
    for (size_t i = 0; i < n; ++i) {
      if (!Number(*array->get(i), place + "[" + std::to_string(i) + "]", -1e6f, 1e6f, &out[i])) {
        return false;
      }
    }
    return true;
  }
  bool Name(const toml::node& node, const std::string& place, std::string* out) {
    const auto* s = node.as_string();
    if (s == nullptr || s->get().empty() || s->get().size() > 64) {
      Problem(node, place, "expected a name (1-64 characters)");
      return false;
    }
    *out = s->get();
    return true;
  }
  bool Control(const toml::node& node, const std::string& place, ControlRef* out) {
    std::string text, why;
    if (!Name(node, place, &text)) return false;
    if (!ControlRef::Parse(text, out, &why)) {
      Problem(node, place, why);
      return false;
    }
    return true;
  }

 private:
  static std::string Short(float v) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%g", static_cast<double>(v));
    return buffer;
  }
  const ProblemFn& problem_;
  bool ok_ = true;
};

void ParseBinding(BindingParser& p, const toml::table& table, const std::string& place,
                  BindingConfig& b) {
  b.where = Line(table) + place;
  // The kind follows from the keys present: axis/button/axes and param/joint/target.
  const bool has_axis = table.contains("axis"), has_button = table.contains("button"),
             has_axes = table.contains("axes");
  const int sources = int{has_axis} + int{has_button} + int{has_axes};
  const int sinks =
      int{table.contains("param")} + int{table.contains("joint")} + int{table.contains("target")};
  if (sources != 1) {
    p.Problem(table, place, "needs exactly one of axis, button or axes");
    return;
  }
  if (sinks != 1) {
    p.Problem(table, place, "needs exactly one of param, joint or target");
    return;
  }
  if (has_axes) {
    b.kind = table.contains("joint") ? BindingConfig::Kind::kJoint : BindingConfig::Kind::kTarget;
    if (table.contains("param")) {
      p.Problem(table, place, "two axes drive a joint or a target, not a parameter");
      return;
    }
  } else {
    b.kind = has_axis ? BindingConfig::Kind::kAxis : BindingConfig::Kind::kButton;
    if (!table.contains("param")) {
      p.Problem(table, place,
                std::string(has_axis ? "an axis" : "a button") +
                    " drives a param (use axes = "
                    "[x, y] for a joint or target)");
      return;
    }
  }
  using K = BindingConfig::Kind;
  for (auto&& entry : table) {
    // Not a structured binding: clang 14 cannot capture one in the lambda below.
    const auto& key_node = entry.first;
    auto& node = entry.second;
    const std::string key(key_node.str());
    const std::string at = place + "." + key;
    auto only = [&](std::initializer_list<K> kinds) {
      for (K k : kinds) {
        if (k == b.kind) return true;
      }
      p.Problem(node, at, "not a key of this kind of binding");
      return false;
    };
    if (key == "axis" || key == "button") {
      if (p.Control(node, at, &b.control)) {
        if (key == "axis" && !b.control.is_axis()) p.Problem(node, at, "is a button, not an axis");
        if (key == "button" && !b.control.is_button()) {
          p.Problem(node, at, "is an axis, not a button (use axis = ...)");
        }
      }
    } else if (key == "axes") {
      const auto* array = node.as_array();
      if (array == nullptr || array->size() != 2) {
        p.Problem(node, at, "expected two axis names [horizontal, vertical]");
        continue;
      }
      for (size_t i = 0; i < 2; ++i) {
        const std::string ai = at + "[" + std::to_string(i) + "]";
        if (p.Control(*array->get(i), ai, &b.axes[i]) && !b.axes[i].is_axis()) {
          p.Problem(*array->get(i), ai, "is a button, not an axis");
        }
      }
    } else if (key == "param") {
      p.Name(node, at, &b.param);
    } else if (key == "joint") {
      p.Name(node, at, &b.joint);
    } else if (key == "target") {
      p.Name(node, at, &b.target);
    } else if (key == "deadzone") {
      if (only({K::kAxis, K::kJoint, K::kTarget})) p.Number(node, at, 0.0f, 0.95f, &b.deadzone);
    } else if (key == "exponent") {
      if (only({K::kAxis, K::kJoint, K::kTarget})) p.Number(node, at, 0.1f, 10.0f, &b.exponent);
    } else if (key == "smoothing") {
      if (only({K::kAxis, K::kJoint, K::kTarget})) p.Number(node, at, 0.0f, 10.0f, &b.smoothing);
    } else if (key == "invert") {
      if (!only({K::kAxis, K::kJoint, K::kTarget})) continue;
      if (const auto* v = node.as_boolean())
        b.invert = v->get();
      else
        p.Problem(node, at, "expected true or false");
    } else if (key == "range") {
      if (only({K::kAxis}) && p.Floats(node, at, b.range, 2)) b.has_range = true;
    } else if (key == "pressed") {
      if (only({K::kButton})) p.Number(node, at, -1e6f, 1e6f, &b.pressed);
    } else if (key == "released") {
      if (only({K::kButton})) p.Number(node, at, -1e6f, 1e6f, &b.released);
    } else if (key == "yaw") {
      if (only({K::kJoint})) p.Number(node, at, -180.0f, 180.0f, &b.yaw);
    } else if (key == "pitch") {
      if (only({K::kJoint})) p.Number(node, at, -180.0f, 180.0f, &b.pitch);
    } else if (key == "space") {
      if (!only({K::kJoint})) continue;
      const auto* s = node.as_string();
      if (s != nullptr && (s->get() == "local" || s->get() == "model")) {
        b.model_space = s->get() == "model";
      } else {
        p.Problem(node, at, "expected \"local\" or \"model\"");
      }
    } else if (key == "origin") {
      if (only({K::kTarget})) p.Floats(node, at, b.origin, 3);
    } else if (key == "offset") {
      if (only({K::kTarget})) p.Floats(node, at, b.offset, 2);
    } else if (key == "weight") {
      if (only({K::kJoint, K::kTarget})) p.Number(node, at, 0.0f, 1.0f, &b.weight);
    } else {
      p.Problem(node, at, "unknown key");
    }
  }
}

}  // namespace

void ParseEntityInput(std::string_view key, const toml::node& node, const std::string& place,
                      const ProblemFn& problem, EntityInputConfig& out) {
  BindingParser p(problem);
  if (key == "controller") {
    const auto* s = node.as_string();
    std::string why;
    input::DeviceSelector selector;
    if (s == nullptr) {
      p.Problem(node, place, "expected a device selector string such as \"054c:05c4\"");
    } else if (!input::DeviceSelector::Parse(s->get(), selector, why)) {
      p.Problem(node, place, why);
    } else {
      out.controller = s->get();
    }
  } else if (key == "record") {
    if (const auto* b = node.as_boolean())
      out.record = b->get();
    else
      p.Problem(node, place, "expected true or false");
  } else if (key == "bindings") {
    const auto* array = node.as_array();
    if (array == nullptr) {
      p.Problem(node, place, "expected an array of tables ([[entities.bindings]])");
      return;
    }
    if (array->size() > 64) {
      p.Problem(node, place, "at most 64 bindings per entity");
      return;
    }
    for (size_t i = 0; i < array->size(); ++i) {
      const std::string at = place + "[" + std::to_string(i) + "]";
      const auto* table = array->get(i)->as_table();
      if (table == nullptr) {
        p.Problem(*array->get(i), at, "expected a table");
        continue;
      }
      BindingConfig b;
      BindingParser one(problem);
      ParseBinding(one, *table, at, b);
      if (one.ok()) out.bindings.push_back(std::move(b));
    }
  }
}

}  // namespace posecast::daemon
