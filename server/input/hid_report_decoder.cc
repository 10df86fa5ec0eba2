#include "server/input/hid_report_decoder.h"

#include <algorithm>
#include <map>

#include "server/input/hid_usages.h"

namespace posecast::input {

int64_t ExtractBits(std::span<const uint8_t> data, uint32_t bit_offset, uint32_t bit_size,
                    bool is_signed) {
  const uint32_t first = bit_offset / 8;
  const uint32_t last = (bit_offset + bit_size - 1) / 8;
  uint64_t window = 0;
  for (uint32_t b = first; b <= last; ++b) {
    window |= static_cast<uint64_t>(data[b]) << (8 * (b - first));
  }
  window >>= bit_offset % 8;
  const uint64_t mask = bit_size >= 64 ? ~0ull : ((1ull << bit_size) - 1);
  window &= mask;
  if (is_signed && bit_size < 64 && (window >> (bit_size - 1)) != 0) {
    window |= ~mask;  // sign-extend
  }
  return static_cast<int64_t>(window);
}

double NormaliseAxis(int64_t raw, int64_t min, int64_t max) {
  if (max <= min) return 0.0;
  const int64_t clamped = std::clamp(raw, min, max);
  const double t = static_cast<double>(clamped - min) / static_cast<double>(max - min);
  return 2.0 * t - 1.0;
}

int HatDirection(int64_t raw, int64_t min, int64_t max) {
  if (max < min || raw < min || raw > max) return -1;
  // Same rule as Linux hid-input: positions spread evenly over the logical range.
  return static_cast<int>((raw - min) * 8 / (max - min + 1));
}

std::unique_ptr<HidReportDecoder> HidReportDecoder::Create(const HidDescriptor& descriptor,
                                                           std::string& error) {
  auto decoder = std::unique_ptr<HidReportDecoder>(new HidReportDecoder());
  size_t total_controls = 0;
  decoder->uses_report_ids_ = descriptor.uses_report_ids;
  for (const HidReportInfo& info : descriptor.reports) {
    if (info.type != ReportType::kInput) continue;
    Report report;
    report.id = info.id;
    report.wire_bytes = info.WireBytes(descriptor.uses_report_ids);
    std::map<std::string, int> seen;  // base name -> occurrences, for _2, _3 suffixes
    auto unique_name = [&](std::string base) {
      const int n = ++seen[base];
      return n == 1 ? base : base + "_" + std::to_string(n);
    };
    auto note_button = [&](uint32_t usage) {
      const uint32_t number = UsageId(usage);
      if (number == 0) return;
      report.button_first =
          report.button_first == 0 ? number : std::min(report.button_first, number);
      report.button_last = std::max(report.button_last, number);
    };
    for (const HidField& field : descriptor.fields) {
      if (field.type != ReportType::kInput || field.report_id != info.id) continue;
      if (field.IsConstant()) continue;
      if (field.bit_size == 0 || field.bit_size > 32) {
        decoder->warnings_.push_back("report " + std::to_string(info.id) + ": field of " +
                                     std::to_string(field.bit_size) + " bits not decoded");
        continue;
      }
      const bool is_signed = field.IsSigned();
      total_controls += field.count;
      if (total_controls > kMaxControls) {
        error = "descriptor declares more than " + std::to_string(kMaxControls) + " input values";
        return nullptr;
      }
      if (field.IsVariable()) {
        for (uint32_t i = 0; i < field.count; ++i) {
          Control control;
          control.usage = field.VariableUsage(i);
          control.bit_offset = field.bit_offset + i * field.bit_size;
          control.bit_size = field.bit_size;
          control.is_signed = is_signed;
          control.logical_min = field.logical_min;
          control.logical_max = field.logical_max;
          if (IsButtonUsage(control.usage)) {
            control.kind = Kind::kButton;
            note_button(control.usage);
          } else {
            control.kind = field.IsRelative()           ? Kind::kValue
                           : IsHatUsage(control.usage)  ? Kind::kHat
                           : IsAxisUsage(control.usage) ? Kind::kAxis
                                                        : Kind::kValue;
            control.name = unique_name(UsageName(control.usage));
          }
          report.controls.push_back(std::move(control));
        }
      } else {
        ArrayField array;
        array.bit_offset = field.bit_offset;
        array.bit_size = field.bit_size;
        array.count = field.count;
        array.is_signed = is_signed;
        array.logical_min = field.logical_min;
        array.logical_max = field.logical_max;
        array.usages = field.usages;
        for (const uint32_t usage : array.usages) {
          array.names.push_back(UsageName(usage));
          if (IsButtonUsage(usage)) note_button(usage);
        }
        report.arrays.push_back(std::move(array));
      }
    }
    decoder->reports_.push_back(std::move(report));
  }
  if (decoder->reports_.empty()) {
    error = "descriptor declares no input report";
    return nullptr;
  }
  for (const Report& report : decoder->reports_) {
    size_t usages = 0, axes = 0, hats = 0, buttons = 0;
    for (const Control& c : report.controls) {
      if (c.kind == Kind::kButton) {
        ++buttons;
      } else {
        ++usages;
        axes += c.kind == Kind::kAxis;
        hats += c.kind == Kind::kHat;
      }
    }
    for (const ArrayField& a : report.arrays) {
      usages += a.count;
      buttons += a.count;
    }
    decoder->max_usages_ = std::max(decoder->max_usages_, usages);
    decoder->max_axes_ = std::max(decoder->max_axes_, axes);
    decoder->max_hats_ = std::max(decoder->max_hats_, hats);
    decoder->max_buttons_ = std::max(decoder->max_buttons_, buttons);
  }
  return decoder;
}

const HidReportDecoder::Report* HidReportDecoder::FindReport(uint8_t id) const {
  for (const Report& report : reports_) {
    if (report.id == id) return &report;
  }
  return nullptr;
}

void HidReportDecoder::Reserve(DecodedReport& out) const {
  out.usages.reserve(max_usages_);
  out.axes.reserve(max_axes_);
  out.hats.reserve(max_hats_);
  out.buttons.reserve(max_buttons_);
}

DecodeStatus HidReportDecoder::Decode(std::span<const uint8_t> bytes, DecodedReport& out) const {
  out.Clear();
  if (bytes.empty()) return out.Fail("empty report");
  const uint8_t id = uses_report_ids_ ? bytes[0] : 0;
  out.report_id = id;
  const Report* report = FindReport(id);
  if (report == nullptr) {
    return out.Fail("unknown input report id 0x%02x (%zu bytes)", id, bytes.size());
  }
  if (bytes.size() < report->wire_bytes) {
    return out.Fail("truncated report 0x%02x: %zu of %u bytes", id, bytes.size(),
                    report->wire_bytes);
  }
  const std::span<const uint8_t> data = bytes.subspan(uses_report_ids_ ? 1 : 0);
  out.button_first = report->button_first;
  out.button_last = report->button_last;
  for (const Control& c : report->controls) {
    const int64_t raw = ExtractBits(data, c.bit_offset, c.bit_size, c.is_signed);
    switch (c.kind) {
      case Kind::kButton:
        if (raw != 0 && UsageId(c.usage) != 0) out.PressButton(UsageId(c.usage));
        break;
      case Kind::kAxis:
        out.usages.push_back({c.name, c.usage, raw});
        if (c.logical_max > c.logical_min) {
          out.axes.push_back({c.name, c.usage, NormaliseAxis(raw, c.logical_min, c.logical_max)});
        }
        break;
      case Kind::kHat:
        out.usages.push_back({c.name, c.usage, raw});
        out.hats.push_back({c.name, HatDirection(raw, c.logical_min, c.logical_max)});
        break;
      case Kind::kValue:
        out.usages.push_back({c.name, c.usage, raw});
        break;
    }
  }
  for (const ArrayField& a : report->arrays) {
    for (uint32_t i = 0; i < a.count; ++i) {
      const int64_t raw = ExtractBits(data, a.bit_offset + i * a.bit_size, a.bit_size, a.is_signed);
      if (raw < a.logical_min || raw > a.logical_max) continue;  // nothing selected
      const uint64_t index = static_cast<uint64_t>(raw - a.logical_min);
      if (index >= a.usages.size()) continue;
      const uint32_t usage = a.usages[index];
      if (UsageId(usage) == 0) continue;  // "no control" (e.g. Button 0)
      if (IsButtonUsage(usage)) {
        out.PressButton(UsageId(usage));
      } else {
        out.usages.push_back({a.names[index], usage, 1});
      }
    }
  }
  return DecodeStatus::kOk;
}

}  // namespace posecast::input
