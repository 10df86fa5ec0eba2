#include "server/input/recordings.h"

#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <iterator>

namespace posecast::input {
namespace {

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == ','; }

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsSpace(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsSpace(s.back())) s.remove_suffix(1);
  return s;
}

// Splits `text` into lines without copying; handles \n and \r\n.
template <typename Fn>
bool ForEachLine(std::string_view text, Fn&& fn) {
  int number = 0;
  while (!text.empty()) {
    const size_t end = text.find('\n');
    std::string_view line = text.substr(0, end);
    text = end == std::string_view::npos ? std::string_view() : text.substr(end + 1);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (!fn(line, ++number)) return false;
  }
  return true;
}

bool ParseHexByte(std::string_view token, uint8_t& out) {
  if (token.size() > 2 && token[0] == '0' && (token[1] == 'x' || token[1] == 'X')) {
    token.remove_prefix(2);
  }
  if (token.empty() || token.size() > 2) return false;
  unsigned value = 0;
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value, 16);
  if (ec != std::errc() || ptr != token.data() + token.size()) return false;
  out = static_cast<uint8_t>(value);
  return true;
}

std::string_view NextToken(std::string_view& s) {
  while (!s.empty() && IsSpace(s.front())) s.remove_prefix(1);
  size_t n = 0;
  while (n < s.size() && !IsSpace(s[n])) ++n;
  std::string_view token = s.substr(0, n);
  s.remove_prefix(n);
  return token;
}

bool ParseUnsigned(std::string_view token, int base, unsigned long& out) {
  if (token.empty()) return false;
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), out, base);
  return ec == std::errc() && ptr == token.data() + token.size();
}

std::string LineError(int line, const std::string& what) {
  return "line " + std::to_string(line) + ": " + what;
}

}  // namespace

bool ParseHexBytes(std::string_view text, std::vector<uint8_t>& out, std::string& error) {
  for (std::string_view token = NextToken(text); !token.empty(); token = NextToken(text)) {
    uint8_t byte = 0;
    if (!ParseHexByte(token, byte)) {
      error = "'" + std::string(token.substr(0, 16)) + "' is not a hex byte";
      return false;
    }
    out.push_back(byte);
  }
  return true;
}

bool ParseDescriptorHex(std::string_view text, std::vector<uint8_t>& out, std::string& error) {
  out.clear();
  return ForEachLine(text, [&](std::string_view line, int number) {
    const size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    std::string what;
    if (!ParseHexBytes(line, out, what)) {
      error = LineError(number, what);
      return false;
    }
    return true;
  });
}

bool ParseHidRecording(std::string_view text, HidRecording& out, std::string& error) {
  out = HidRecording{};
  std::string pending_label;
  std::optional<std::string> pending_expect;
  return ForEachLine(text, [&](std::string_view raw_line, int number) {
    const std::string_view line = Trim(raw_line);
    if (line.empty()) return true;
    if (line.front() == '#') {
      std::string_view comment = Trim(line.substr(1));
      if (comment.starts_with("expect:")) {
        pending_expect = std::string(Trim(comment.substr(7)));
      } else {
        pending_label = std::string(comment);
      }
      return true;
    }
    if (line.size() < 2 || line[1] != ':') {
      error = LineError(number, "expected 'X: ...' (R:, N:, I:, E:, D:, P:)");
      return false;
    }
    const char kind = line[0];
    std::string_view rest = Trim(line.substr(2));
    switch (kind) {
      case 'R': {
        unsigned long length = 0;
        if (!ParseUnsigned(NextToken(rest), 10, length)) {
          error = LineError(number, "R: needs the descriptor length first");
          return false;
        }
        std::vector<uint8_t> bytes;
        std::string what;
        if (!ParseHexBytes(rest, bytes, what)) {
          error = LineError(number, "R: " + what);
          return false;
        }
        if (bytes.size() != length) {
          out.warnings.push_back(LineError(number, "R: declares " + std::to_string(length) +
                                                       " bytes but holds " +
                                                       std::to_string(bytes.size())));
        }
        out.descriptor = std::move(bytes);
        out.has_descriptor = true;
        return true;
      }
      case 'N':
        out.name = std::string(rest);
        return true;
      case 'I': {
        unsigned long bus = 0, vid = 0, pid = 0;
        if (!ParseUnsigned(NextToken(rest), 16, bus) || !ParseUnsigned(NextToken(rest), 16, vid) ||
            !ParseUnsigned(NextToken(rest), 16, pid) || bus > 0xffff || vid > 0xffff ||
            pid > 0xffff) {
          error = LineError(number, "I: needs '<bus> <vid> <pid>' in hex");
          return false;
        }
        out.bus = static_cast<uint16_t>(bus);
        out.vendor_id = static_cast<uint16_t>(vid);
        out.product_id = static_cast<uint16_t>(pid);
        return true;
      }
      case 'E': {
        RecordedReport report;
        report.line = number;
        report.label = std::move(pending_label);
        report.expect = std::move(pending_expect);
        pending_label.clear();
        pending_expect.reset();
        report.time_text = std::string(NextToken(rest));
        const char* begin = report.time_text.data();
        const char* end = begin + report.time_text.size();
        const auto [ptr, ec] = std::from_chars(begin, end, report.time);
        if (ec != std::errc() || ptr != end || report.time_text.empty()) {
          out.warnings.push_back(LineError(number, "E: bad timestamp '" + report.time_text + "'"));
          report.time = 0.0;
        }
        unsigned long length = 0;
        if (!ParseUnsigned(NextToken(rest), 10, length)) {
          out.warnings.push_back(LineError(number, "E: missing report length"));
        }
        std::string what;
        if (!ParseHexBytes(rest, report.bytes, what)) {
          out.warnings.push_back(LineError(number, "E: " + what));
        } else if (report.bytes.size() != length) {
          out.warnings.push_back(LineError(number, "E: declares " + std::to_string(length) +
                                                       " bytes but holds " +
                                                       std::to_string(report.bytes.size())));
        }
        out.reports.push_back(std::move(report));
        return true;
      }
      case 'D':  // device number in multi-device recordings
      case 'P':  // physical path
      case 'S':  // hid-recorder version / misc
        return true;
      default:
        out.warnings.push_back(
            LineError(number, std::string("unknown line kind '") + kind + ":', ignored"));
        return true;
    }
  });
}

