// The standard pad layout (SDL's names: a b x y back guide start leftstick rightstick
// leftshoulder rightshoulder dpup dpdown dpleft dpright misc1 paddle1-4 touchpad; axes leftx
// lefty rightx righty lefttrigger righttrigger) and the per-device mapping from decoded usages
// to it, loaded from an editable TOML file (server/input/pads.toml documents the syntax).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/input/device_source.h"
#include "server/input/report_decoder.h"

namespace posecast::input {

enum class PadAxis : uint8_t { kLeftX, kLeftY, kRightX, kRightY, kLeftTrigger, kRightTrigger };
constexpr size_t kPadAxisCount = 6;

enum class PadButton : uint8_t {
  kA,
  kB,
  kX,
  kY,
  kBack,
  kGuide,
  kStart,
  kLeftStick,
  kRightStick,
  kLeftShoulder,
  kRightShoulder,
  kDpadUp,
  kDpadDown,
  kDpadLeft,
  kDpadRight,
  kMisc1,
  kPaddle1,
  kPaddle2,
  kPaddle3,
  kPaddle4,
  kTouchpad
};
constexpr size_t kPadButtonCount = 21;

std::string_view PadAxisName(size_t axis);
std::string_view PadButtonName(size_t button);
// Index of a standard name ("leftx", "a"), or -1.
int FindPadAxis(std::string_view name);
int FindPadButton(std::string_view name);

// Sticks -1..1 (y: -1 = up, as HID), triggers 0..1; buttons bit i = PadButton i.
struct PadState {
  std::array<float, kPadAxisCount> axes{};
  uint32_t buttons = 0;
  bool pressed(PadButton b) const { return (buttons >> static_cast<unsigned>(b)) & 1u; }
  float axis(PadAxis a) const { return axes[static_cast<size_t>(a)]; }
};

// One source expression: "x" (a usage by name: an axis, or any value, non-zero = pressed),
// "~y" (inverted axis), "+rz" / "-rz" (positive / negative half of an axis, 0..1), "b12"
// (button number 12), "hat_switch.up" (.right, .down, .left: a hat direction, diagonals count
// for both neighbours).
struct PadSource {
  enum class Kind : uint8_t { kUsage, kButton, kHat };
  Kind kind = Kind::kUsage;
  std::string name;       // usage or hat name
  uint32_t button = 0;    // kButton
  int hat_direction = 0;  // kHat: 0 up, 1 right, 2 down, 3 left
  bool invert = false;
  int half = 0;  // +1 / -1 for "+x" / "-x"

  static bool Parse(std::string_view text, PadSource& out, std::string& error);
};

struct PadMapping {
  std::string name;
  std::vector<std::pair<uint16_t, uint16_t>> devices;  // VID:PID pairs this entry is for
  std::string protocol;  // or: every device of this protocol ("xbox360", "hid", ...)
  std::array<std::optional<PadSource>, kPadAxisCount> axes;
  std::array<std::optional<PadSource>, kPadButtonCount> buttons;
};

struct PadMappingSet {
  std::vector<PadMapping> pads;
  // VID:PID match first, then the first protocol-wide entry; nullptr when neither exists.
  const PadMapping* Find(const DeviceInfo& device) const;
};

// Parses the TOML text; errors name `source_name`, the line and the key.
bool ParsePadMappings(std::string_view text, std::string_view source_name, PadMappingSet& out,
                      std::string& error);
bool LoadPadMappings(const std::string& path, PadMappingSet& out, std::string& error);
// The mapping file shipped in the source tree (server/input/pads.toml).
const char* DefaultPadsFile();

// Applies decoded reports to a PadState. Controls a report does not carry keep their value,
// so devices with several report IDs merge correctly. Allocation-free.
class PadMapper {
 public:
  explicit PadMapper(const PadMapping* mapping) : mapping_(mapping) {}
  void Apply(const DecodedReport& report, PadState& state) const;
  const PadMapping* mapping() const { return mapping_; }

 private:
  const PadMapping* mapping_;
};

}  // namespace posecast::input
