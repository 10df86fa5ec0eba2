// HID usage names (HID Usage Tables 1.21, the pages gamepads use) and usage classification.
#pragma once

#include <cstdint>
#include <string>

namespace posecast::input {

// Lower-case HUT name with '_' for spaces and dashes ("x", "hat_switch", "system_main_menu",
// "accelerator", "ac_home"). Button-page usage N is "button_N". Usages without a name here
// (vendor pages, rare IDs) are "usage_PPPP_IIII" in hex, e.g. "usage_ff00_0021".
std::string UsageName(uint32_t usage);

// Absolute axes normalised to -1..1: Generic Desktop X..Wheel and Vx..Vno, every Simulation
// control.
bool IsAxisUsage(uint32_t usage);
bool IsHatUsage(uint32_t usage);
bool IsButtonUsage(uint32_t usage);

}  // namespace posecast::input
