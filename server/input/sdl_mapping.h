// Import of SDL gamecontrollerdb.txt lines ("GUID,name,a:b0,leftx:a0,dpup:h0.1,...") into a
// PadMapping. SDL's sources are joystick indices, not HID usages; on Linux SDL numbers a
// pad's buttons in evdev key order (Button-page usage N -> index N-1 for game pads) and its
// axes in evdev ABS code order, hats separately. SdlAxisOrder() rebuilds that axis order from
// a HID decoder so "a2" can be resolved to a usage name.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "server/input/hid_report_decoder.h"
#include "server/input/pad_mapping.h"

namespace posecast::input {

// Axis names of the decoder in the order Linux hid-input gives them evdev ABS codes (X, Y, Z,
// Rx, Ry, Rz, Slider/Throttle, Dial/Rudder, Wheel/Steering, Accelerator, Brake).
std::vector<std::string> SdlAxisOrder(const HidReportDecoder& decoder);

// Converts one line. `axis_names` resolves "aN"; hats "hH.M" map to "hat_switch" (H = 0) or
// "hat_switch_<H+1>". Output-range modifiers on targets ("+leftx:") are rejected; keys SDL uses
// for other purposes (platform, crc, type, hint, face, ...) are ignored.
bool ParseSdlMapping(std::string_view line, const std::vector<std::string>& axis_names,
                     PadMapping& out, std::string& error);

}  // namespace posecast::input
