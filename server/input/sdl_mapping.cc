#include "server/input/sdl_mapping.h"

#include <algorithm>
#include <cctype>
#include <charconv>

#include "server/input/hid_descriptor.h"
#include "server/input/hid_usages.h"

namespace posecast::input {
namespace {

// Linux evdev ABS code a HID axis usage gets (drivers/hid/hid-input.c); -1 = not an axis SDL
// sees.
int EvdevAbsCode(uint32_t usage) {
  const uint16_t page = UsagePage(usage), id = UsageId(usage);
  if (page == usage_page::kGenericDesktop && id >= 0x30 && id <= 0x38) return id & 0x0f;
  if (page == usage_page::kSimulation) {
    switch (id) {
      case 0xba:
        return 0x07;  // rudder
      case 0xbb:
        return 0x06;  // throttle
      case 0xc8:
        return 0x08;  // steering -> wheel
      case 0xc4:
        return 0x09;  // accelerator -> gas
      case 0xc5:
        return 0x0a;  // brake
      default:
        return -1;
    }
  }
  return -1;
}

bool ParseIndex(std::string_view text, unsigned& out) {
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
  return ec == std::errc() && ptr == text.data() + text.size() && !text.empty();
}

uint16_t GuidWord(std::string_view guid, size_t byte) {
  unsigned lo = 0, hi = 0;
  std::from_chars(guid.data() + byte * 2, guid.data() + byte * 2 + 2, lo, 16);
  std::from_chars(guid.data() + byte * 2 + 2, guid.data() + byte * 2 + 4, hi, 16);
  return static_cast<uint16_t>(lo | (hi << 8));
}

}  // namespace

std::vector<std::string> SdlAxisOrder(const HidReportDecoder& decoder) {
  std::vector<std::pair<int, std::string>> axes;
  for (const HidReportDecoder::Report& report : decoder.reports()) {
    for (const HidReportDecoder::Control& c : report.controls) {
      if (c.kind != HidReportDecoder::Kind::kAxis) continue;
      const int code = EvdevAbsCode(c.usage);
      if (code < 0) continue;
      const bool seen =
          std::any_of(axes.begin(), axes.end(), [&](const auto& a) { return a.first == code; });
      if (!seen) axes.emplace_back(code, c.name);
    }
  }
  std::sort(axes.begin(), axes.end());
  std::vector<std::string> names;
  for (auto& [code, name] : axes) names.push_back(std::move(name));
  return names;
}

bool ParseSdlMapping(std::string_view line, const std::vector<std::string>& axis_names,
                     PadMapping& out, std::string& error) {
  out = PadMapping{};
  std::vector<std::string_view> fields;
  while (!line.empty()) {
    const size_t comma = line.find(',');
    fields.push_back(line.substr(0, comma));
    line = comma == std::string_view::npos ? std::string_view() : line.substr(comma + 1);
  }
  if (fields.size() < 2 || fields[0].size() != 32) {
    error = "an SDL mapping starts with a 32-hex-digit GUID and a name";
    return false;
  }
  const std::string_view guid = fields[0];
  if (!std::all_of(guid.begin(), guid.end(),
                   [](char c) { return std::isxdigit(static_cast<unsigned char>(c)); })) {
    error = "GUID '" + std::string(guid) + "' is not hex";
    return false;
  }
  out.devices.emplace_back(GuidWord(guid, 4), GuidWord(guid, 8));
  out.name = std::string(fields[1]);
  for (size_t i = 2; i < fields.size(); ++i) {
    const std::string_view field = fields[i];
    if (field.empty()) continue;
    const size_t colon = field.find(':');
    if (colon == std::string_view::npos) {
      error = "field '" + std::string(field) + "' is not target:source";
      return false;
    }
    std::string_view target = field.substr(0, colon);
    std::string_view source = field.substr(colon + 1);
    if (!target.empty() && (target[0] == '+' || target[0] == '-')) {
      error = "half-axis target '" + std::string(target) + "' is not supported";
      return false;
    }
    const int axis = FindPadAxis(target);
    const int button = FindPadButton(target);
    if (axis < 0 && button < 0) continue;  // platform:, crc:, hint:, ...
    PadSource s;
    if (!source.empty() && (source[0] == '+' || source[0] == '-')) {
      s.half = source[0] == '+' ? 1 : -1;
      source.remove_prefix(1);
    }
    if (!source.empty() && source.back() == '~') {
      s.invert = true;
      source.remove_suffix(1);
    }
    unsigned index = 0;
    if (source.size() > 1 && source[0] == 'b' && ParseIndex(source.substr(1), index)) {
      s.kind = PadSource::Kind::kButton;
      s.button = index + 1;
      s.half = 0;
      s.invert = false;
    } else if (source.size() > 1 && source[0] == 'a' && ParseIndex(source.substr(1), index)) {
      if (index >= axis_names.size()) {
        error = std::string(target) + ":" + std::string(field.substr(colon + 1)) +
                ": the device has " + std::to_string(axis_names.size()) + " axes";
        return false;
      }
      s.kind = PadSource::Kind::kUsage;
      s.name = axis_names[index];
    } else if (source.size() > 3 && source[0] == 'h' &&
               source.find('.') != std::string_view::npos) {
      const size_t dot = source.find('.');
      unsigned hat = 0, mask = 0;
      if (!ParseIndex(source.substr(1, dot - 1), hat) ||
          !ParseIndex(source.substr(dot + 1), mask)) {
        error = "bad hat source '" + std::string(source) + "'";
        return false;
      }
      const int direction = mask == 1 ? 0 : mask == 2 ? 1 : mask == 4 ? 2 : mask == 8 ? 3 : -1;
      if (direction < 0) {
        error = "hat mask " + std::to_string(mask) + " is not 1, 2, 4 or 8";
        return false;
      }
      s.kind = PadSource::Kind::kHat;
      s.name = hat == 0 ? "hat_switch" : "hat_switch_" + std::to_string(hat + 1);
      s.hat_direction = direction;
    } else {
      error = "unknown SDL source '" + std::string(source) + "' for " + std::string(target);
      return false;
    }
    if (axis >= 0) {
      out.axes[static_cast<size_t>(axis)] = std::move(s);
    } else {
      out.buttons[static_cast<size_t>(button)] = std::move(s);
    }
  }
  return true;
}

}  // namespace posecast::input
