#include "server/daemon/admission.h"

#include <random>

namespace posecast::daemon {

namespace {
std::string RandomToken() {
  std::random_device device;
  static const char* kDigits = "0123456789abcdef";
  std::string token;
  for (int i = 0; i < 32; ++i) token.push_back(kDigits[device() & 15u]);
  return token;
}
}  // namespace

Admission::Admission(std::vector<std::string> tokens) : tokens_(std::move(tokens)) {
  if (tokens_.empty()) tokens_.push_back(RandomToken());
}

bool Admission::IsControllerToken(const std::string& token) const {
  for (const std::string& t : tokens_) {
    if (t.size() != token.size()) continue;
    unsigned char diff = 0;  // constant time for equal lengths
    for (size_t i = 0; i < t.size(); ++i) diff |= static_cast<unsigned char>(t[i] ^ token[i]);
    if (diff == 0) return true;
  }
  return false;
}

}  // namespace posecast::daemon
