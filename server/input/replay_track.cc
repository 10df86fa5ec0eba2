#include "server/input/replay_track.h"

#include "server/input/recordings.h"

namespace posecast::input {
namespace {

bool EndsWith(const std::string& s, std::string_view suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string StripLeadingZeros(const std::string& text) {
  size_t i = 0;
  while (i + 1 < text.size() && text[i] == '0' && text[i + 1] != '.') ++i;
  return text.substr(i);
}

bool SetProtocol(const std::string& name, DeviceInfo& device) {
  if (name == "xbox360") {
    device.protocol = DeviceProtocol::kXbox360;
  } else if (name == "xbox_one_gip") {
    device.protocol = DeviceProtocol::kXboxOneGip;
  } else if (name == "switch_pro") {
    device.protocol = DeviceProtocol::kHid;
    device.vendor_id = 0x057e;
    device.product_id = 0x2009;
    device.bus = DeviceBus::kUsb;
  } else {
    return false;
  }
  return true;
}

}  // namespace

std::string DetectUsbProtocol(const std::vector<std::vector<uint8_t>>& in_messages) {
  const Xbox360Decoder xbox360;
  const XboxOneGipDecoder gip;
  const SwitchProDecoder switch_pro;
  const ReportDecoder* decoders[] = {&xbox360, &gip, &switch_pro};
  const char* names[] = {"xbox360", "xbox_one_gip", "switch_pro"};
  int best = -1, best_score = 0;
  DecodedReport report;
  for (int d = 0; d < 3; ++d) {
    int score = 0;
    for (const auto& message : in_messages) {
      const DecodeStatus status = decoders[d]->Decode(message, report);
      score += status == DecodeStatus::kOk ? 2 : status == DecodeStatus::kNotInput ? 1 : 0;
    }
    if (score > best_score) {
      best = d;
      best_score = score;
    }
  }
  return best < 0 ? std::string() : names[best];
}

bool LoadReplayTrack(const std::string& path, const std::string& descriptor_path,
                     const std::string& protocol, ReplayTrack& out, std::string& error) {
  out = ReplayTrack{};
  out.device.path = path;
  out.device.backend = "replay";
  std::string text;
  if (!ReadTextFile(path, text, error)) return false;
  const bool usbtrace = EndsWith(path, ".usbtrace.txt") ||
                        (!EndsWith(path, ".hidrecord") && !EndsWith(path, ".events") &&
                         (text.starts_with("IN ") || text.find("\nIN ") != std::string::npos));
  if (usbtrace) {
    std::vector<UsbTransfer> transfers;
    if (!ParseUsbTrace(text, transfers, error)) {
      error = path + ": " + error;
      return false;
    }
    std::vector<std::vector<uint8_t>> in;
    for (UsbTransfer& t : transfers) {
      if (!t.in) continue;
      in.push_back(t.bytes);
      out.messages.push_back(ReplayMessage{std::nullopt, "", std::move(t.bytes), t.line});
    }
    const std::string chosen = protocol.empty() ? DetectUsbProtocol(in) : protocol;
    if (chosen.empty()) {
      out.warnings.push_back(path + ": no IN message matches a known protocol");
    } else if (!SetProtocol(chosen, out.device)) {
      error = "unknown protocol '" + chosen + "' (xbox360, xbox_one_gip, switch_pro)";
      return false;
    }
    out.device.product = chosen;
    return true;
  }
  HidRecording recording;
  if (!ParseHidRecording(text, recording, error)) {
    error = path + ": " + error;
    return false;
  }
  for (const std::string& w : recording.warnings) out.warnings.push_back(path + ": " + w);
  out.device.product = recording.name;
  if (recording.vendor_id) out.device.vendor_id = *recording.vendor_id;
  if (recording.product_id) out.device.product_id = *recording.product_id;
  if (recording.bus) {
    out.device.bus = *recording.bus == 3   ? DeviceBus::kUsb
                     : *recording.bus == 5 ? DeviceBus::kBluetooth
                                           : DeviceBus::kUnknown;
  }
  if (!protocol.empty() && !SetProtocol(protocol, out.device)) {
    error = "unknown protocol '" + protocol + "' (xbox360, xbox_one_gip, switch_pro)";
    return false;
  }
  if (!descriptor_path.empty()) {
    if (!LoadDescriptorFile(descriptor_path, out.descriptor, error)) return false;
    out.has_descriptor = true;
  } else if (recording.has_descriptor) {
    out.descriptor = std::move(recording.descriptor);
    out.has_descriptor = true;
  }
  for (RecordedReport& r : recording.reports) {
    out.messages.push_back(
        ReplayMessage{r.time, StripLeadingZeros(r.time_text), std::move(r.bytes), r.line});
  }
  return true;
}

}  // namespace posecast::input

#include <cstdio>

namespace posecast::input {
namespace {

void AppendJsonString(std::string& out, std::string_view s) {
  out += '"';
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buffer[8];
      std::snprintf(buffer, sizeof buffer, "\\u%04x", c);
      out += buffer;
    } else {
      out += c;
    }
  }
  out += '"';
}

std::string TimeJson(const ReplayMessage& m) {
  if (!m.time) return "null";
  bool plain = !m.time_text.empty() && m.time_text.front() != '.' && m.time_text.back() != '.';
  int dots = 0;
  for (const char c : m.time_text) {
    dots += c == '.';
    plain = plain && ((c >= '0' && c <= '9') || c == '.');
  }
  if (plain && dots <= 1) return m.time_text;
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6f", *m.time);
  return buffer;
}

std::string Number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.9g", v);
  return buffer;
}

}  // namespace

