#include "server/vmc/source_filter.h"

#include <arpa/inet.h>

#include <algorithm>
#include <cstring>

namespace posecast::vmc {

bool SourceAddress::Parse(std::string_view text, SourceAddress* out) {
  if (text.empty() || text.size() > 45) return false;
  const std::string s(text);
  uint8_t buf[16];
  if (inet_pton(AF_INET, s.c_str(), buf) == 1) {
    *out = FromV4(buf);
    return true;
  }
  if (inet_pton(AF_INET6, s.c_str(), buf) == 1) {
    *out = FromV6(buf);
    return true;
  }
  return false;
}

SourceAddress SourceAddress::FromV4(const uint8_t bytes[4]) {
  SourceAddress a;
  std::memcpy(a.bytes.data(), bytes, 4);
  return a;
}

SourceAddress SourceAddress::FromV6(const uint8_t bytes[16]) {
  static constexpr uint8_t kMapped[12] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff};
  if (std::memcmp(bytes, kMapped, 12) == 0) return FromV4(bytes + 12);
  SourceAddress a;
  a.v6 = true;
  std::memcpy(a.bytes.data(), bytes, 16);
  return a;
}

bool SourceAddress::loopback() const {
  if (!v6) return bytes[0] == 127;
  for (size_t i = 0; i < 15; ++i) {
    if (bytes[i] != 0) return false;
  }
  return bytes[15] == 1;
}

std::string SourceAddress::ToString() const {
  char text[INET6_ADDRSTRLEN] = {};
  inet_ntop(v6 ? AF_INET6 : AF_INET, bytes.data(), text, sizeof text);
  return text;
}

bool SourceFilter::Allows(const SourceAddress& from) const {
  if (allowed_.empty()) return from.loopback();
  return std::find(allowed_.begin(), allowed_.end(), from) != allowed_.end();
}

}  // namespace posecast::vmc
