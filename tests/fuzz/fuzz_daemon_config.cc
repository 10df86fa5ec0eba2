// posecastd's text inputs on arbitrary bytes: the TOML config parser (every problem reported,
// never a throw or crash), the state-file parser, and the duration / HOST:PORT parsers. Stages
// (fuzz_reach.h): "config", "state", "duration", "host_port" (the input parsed as that).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "server/daemon/config.h"
#include "server/daemon/state_store.h"
#include "tests/fuzz/fuzz_reach.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  posecast::daemon::ConfigResult result =
      posecast::daemon::ParseConfig(text, "fuzz.toml", "/nonexistent");
  // Either a config or at least one problem, never both.
  if (result.config.has_value() == !result.problems.empty()) __builtin_trap();
  if (result.config) posecast::fuzzing::Reached("config");
  std::string error;
  if (posecast::daemon::ParseState(text, &error)) {
    posecast::fuzzing::Reached("state");
  } else if (error.empty()) {
    __builtin_trap();
  }
  int64_t ns = 0;
  if (posecast::daemon::ParseDuration(text, &ns)) {
    if (ns <= 0) __builtin_trap();
    posecast::fuzzing::Reached("duration");
  }
  posecast::daemon::HostPort hp;
  if (posecast::daemon::ParseHostPort(text, &hp)) posecast::fuzzing::Reached("host_port");
  return 0;
}