bool ParseUsbTrace(std::string_view text, std::vector<UsbTransfer>& out, std::string& error) {
  out.clear();
  return ForEachLine(text, [&](std::string_view line, int number) {
    std::string comment;
    const size_t hash = line.find('#');
    if (hash != std::string_view::npos) {
      comment = std::string(Trim(line.substr(hash + 1)));
      line = line.substr(0, hash);
    }
    line = Trim(line);
    if (line.empty()) return true;
    UsbTransfer transfer;
    transfer.line = number;
    transfer.comment = std::move(comment);
    std::string_view rest = line;
    const std::string_view direction = NextToken(rest);
    if (direction == "IN") {
      transfer.in = true;
    } else if (direction == "OUT") {
      transfer.in = false;
    } else {
      error = LineError(number,
                        "expected IN or OUT, got '" + std::string(direction.substr(0, 16)) + "'");
      return false;
    }
    std::string what;
    if (!ParseHexBytes(rest, transfer.bytes, what)) {
      error = LineError(number, what);
      return false;
    }
    out.push_back(std::move(transfer));
    return true;
  });
}

bool ReadTextFile(const std::string& path, std::string& out, std::string& error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = "cannot open " + path + ": " + std::strerror(errno);
    return false;
  }
  out.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  if (in.bad()) {
    error = "cannot read " + path;
    return false;
  }
  return true;
}

bool LoadDescriptorFile(const std::string& path, std::vector<uint8_t>& out, std::string& error) {
  std::string text;
  if (!ReadTextFile(path, text, error)) return false;
  // Binary sysfs dumps start with an item prefix such as 0x05 (Usage Page); text files do not
  // contain control bytes other than whitespace.
  bool binary = false;
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if ((u < 0x20 && c != '\n' && c != '\r' && c != '\t') || u >= 0x7f) {
      binary = true;
      break;
    }
  }
  if (binary) {
    out.assign(text.begin(), text.end());
    return true;
  }
  if (text.starts_with("R:") || text.find("\nR:") != std::string::npos) {
    HidRecording recording;
    if (!ParseHidRecording(text, recording, error)) {
      error = path + ": " + error;
      return false;
    }
    if (!recording.has_descriptor) {
      error = path + ": no R: line";
      return false;
    }
    out = std::move(recording.descriptor);
    return true;
  }
  if (!ParseDescriptorHex(text, out, error)) {
    error = path + ": " + error;
    return false;
  }
  if (out.empty()) {
    error = path + ": no descriptor bytes";
    return false;
  }
  return true;
}

}  // namespace posecast::input
