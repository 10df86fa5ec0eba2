// Descriptor-driven decoder for HID input reports: raw logical values per usage, axes
// normalised to -1..1 around the middle of the logical range, hats 0..7 (0 = up, clockwise) or
// null outside the logical range (whether or not the Null flag is set, as Linux does), pressed
// Button-page usages. Padding (constant fields) is skipped; fields wider than 32 bits are not
// decoded. Reports shorter than declared are errors (nothing partial is returned), longer ones
// are accepted (extra bytes ignored), unknown report IDs are errors.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "server/input/hid_descriptor.h"
#include "server/input/report_decoder.h"

namespace posecast::input {

class HidReportDecoder final : public ReportDecoder {
 public:
  enum class Kind : uint8_t { kAxis, kHat, kButton, kValue };
  static constexpr size_t kMaxControls = 8192;

  struct Control {
    std::string name;  // unique within its report: repeated usages get _2, _3, ...
    uint32_t usage = 0;
    Kind kind = Kind::kValue;
    uint32_t bit_offset = 0;
    uint32_t bit_size = 0;
    bool is_signed = false;
    int64_t logical_min = 0;
    int64_t logical_max = 0;
  };

  struct ArrayField {
    uint32_t bit_offset = 0;
    uint32_t bit_size = 0;
    uint32_t count = 0;
    bool is_signed = false;
    int64_t logical_min = 0;
    int64_t logical_max = 0;
    std::vector<uint32_t> usages;
    std::vector<std::string> names;  // per usage
  };

  struct Report {
    uint8_t id = 0;
    uint32_t wire_bytes = 0;  // including the report ID byte when IDs are used
    std::vector<Control> controls;
    std::vector<ArrayField> arrays;
    uint32_t button_first = 0;
    uint32_t button_last = 0;
  };

  // Builds the decoder for the descriptor's input reports. Fails when the descriptor has no
  // input report, or more than kMaxControls input values (no real device comes close).
  static std::unique_ptr<HidReportDecoder> Create(const HidDescriptor& descriptor,
                                                  std::string& error);

  std::string_view protocol() const override { return "hid"; }
  void Reserve(DecodedReport& out) const override;
  DecodeStatus Decode(std::span<const uint8_t> report, DecodedReport& out) const override;

  bool uses_report_ids() const { return uses_report_ids_; }
  const std::vector<Report>& reports() const { return reports_; }
  const Report* FindReport(uint8_t id) const;
  const std::vector<std::string>& warnings() const { return warnings_; }

 private:
  bool uses_report_ids_ = false;
  std::vector<Report> reports_;
  std::vector<std::string> warnings_;
  size_t max_usages_ = 0, max_axes_ = 0, max_hats_ = 0, max_buttons_ = 0;
};

// Reads `bit_size` (1..32) bits at `bit_offset` LSB-first from `data`; the caller guarantees the
// bits lie inside `data`. Sign-extends when `is_signed`.
int64_t ExtractBits(std::span<const uint8_t> data, uint32_t bit_offset, uint32_t bit_size,
                    bool is_signed);

// -1..1 around the middle of [min, max]; values outside are clamped. 0 when max <= min.
double NormaliseAxis(int64_t raw, int64_t min, int64_t max);

// 0 = up, clockwise to 7; -1 when raw is outside [min, max] (the null state).
int HatDirection(int64_t raw, int64_t min, int64_t max);

}  // namespace posecast::input
