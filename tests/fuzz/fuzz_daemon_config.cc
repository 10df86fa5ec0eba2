// posecastd's text inputs on arbitrary bytes: the TOML config parser (every problem reported,
// never a throw or crash), the state-file parser, and the duration / HOST:PORT parsers.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "server/daemon/config.h"
#include "server/daemon/state_store.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  posecast::daemon::ConfigResult result =
      posecast::daemon::ParseConfig(text, "fuzz.toml", "/nonexistent");
  // Either a config or at least one problem, never both.
  if (result.config.has_value() == !result.problems.empty()) __builtin_trap();
  std::string error;
  if (!posecast::daemon::ParseState(text, &error) && error.empty()) __builtin_trap();
  int64_t ns = 0;
  if (posecast::daemon::ParseDuration(text, &ns) && ns <= 0) __builtin_trap();
  posecast::daemon::HostPort hp;
  posecast::daemon::ParseHostPort(text, &hp);
  return 0;
}
