#include "server/input/hid_descriptor.h"

#include <algorithm>
#include <cstdio>

namespace posecast::input {
namespace {

struct GlobalState {
  uint16_t usage_page = 0;
  int64_t logical_min = 0;
  int64_t logical_max = 0;
  uint32_t report_size = 0;
  uint32_t report_count = 0;
  uint8_t report_id = 0;
};

struct LocalState {
  std::vector<uint32_t> usages;
  bool has_min = false;
  bool has_max = false;
  uint32_t usage_min = 0;
  uint32_t usage_max = 0;
  bool truncated = false;  // more usages than the limit: the rest were dropped

  void Clear() { *this = LocalState{}; }
};

std::string Hex(uint32_t value) {
  char buffer[16];
  std::snprintf(buffer, sizeof buffer, "0x%02x", value);
  return buffer;
}

std::string At(size_t offset, const std::string& what) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "offset 0x%04zx: ", offset);
  return buffer + what;
}

// A 1- or 2-byte usage takes the current usage page; a 4-byte one carries its own page.
uint32_t FullUsage(uint32_t data, int size, uint16_t page) {
  return size == 4 ? data : MakeUsage(page, static_cast<uint16_t>(data));
}

}  // namespace

const HidReportInfo* HidDescriptor::FindReport(ReportType type, uint8_t id) const {
  for (const HidReportInfo& report : reports) {
    if (report.type == type && report.id == id) return &report;
  }
  return nullptr;
}

