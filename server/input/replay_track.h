// A recording loaded for replay, whatever its format: what `posecast hid replay` decodes and
// what a daemon's --hid-replay can push through the live path (e.g. via FakeDeviceSource,
// paced by `time`).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "server/input/device_source.h"

namespace posecast::input {

struct ReplayMessage {
  std::optional<double> time;  // seconds; none in *.usbtrace.txt
  std::string time_text;       // as written, leading zeros removed ("2.097465")
  std::vector<uint8_t> bytes;
  int line = 0;
};

struct ReplayTrack {
  DeviceInfo device;  // protocol, VID:PID and bus when the recording says so
  std::vector<uint8_t> descriptor;
  bool has_descriptor = false;
  std::vector<ReplayMessage> messages;  // device -> host only, in file order
  std::vector<std::string> warnings;
};

// Loads *.hidrecord, *.events (needs `descriptor_path`, else every report is undecodable) or
// *.usbtrace.txt (protocol detected from the IN messages unless `protocol` is given: "xbox360",
// "xbox_one_gip", "switch_pro"). `descriptor_path` overrides a recording's own descriptor.
bool LoadReplayTrack(const std::string& path, const std::string& descriptor_path,
                     const std::string& protocol, ReplayTrack& out, std::string& error);

// Which libusb / Switch protocol a list of IN messages speaks: the one that decodes most of them
// as input or known messages. Empty when none does.
std::string DetectUsbProtocol(const std::vector<std::vector<uint8_t>>& in_messages);

}  // namespace posecast::input

namespace posecast::input {

// One `posecast hid replay --json` line (no newline) for a decoded (kOk) or undecodable
// (kError) report: {"t":…,"report_id":…,"usages":{…},"axes":{…},"hats":{…},"buttons":[…]} or
// {"t":…,"error":"…"}. `t` is the recorded time, or null when the recording has none.
std::string FormatReportJson(const ReplayMessage& message, DecodeStatus status,
                             const DecodedReport& report);
// The same as one human-readable line.
std::string FormatReportText(const ReplayMessage& message, DecodeStatus status,
                             const DecodedReport& report);

}  // namespace posecast::input
