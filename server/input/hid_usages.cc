#include "server/input/hid_usages.h"

#include <cstdio>
#include <string_view>

#include "server/input/hid_descriptor.h"

namespace posecast::input {
namespace {

struct NamedUsage {
  uint16_t id;
  std::string_view name;
};

constexpr NamedUsage kGenericDesktop[] = {
    {0x01, "pointer"},
    {0x02, "mouse"},
    {0x04, "joystick"},
    {0x05, "game_pad"},
    {0x06, "keyboard"},
    {0x07, "keypad"},
    {0x08, "multi_axis_controller"},
    {0x30, "x"},
    {0x31, "y"},
    {0x32, "z"},
    {0x33, "rx"},
    {0x34, "ry"},
    {0x35, "rz"},
    {0x36, "slider"},
    {0x37, "dial"},
    {0x38, "wheel"},
    {0x39, "hat_switch"},
    {0x3a, "counted_buffer"},
    {0x3b, "byte_count"},
    {0x3c, "motion_wakeup"},
    {0x3d, "start"},
    {0x3e, "select"},
    {0x40, "vx"},
    {0x41, "vy"},
    {0x42, "vz"},
    {0x43, "vbrx"},
    {0x44, "vbry"},
    {0x45, "vbrz"},
    {0x46, "vno"},
    {0x80, "system_control"},
    {0x81, "system_power_down"},
    {0x82, "system_sleep"},
    {0x83, "system_wake_up"},
    {0x84, "system_context_menu"},
    {0x85, "system_main_menu"},
    {0x86, "system_app_menu"},
    {0x90, "d_pad_up"},
    {0x91, "d_pad_down"},
    {0x92, "d_pad_right"},
    {0x93, "d_pad_left"},
};

constexpr NamedUsage kSimulation[] = {
    {0xb0, "aileron"},
    {0xb1, "aileron_trim"},
    {0xb2, "anti_torque_control"},
    {0xb5, "collective_control"},
    {0xb6, "dive_brake"},
    {0xb8, "elevator"},
    {0xb9, "elevator_trim"},
    {0xba, "rudder"},
    {0xbb, "throttle"},
    {0xbf, "toe_brake"},
    {0xc0, "trigger"},
    {0xc3, "wing_flaps"},
    {0xc4, "accelerator"},
    {0xc5, "brake"},
    {0xc6, "clutch"},
    {0xc7, "shifter"},
    {0xc8, "steering"},
};

constexpr NamedUsage kConsumer[] = {
    {0x01, "consumer_control"},
    {0x30, "power"},
    {0x40, "menu"},
    {0xb0, "play"},
    {0xb1, "pause"},
    {0xb2, "record"},
    {0xb3, "fast_forward"},
    {0xb4, "rewind"},
    {0xb5, "scan_next_track"},
    {0xb6, "scan_previous_track"},
    {0xb7, "stop"},
    {0xcd, "play_pause"},
    {0xe2, "mute"},
    {0xe9, "volume_increment"},
    {0xea, "volume_decrement"},
    {0x221, "ac_search"},
    {0x223, "ac_home"},
    {0x224, "ac_back"},
};

constexpr NamedUsage kGenericDeviceControls[] = {
    {0x20, "battery_strength"},
};

template <size_t N>
std::string_view Find(const NamedUsage (&table)[N], uint16_t id) {
  for (const NamedUsage& entry : table) {
    if (entry.id == id) return entry.name;
  }
  return {};
}

}  // namespace

std::string UsageName(uint32_t usage) {
  const uint16_t page = UsagePage(usage);
  const uint16_t id = UsageId(usage);
  std::string_view name;
  switch (page) {
    case usage_page::kGenericDesktop:
      name = Find(kGenericDesktop, id);
      break;
    case usage_page::kSimulation:
      name = Find(kSimulation, id);
      break;
    case 0x06:
      name = Find(kGenericDeviceControls, id);
      break;
    case usage_page::kConsumer:
      name = Find(kConsumer, id);
      break;
    case usage_page::kButton:
      if (id > 0) return "button_" + std::to_string(id);
      break;
    default:
      break;
  }
  if (!name.empty()) return std::string(name);
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "usage_%04x_%04x", page, id);
  return buffer;
}

bool IsAxisUsage(uint32_t usage) {
  const uint16_t page = UsagePage(usage);
  const uint16_t id = UsageId(usage);
  if (page == usage_page::kSimulation) return true;
  if (page != usage_page::kGenericDesktop) return false;
  return (id >= 0x30 && id <= 0x38) || (id >= 0x40 && id <= 0x46);
}

bool IsHatUsage(uint32_t usage) { return usage == MakeUsage(usage_page::kGenericDesktop, 0x39); }

bool IsButtonUsage(uint32_t usage) { return UsagePage(usage) == usage_page::kButton; }

}  // namespace posecast::input
