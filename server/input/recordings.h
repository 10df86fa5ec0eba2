// Readers for recorded controller data (formats described in ../shared/hid/README.md):
//   *.desc.hex      one report descriptor as hex text, '#' comments
//   *.hidrecord     hid-tools hid-recorder text: R: descriptor, N: name, I: bus vid pid, E: reports
//   *.events        only E: lines (decode with a separately given descriptor)
//   *.usbtrace.txt  "IN <hex>" / "OUT <hex>" USB interrupt transfers, '#' comments
// Every reader reports the first problem with its line number; nothing here throws.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace posecast::input {

// Parses whitespace-separated hex bytes ("05 01 a1", "0x05", "05,01" are all accepted).
// Returns false and sets `error` on a token that is not one byte of hex.
bool ParseHexBytes(std::string_view text, std::vector<uint8_t>& out, std::string& error);

// A *.desc.hex file's text: comment lines skipped, every other token one hex byte.
bool ParseDescriptorHex(std::string_view text, std::vector<uint8_t>& out, std::string& error);

struct RecordedReport {
  std::string time_text;  // exactly as written ("000002.097465"), for output
  double time = 0.0;      // seconds
  std::vector<uint8_t> bytes;
  int line = 0;
  std::string label;                  // the nearest preceding plain comment, e.g. "SHARE button"
  std::optional<std::string> expect;  // the "# expect: ..." line for this report, if any
};

struct HidRecording {
  std::vector<uint8_t> descriptor;  // empty for *.events
  bool has_descriptor = false;
  std::string name;
  std::optional<uint16_t> bus, vendor_id, product_id;
  std::vector<RecordedReport> reports;
  std::vector<std::string> warnings;  // recoverable problems, e.g. "E: length 10 but 9 bytes"
};

// Parses *.hidrecord and *.events text. A malformed E: line is kept as a report (so replays
// keep one output line per report) with its bytes as parsed and a warning; a malformed R: or I:
// line is an error.
bool ParseHidRecording(std::string_view text, HidRecording& out, std::string& error);

struct UsbTransfer {
  bool in = true;  // device -> host
  std::vector<uint8_t> bytes;
  int line = 0;
  std::string comment;  // text after '#' on the same line
};

bool ParseUsbTrace(std::string_view text, std::vector<UsbTransfer>& out, std::string& error);

// Reads a whole file; false with a message naming the path on failure.
bool ReadTextFile(const std::string& path, std::string& out, std::string& error);

// A descriptor given on the command line or found in sysfs: hex text (*.desc.hex), a hidrecord
// (its R: line) or the raw binary bytes (sysfs report_descriptor).
bool LoadDescriptorFile(const std::string& path, std::vector<uint8_t>& out, std::string& error);

}  // namespace posecast::input
