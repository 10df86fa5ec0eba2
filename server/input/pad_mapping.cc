#include "server/input/pad_mapping.h"

#include <toml++/toml.h>

#include <algorithm>
#include <charconv>
#include <cmath>

#include "server/input/recordings.h"

namespace posecast::input {
namespace {

constexpr std::string_view kAxisNames[kPadAxisCount] = {"leftx",  "lefty",       "rightx",
                                                        "righty", "lefttrigger", "righttrigger"};
constexpr std::string_view kButtonNames[kPadButtonCount] = {"a",
                                                            "b",
                                                            "x",
                                                            "y",
                                                            "back",
                                                            "guide",
                                                            "start",
                                                            "leftstick",
                                                            "rightstick",
                                                            "leftshoulder",
                                                            "rightshoulder",
                                                            "dpup",
                                                            "dpdown",
                                                            "dpleft",
                                                            "dpright",
                                                            "misc1",
                                                            "paddle1",
                                                            "paddle2",
                                                            "paddle3",
                                                            "paddle4",
                                                            "touchpad"};

constexpr std::string_view kHatDirections[4] = {"up", "right", "down", "left"};

bool ParseHex16(std::string_view text, uint16_t& out) {
  unsigned value = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value, 16);
  if (ec != std::errc() || ptr != text.data() + text.size() || text.empty() || value > 0xffff) {
    return false;
  }
  out = static_cast<uint16_t>(value);
  return true;
}

std::string Where(std::string_view source, const toml::node& node) {
  return std::string(source) + ":" + std::to_string(node.source().begin.line) + ": ";
}

// Hat direction d (0 = up, clockwise, 8 positions) counts for up/right/down/left neighbours.
bool HatPressed(int direction, int cardinal) {
  if (direction < 0) return false;
  const int centre = cardinal * 2;
  const int diff = (direction - centre + 8) % 8;
  return diff == 0 || diff == 1 || diff == 7;
}

const AxisValue* FindAxis(const DecodedReport& r, std::string_view name) {
  for (const AxisValue& a : r.axes) {
    if (a.name == name) return &a;
  }
  return nullptr;
}
const UsageValue* FindUsage(const DecodedReport& r, std::string_view name) {
  for (const UsageValue& u : r.usages) {
    if (u.name == name) return &u;
  }
  return nullptr;
}
const HatValue* FindHat(const DecodedReport& r, std::string_view name) {
  for (const HatValue& h : r.hats) {
    if (h.name == name) return &h;
  }
  return nullptr;
}

// The source's value in 0..1 (digital sources) or -1..1 (full axes); nullopt when this report
// does not carry it. `as_trigger` maps a full axis to 0..1.
std::optional<double> Evaluate(const PadSource& s, const DecodedReport& r, bool digital) {
  switch (s.kind) {
    case PadSource::Kind::kButton:
      if (s.button < r.button_first || s.button > r.button_last || r.button_first == 0) {
        return std::nullopt;
      }
      return std::binary_search(r.buttons.begin(), r.buttons.end(), s.button) ? 1.0 : 0.0;
    case PadSource::Kind::kHat: {
      const HatValue* hat = FindHat(r, s.name);
      if (hat == nullptr) return std::nullopt;
      return HatPressed(hat->direction, s.hat_direction) ? 1.0 : 0.0;
    }
    case PadSource::Kind::kUsage: {
      if (const AxisValue* axis = FindAxis(r, s.name)) {
        double v = s.invert ? -axis->value : axis->value;
        if (s.half > 0) v = std::max(0.0, v);
        if (s.half < 0) v = std::max(0.0, -v);
        if (digital) return (s.half != 0 ? v : (v + 1.0) / 2.0) > 0.5 ? 1.0 : 0.0;
        return v;
      }
      if (const UsageValue* usage = FindUsage(r, s.name)) return usage->raw != 0 ? 1.0 : 0.0;
      return std::nullopt;
    }
  }
  return std::nullopt;
}

}  // namespace