bool ParseHidDescriptor(std::span<const uint8_t> bytes, HidDescriptor& out, std::string& error,
                        const HidParseLimits& limits) {
  out = HidDescriptor{};
  GlobalState global;
  std::vector<GlobalState> stack;
  LocalState local;
  int depth = 0;
  size_t total_usages = 0;

  auto add_range = [&](size_t offset) {
    if (local.usage_min > local.usage_max) {
      out.warnings.push_back(At(offset, "Usage Minimum above Usage Maximum, range ignored"));
    } else {
      for (uint64_t u = local.usage_min; u <= local.usage_max; ++u) {
        if (local.usages.size() >= limits.max_usages_per_field) {
          local.truncated = true;
          break;
        }
        local.usages.push_back(static_cast<uint32_t>(u));
      }
    }
    local.has_min = local.has_max = false;
  };

  size_t pos = 0;
  while (pos < bytes.size()) {
    const size_t offset = pos;
    const uint8_t prefix = bytes[pos];
    if (prefix == 0xfe) {  // long item: FE size tag data...
      if (pos + 3 > bytes.size() || pos + 3 + bytes[pos + 1] > bytes.size()) {
        error = At(offset, "long item runs past the end of the descriptor");
        return false;
      }
      out.warnings.push_back(At(offset, "long item skipped"));
      pos += 3 + bytes[pos + 1];
      continue;
    }
    const int size = (prefix & 3) == 3 ? 4 : (prefix & 3);
    const int type = (prefix >> 2) & 3;
    const int tag = prefix >> 4;
    if (pos + 1 + size > bytes.size()) {
      error = At(offset, "item " + Hex(prefix) + " data runs past the end (" +
                             std::to_string(bytes.size()) + " bytes)");
      return false;
    }
    uint32_t udata = 0;
    for (int i = 0; i < size; ++i) udata |= static_cast<uint32_t>(bytes[pos + 1 + i]) << (8 * i);
    int64_t sdata = udata;
    if (size == 1) sdata = static_cast<int8_t>(udata);
    if (size == 2) sdata = static_cast<int16_t>(udata);
    if (size == 4) sdata = static_cast<int32_t>(udata);
    pos += 1 + size;

    if (type == 0) {  // Main
      switch (tag) {
        case 0x8:
        case 0x9:
        case 0xb: {
          if (local.has_min && local.has_max) add_range(offset);
          if (local.has_min != local.has_max) {
            out.warnings.push_back(At(offset, "Usage Minimum without Maximum (or reverse)"));
          }
          if (local.truncated) {
            out.warnings.push_back(At(
                offset, "usage list truncated at " + std::to_string(limits.max_usages_per_field)));
          }
          const ReportType report_type = tag == 0x8   ? ReportType::kInput
                                         : tag == 0x9 ? ReportType::kOutput
                                                      : ReportType::kFeature;
          const uint64_t bits = static_cast<uint64_t>(global.report_size) * global.report_count;
          HidReportInfo* report = nullptr;
          for (HidReportInfo& r : out.reports) {
            if (r.type == report_type && r.id == global.report_id) report = &r;
          }
          if (report == nullptr) {
            out.reports.push_back(HidReportInfo{report_type, global.report_id, 0});
            report = &out.reports.back();
          }
          if (report->size_bits + bits > limits.max_report_bits) {
            error = At(offset, "report " + Hex(global.report_id) + " exceeds " +
                                   std::to_string(limits.max_report_bits / 8) + " bytes");
            return false;
          }
          if (bits > 0) {
            if (out.fields.size() >= limits.max_fields) {
              error = At(offset, "more than " + std::to_string(limits.max_fields) + " fields");
              return false;
            }
            total_usages += local.usages.size();
            if (total_usages > limits.max_total_usages) {
              error = At(offset, "more than " + std::to_string(limits.max_total_usages) +
                                     " usages in the descriptor");
              return false;
            }
            HidField field;
            field.type = report_type;
            field.report_id = global.report_id;
            field.bit_offset = report->size_bits;
            field.bit_size = global.report_size;
            field.count = global.report_count;
            field.flags = udata;
            field.logical_min = global.logical_min;
            field.logical_max = global.logical_max;
            field.usages = std::move(local.usages);
            field.descriptor_offset = offset;
            out.fields.push_back(std::move(field));
          }
          report->size_bits += static_cast<uint32_t>(bits);
          local.Clear();
          break;
        }
        case 0xa: {  // Collection
          if (++depth > limits.max_collection_depth) {
            error = At(offset, "collections nested deeper than " +
                                   std::to_string(limits.max_collection_depth));
            return false;
          }
          if (depth == 1 && udata == 1 && !local.usages.empty()) {
            out.application_usages.push_back(local.usages.front());
          }
          local.Clear();
          break;
        }
        case 0xc:  // End Collection (SideWinder sends it with a data byte: accepted)
          if (size != 0) out.warnings.push_back(At(offset, "End Collection with data"));
          if (depth == 0) {
            out.warnings.push_back(At(offset, "End Collection without Collection"));
          } else {
            --depth;
          }
          local.Clear();
          break;
        default:
          out.warnings.push_back(
              At(offset, "unknown Main item tag " + std::to_string(tag) + " ignored"));
          local.Clear();
          break;
      }
    } else if (type == 1) {  // Global
      switch (tag) {
        case 0x0:
          global.usage_page = static_cast<uint16_t>(udata);
          break;
        case 0x1:
          global.logical_min = sdata;
          break;
        case 0x2:
          // Linux reads Logical Maximum unsigned when the minimum is not negative, so `25 ff`
          // after `15 00` means 255 as devices intend, while `15 81 25 7f` stays signed.
          global.logical_max = global.logical_min < 0 ? sdata : static_cast<int64_t>(udata);
          break;
        case 0x3:  // Physical Minimum / Maximum, Unit Exponent, Unit: informational here
        case 0x4:
        case 0x5:
        case 0x6:
          break;
        case 0x7:
          if (udata > 256) {
            error = At(offset, "Report Size " + std::to_string(udata) + " above 256 bits");
            return false;
          }
          global.report_size = udata;
          break;
        case 0x8:
          if (udata == 0 || udata > 255) {
            error = At(offset, "Report ID " + std::to_string(udata) + " outside 1..255");
            return false;
          }
          global.report_id = static_cast<uint8_t>(udata);
          out.uses_report_ids = true;
          break;
        case 0x9:
          if (udata > 65535) {
            error = At(offset, "Report Count " + std::to_string(udata) + " above 65535");
            return false;
          }
          global.report_count = udata;
          break;
        case 0xa:
          if (static_cast<int>(stack.size()) >= limits.max_push_depth) {
            error = At(offset, "Push nested deeper than " + std::to_string(limits.max_push_depth));
            return false;
          }
          stack.push_back(global);
          break;
        case 0xb:
          if (stack.empty()) {
            error = At(offset, "Pop without Push");
            return false;
          }
          global = stack.back();
          stack.pop_back();
          break;
        default:
          out.warnings.push_back(
              At(offset, "unknown Global item tag " + std::to_string(tag) + " ignored"));
          break;
      }
    } else if (type == 2) {  // Local
      switch (tag) {
        case 0x0:
          if (local.usages.size() < limits.max_usages_per_field) {
            local.usages.push_back(FullUsage(udata, size, global.usage_page));
          } else {
            local.truncated = true;
          }
          break;
        case 0x1:
          local.usage_min = FullUsage(udata, size, global.usage_page);
          local.has_min = true;
          if (local.has_max) add_range(offset);
          break;
        case 0x2:
          local.usage_max = FullUsage(udata, size, global.usage_page);
          local.has_max = true;
          if (local.has_min) add_range(offset);
          break;
        default:  // designators, strings, delimiters: not needed for decoding
          break;
      }
    } else {
      out.warnings.push_back(At(offset, "reserved item type ignored"));
    }
  }
  if (depth != 0) out.warnings.push_back("descriptor ends inside an open collection");
  return true;
}

}  // namespace posecast::input
