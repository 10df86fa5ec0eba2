// Generic HID report-descriptor parser (HID 1.11 §6.2.2). Produces the report layouts per
// (type, report ID) and one HidField per Main item. Lenient where real devices are odd (End
// Collection with a data byte, trailing 0x00 items, unknown tags, long items, Logical Maximum
// written as unsigned), strict where a bad descriptor could make decoding unsafe (item data
// running past the end, Pop without Push, absurd sizes). Limits below keep fuzzed input cheap.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace posecast::input {

enum class ReportType : uint8_t { kInput = 0, kOutput = 1, kFeature = 2 };

// Extended usage: page in the high 16 bits, usage ID in the low 16 bits.
constexpr uint32_t MakeUsage(uint16_t page, uint16_t id) {
  return (static_cast<uint32_t>(page) << 16) | id;
}
constexpr uint16_t UsagePage(uint32_t usage) { return static_cast<uint16_t>(usage >> 16); }
constexpr uint16_t UsageId(uint32_t usage) { return static_cast<uint16_t>(usage & 0xffff); }

namespace usage_page {
constexpr uint16_t kGenericDesktop = 0x01;
constexpr uint16_t kSimulation = 0x02;
constexpr uint16_t kButton = 0x09;
constexpr uint16_t kConsumer = 0x0c;
}  // namespace usage_page

struct HidField {
  ReportType type = ReportType::kInput;
  uint8_t report_id = 0;
  uint32_t bit_offset = 0;  // from the first bit after the report ID byte
  uint32_t bit_size = 0;    // of one element
  uint32_t count = 0;       // elements
  uint32_t flags = 0;  // Main item data: bit0 constant, bit1 variable, bit2 relative, bit6 null
  int64_t logical_min = 0;
  int64_t logical_max = 0;
  // Declared usages, ranges expanded, in order. Variable fields: element i has
  // VariableUsage(i) (the last usage repeats, HID 1.11 §6.2.2.8). Array fields: the selectable
  // usages; element value v selects usages[v - logical_min].
  std::vector<uint32_t> usages;
  size_t descriptor_offset = 0;  // of the Main item, for messages

  bool IsConstant() const { return (flags & 0x01) != 0; }
  bool IsVariable() const { return (flags & 0x02) != 0; }
  bool IsRelative() const { return (flags & 0x04) != 0; }
  bool HasNullState() const { return (flags & 0x40) != 0; }
  bool IsSigned() const { return logical_min < 0; }
  uint32_t VariableUsage(uint32_t element) const {
    if (usages.empty()) return 0;
    return element < usages.size() ? usages[element] : usages.back();
  }
};

struct HidReportInfo {
  ReportType type = ReportType::kInput;
  uint8_t id = 0;
  uint32_t size_bits = 0;  // data bits after the report ID byte
  // Bytes on the wire as hid_read() returns them, including the report ID byte if IDs are used.
  uint32_t WireBytes(bool uses_report_ids) const {
    return (size_bits + 7) / 8 + (uses_report_ids ? 1u : 0u);
  }
};

struct HidDescriptor {
  bool uses_report_ids = false;
  std::vector<HidField> fields;
  std::vector<HidReportInfo> reports;        // in order of first appearance
  std::vector<uint32_t> application_usages;  // usages of top-level Application collections
  std::vector<std::string> warnings;         // odd but accepted encodings

  const HidReportInfo* FindReport(ReportType type, uint8_t id) const;
};

struct HidParseLimits {
  size_t max_fields = 4096;
  size_t max_usages_per_field = 4096;
  size_t max_total_usages = 65536;
  uint32_t max_report_bits = 65535 * 8;
  int max_collection_depth = 64;
  int max_push_depth = 16;
};

// Parses a report descriptor. False with a message naming the byte offset on failure.
bool ParseHidDescriptor(std::span<const uint8_t> bytes, HidDescriptor& out, std::string& error,
                        const HidParseLimits& limits = {});

}  // namespace posecast::input
