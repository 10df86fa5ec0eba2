// Subcommands of the `posecast` tool. Each takes the arguments after its own name and returns
// the process exit status. Errors go to stderr; stdout carries only the command's output.
#pragma once

#include <span>
#include <string_view>

namespace posecast::cli {

using Args = std::span<const std::string_view>;

struct Command {
  std::string_view name;
  std::string_view usage;  // one line, shown by `posecast --help`
  int (*run)(Args args);
};

// The table lives in posecast_main.cc; each entry's function lives in commands/<name>.cc.

}  // namespace posecast::cli