std::string FormatReportJson(const ReplayMessage& message, DecodeStatus status,
                             const DecodedReport& report) {
  std::string out = "{\"t\":" + TimeJson(message);
  if (status != DecodeStatus::kOk) {
    out += ",\"error\":";
    AppendJsonString(out, report.message());
    return out + "}";
  }
  out += ",\"report_id\":" + std::to_string(report.report_id) + ",\"usages\":{";
  for (size_t i = 0; i < report.usages.size(); ++i) {
    if (i) out += ',';
    AppendJsonString(out, report.usages[i].name);
    out += ':' + std::to_string(report.usages[i].raw);
  }
  out += "},\"axes\":{";
  for (size_t i = 0; i < report.axes.size(); ++i) {
    if (i) out += ',';
    AppendJsonString(out, report.axes[i].name);
    out += ':' + Number(report.axes[i].value);
  }
  out += "},\"hats\":{";
  for (size_t i = 0; i < report.hats.size(); ++i) {
    if (i) out += ',';
    AppendJsonString(out, report.hats[i].name);
    out += ':';
    out += report.hats[i].direction < 0 ? "null" : std::to_string(report.hats[i].direction);
  }
  out += "},\"buttons\":[";
  for (size_t i = 0; i < report.buttons.size(); ++i) {
    if (i) out += ',';
    out += std::to_string(report.buttons[i]);
  }
  return out + "]}";
}

std::string FormatReportText(const ReplayMessage& message, DecodeStatus status,
                             const DecodedReport& report) {
  std::string out = "t=" + TimeJson(message);
  if (status != DecodeStatus::kOk) return out + " error: " + std::string(report.message());
  char id[8];
  std::snprintf(id, sizeof id, "0x%02x", report.report_id);
  out += " id=" + std::string(id);
  for (const UsageValue& u : report.usages) {
    out += ' ' + std::string(u.name) + '=' + std::to_string(u.raw);
    for (const AxisValue& a : report.axes) {
      if (a.name == u.name) {
        char buffer[24];
        std::snprintf(buffer, sizeof buffer, "(%+.3f)", a.value);
        out += buffer;
      }
    }
  }
  for (const HatValue& h : report.hats) {
    out += ' ' + std::string(h.name) + ':' +
           (h.direction < 0 ? std::string("null") : std::to_string(h.direction));
  }
  out += " buttons=[";
  for (size_t i = 0; i < report.buttons.size(); ++i) {
    out += (i ? "," : "") + std::to_string(report.buttons[i]);
  }
  return out + "]";
}

}  // namespace posecast::input