std::string_view PadAxisName(size_t axis) { return axis < kPadAxisCount ? kAxisNames[axis] : ""; }
std::string_view PadButtonName(size_t button) {
  return button < kPadButtonCount ? kButtonNames[button] : "";
}
int FindPadAxis(std::string_view name) {
  for (size_t i = 0; i < kPadAxisCount; ++i) {
    if (kAxisNames[i] == name) return static_cast<int>(i);
  }
  return -1;
}
int FindPadButton(std::string_view name) {
  for (size_t i = 0; i < kPadButtonCount; ++i) {
    if (kButtonNames[i] == name) return static_cast<int>(i);
  }
  return -1;
}

bool PadSource::Parse(std::string_view text, PadSource& out, std::string& error) {
  out = PadSource{};
  const std::string original(text);
  if (!text.empty() && (text[0] == '+' || text[0] == '-')) {
    out.half = text[0] == '+' ? 1 : -1;
    text.remove_prefix(1);
  }
  if (!text.empty() && text[0] == '~') {
    out.invert = true;
    text.remove_prefix(1);
  }
  if (text.empty()) {
    error = "empty source '" + original + "'";
    return false;
  }
  const auto valid_name = [](std::string_view name) {
    return !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
      return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
    });
  };
  if (text[0] == 'b' && text.size() > 1 &&
      std::all_of(text.begin() + 1, text.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    if (out.half != 0 || out.invert) {
      error = "'" + original + "': a button takes no +, - or ~";
      return false;
    }
    out.kind = Kind::kButton;
    const auto [ptr, ec] = std::from_chars(text.data() + 1, text.data() + text.size(), out.button);
    if (ec != std::errc() || out.button == 0) {
      error = "'" + original + "': button numbers start at 1";
      return false;
    }
    return true;
  }
  const size_t dot = text.find('.');
  if (dot != std::string_view::npos) {
    const std::string_view direction = text.substr(dot + 1);
    out.kind = Kind::kHat;
    out.name = std::string(text.substr(0, dot));
    const auto it = std::find(std::begin(kHatDirections), std::end(kHatDirections), direction);
    if (it == std::end(kHatDirections) || !valid_name(out.name) || out.half != 0 || out.invert) {
      error = "'" + original + "': a hat source is NAME.up|right|down|left";
      return false;
    }
    out.hat_direction = static_cast<int>(it - std::begin(kHatDirections));
    return true;
  }
  if (!valid_name(text)) {
    error = "'" + original + "' is not a usage name (lower case, digits, _)";
    return false;
  }
  out.kind = Kind::kUsage;
  out.name = std::string(text);
  return true;
}

const PadMapping* PadMappingSet::Find(const DeviceInfo& device) const {
  for (const PadMapping& pad : pads) {
    for (const auto& [vid, pid] : pad.devices) {
      if (vid == device.vendor_id && pid == device.product_id) return &pad;
    }
  }
  for (const PadMapping& pad : pads) {
    if (!pad.protocol.empty() && pad.protocol == ProtocolName(device.protocol)) return &pad;
  }
  return nullptr;
}

