// Controller bindings of an entity, as written in the daemon config (per [[entities]]):
//
//   controller = "054c:05c4"          # DeviceSelector text; "" or absent = the first pad found
//   record = true                     # write a take of this entity (needs --take-dir)
//   [[entities.bindings]]             # axis -> float/int parameter
//   axis = "lefty"  param = "speed"  deadzone = 0.1  exponent = 2.0  smoothing = 0.1
//   invert = true  range = [0.0, 8.0]
//   [[entities.bindings]]             # button -> trigger (fires on press) or bool (held)
//   button = "a"  param = "wave"      #   float/int parameter: pressed = 4.0, released = 0.0
//   [[entities.bindings]]             # two axes -> joint rotation override
//   axes = ["rightx", "righty"]  joint = "head"  yaw = 60.0  pitch = 40.0  weight = 0.8
//   space = "local"                   #   or "model"
//   [[entities.bindings]]             # two axes -> IK / look-at target offset
//   axes = ["rightx", "righty"]  target = "look"  origin = [0.0, 1.6, 0.5]
//   offset = [0.4, 0.3]  weight = 1.0
//
// Controls: the standard pad names (axes leftx lefty rightx righty lefttrigger righttrigger;
// buttons a b x y back guide start leftstick rightstick leftshoulder rightshoulder dpup dpdown
// dpleft dpright misc1 paddle1-4 touchpad), or raw device values: "usage.NAME" (a decoded usage
// by its HID name, e.g. "usage.rz"), "button.N" (HID button number 1..32), "hat.up" / .right /
// .down / .left (the first hat). Parsing is in two steps: the syntax with the config file
// (ParseEntityInput, from config.cc), then the names against the entity's graph and rig
// (ResolveBindings) once graphs are loaded. Both report "FILE: line N: PLACE: problem".
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace posecast::daemon {

// A control reference in a binding, parsed but not yet matched against a device.
struct ControlRef {
  enum class Kind : uint8_t { kNone, kPadAxis, kPadButton, kUsage, kRawButton, kHat };
  Kind kind = Kind::kNone;
  int index = 0;     // pad axis/button index, raw button number, hat direction (0 up .. 3 left)
  std::string name;  // usage name (kUsage)
  bool is_axis() const { return kind == Kind::kPadAxis || kind == Kind::kUsage; }
  bool is_button() const {
    return kind == Kind::kPadButton || kind == Kind::kRawButton || kind == Kind::kHat ||
           kind == Kind::kUsage;
  }
  // Parses a control name; false with *error when the name is not a control.
  static bool Parse(std::string_view text, ControlRef* out, std::string* error);
};

struct BindingConfig {
  enum class Kind : uint8_t { kAxis, kButton, kJoint, kTarget };
  Kind kind = Kind::kAxis;
  std::string where;   // "line N: entities[i].bindings[j]" (the label is added by the reporter)
  ControlRef control;  // kAxis, kButton
  std::array<ControlRef, 2> axes{};  // kJoint, kTarget: horizontal, vertical
  std::string param, joint, target;
  // kAxis shaping: |v| < deadzone -> 0, rescaled to 0..1 outside, then |v|^exponent, sign kept.
  float deadzone = 0.1f;
  float exponent = 1.0f;
  float smoothing = 0.0f;  // seconds, exponential time constant (0 = none)
  bool invert = false;
  bool has_range = false;   // maps -1..1 (sticks) or 0..1 (triggers) onto [range0, range1];
  float range[2] = {0, 1};  // default: the parameter's declared range
  // kButton on a number parameter.
  float pressed = 1.0f, released = 0.0f;
  // kJoint: degrees at full deflection (horizontal -> yaw about +Y, vertical -> pitch about +X).
  float yaw = 45.0f, pitch = 30.0f;
  bool model_space = false;
  // kTarget: model-space origin and metres of offset at full deflection (x, y).
  float origin[3] = {0, 0, 0};
  float offset[2] = {0.3f, 0.3f};
  float weight = 1.0f;  // kJoint, kTarget
};

struct EntityInputConfig {
  std::string controller;  // DeviceSelector text
  bool record = false;
  std::vector<BindingConfig> bindings;
  bool empty() const { return bindings.empty() && !record; }
};

}  // namespace posecast::daemon
