// Who may do what: the controller tokens a Hello is checked against (constant time). The
// daemon's first token is logged at start (`controller token: TOKEN`).
#pragma once

#include <string>
#include <vector>

namespace posecast::daemon {

class Admission {
 public:
  // `tokens` empty: one random token is drawn.
  explicit Admission(std::vector<std::string> tokens);
  bool IsControllerToken(const std::string& token) const;
  const std::string& first_token() const { return tokens_.front(); }

 private:
  std::vector<std::string> tokens_;
};

}  // namespace posecast::daemon