bool ParsePadMappings(std::string_view text, std::string_view source_name, PadMappingSet& out,
                      std::string& error) {
  out = PadMappingSet{};
  toml::table root;
  try {
    root = toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    error = std::string(source_name) + ":" + std::to_string(e.source().begin.line) + ": " +
            std::string(e.description());
    return false;
  }
  for (const auto& [key, node] : root) {
    if (key.str() != "pad") {
      error = Where(source_name, node) + "unknown top-level key '" + std::string(key.str()) +
              "' (expected [[pad]] tables)";
      return false;
    }
  }
  const toml::array* pads = root["pad"].as_array();
  if (pads == nullptr) {
    if (root.contains("pad")) {
      error = std::string(source_name) + ": 'pad' must be an array of tables ([[pad]])";
      return false;
    }
    return true;
  }
  for (const toml::node& pad_node : *pads) {
    const toml::table* table = pad_node.as_table();
    if (table == nullptr) {
      error = Where(source_name, pad_node) + "[[pad]] entries must be tables";
      return false;
    }
    PadMapping pad;
    for (const auto& [key_raw, value] : *table) {
      const std::string key(key_raw.str());
      const std::string where = Where(source_name, value) + "pad." + key + ": ";
      if (key == "name" || key == "protocol") {
        const auto* s = value.as_string();
        if (s == nullptr) {
          error = where + "must be a string";
          return false;
        }
        (key == "name" ? pad.name : pad.protocol) = s->get();
        if (key == "protocol" && pad.protocol != "hid" && pad.protocol != "xbox360" &&
            pad.protocol != "xbox_one_gip") {
          error = where + "unknown protocol '" + pad.protocol + "' (hid, xbox360, xbox_one_gip)";
          return false;
        }
        continue;
      }
      if (key == "devices") {
        const toml::array* list = value.as_array();
        if (list == nullptr) {
          error = where + "must be an array of \"vvvv:pppp\" strings";
          return false;
        }
        for (const toml::node& entry : *list) {
          const auto* s = entry.as_string();
          const std::string_view id = s != nullptr ? std::string_view(s->get()) : "";
          uint16_t vid = 0, pid = 0;
          if (id.size() != 9 || id[4] != ':' || !ParseHex16(id.substr(0, 4), vid) ||
              !ParseHex16(id.substr(5), pid)) {
            error = where + "entries must look like \"054c:05c4\"";
            return false;
          }
          pad.devices.emplace_back(vid, pid);
        }
        continue;
      }
      const int axis = FindPadAxis(key);
      const int button = FindPadButton(key);
      if (axis < 0 && button < 0) {
        error = where + "unknown key (expected name, devices, protocol or a standard pad control)";
        return false;
      }
      const auto* s = value.as_string();
      if (s == nullptr) {
        error = where + "must be a source string such as \"x\", \"~y\", \"b3\", \"hat_switch.up\"";
        return false;
      }
      PadSource source;
      std::string what;
      if (!PadSource::Parse(s->get(), source, what)) {
        error = where + what;
        return false;
      }
      if (axis >= 0) {
        pad.axes[static_cast<size_t>(axis)] = std::move(source);
      } else {
        pad.buttons[static_cast<size_t>(button)] = std::move(source);
      }
    }
    if (pad.devices.empty() && pad.protocol.empty()) {
      error = Where(source_name, pad_node) + "[[pad]] '" + pad.name + "' needs devices or protocol";
      return false;
    }
    out.pads.push_back(std::move(pad));
  }
  return true;
}

bool LoadPadMappings(const std::string& path, PadMappingSet& out, std::string& error) {
  std::string text;
  if (!ReadTextFile(path, text, error)) return false;
  return ParsePadMappings(text, path, out, error);
}

const char* DefaultPadsFile() { return POSECAST_INPUT_PADS_FILE; }

void PadMapper::Apply(const DecodedReport& report, PadState& state) const {
  if (mapping_ == nullptr) return;
  for (size_t i = 0; i < kPadAxisCount; ++i) {
    if (!mapping_->axes[i]) continue;
    const bool trigger = i == static_cast<size_t>(PadAxis::kLeftTrigger) ||
                         i == static_cast<size_t>(PadAxis::kRightTrigger);
    const PadSource& source = *mapping_->axes[i];
    const bool digital = source.kind != PadSource::Kind::kUsage;
    std::optional<double> v = Evaluate(source, report, false);
    if (!v) continue;
    // A full-range axis as a trigger: -1..1 -> 0..1. Halves and buttons already are 0..1.
    if (trigger && !digital && source.half == 0) *v = (*v + 1.0) / 2.0;
    state.axes[i] = static_cast<float>(*v);
  }
  for (size_t i = 0; i < kPadButtonCount; ++i) {
    if (!mapping_->buttons[i]) continue;
    const std::optional<double> v = Evaluate(*mapping_->buttons[i], report, true);
    if (!v) continue;
    const uint32_t bit = 1u << i;
    state.buttons = *v > 0.5 ? (state.buttons | bit) : (state.buttons & ~bit);
  }
}

}  // namespace posecast::input
