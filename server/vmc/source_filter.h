// Who may drive an entity over VMC. The protocol has no authentication, so a receiver accepts
// datagrams only from the configured source addresses, and from loopback only when none are
// configured. Addresses are compared as bytes (IPv4-mapped IPv6 counts as its IPv4 address).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace posecast::vmc {

struct SourceAddress {
  bool v6 = false;
  std::array<uint8_t, 16> bytes{};  // IPv4 in the first 4
  // From an IP literal ("127.0.0.1", "::1", "192.168.1.20"); false for anything else.
  static bool Parse(std::string_view text, SourceAddress* out);
  // From socket bytes (IPv4-mapped IPv6 becomes IPv4).
  static SourceAddress FromV4(const uint8_t bytes[4]);
  static SourceAddress FromV6(const uint8_t bytes[16]);
  bool loopback() const;  // 127.0.0.0/8 or ::1
  std::string ToString() const;
  bool operator==(const SourceAddress& o) const { return v6 == o.v6 && bytes == o.bytes; }
};

class SourceFilter {
 public:
  SourceFilter() = default;  // loopback only
  explicit SourceFilter(std::vector<SourceAddress> allowed) : allowed_(std::move(allowed)) {}
  bool Allows(const SourceAddress& from) const;

 private:
  std::vector<SourceAddress> allowed_;
};

}  // namespace posecast::vmc
