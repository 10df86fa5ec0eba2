// The command lines of posecast's programs (posecastd, posecast, posecast-view), parsed with
// CLI11. A program makes a CommandLine, adds its options to app() and its subcommands with Add,
// and returns Run(argc, argv) from main. The conventions live here, once:
//   - every command has --help (and -h): its help on stdout, exit 0;
//   - a usage error prints "LABEL: problem" and the command's synopsis on stderr and exits with
//     that command's usage status;
//   - an option given twice keeps the last value;
//   - a command's arguments are its own: a positional that happens to be another command's name
//     ("posecast fire HOST demo wave") is a positional, not that command.
// Checks CLI11 cannot make (a HOST:PORT, a duration) go in validators (cli/validators.h) or in
// the command's action, which reports through Fail() the same way.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <map>
#include <string>
#include <string_view>

namespace posecast::cli {

struct Usage {
  std::string label;     // prefixes messages: "posecastd", "posecast eval"
  std::string synopsis;  // the "usage: ..." line(s), shown by --help and after a usage error
  int status = 2;        // exit status of a usage error
};

// What a command does once its arguments parsed; returns the exit status.
using Action = std::function<int()>;

class CommandLine {
 public:
  // `description` is shown by --help under the synopsis (may be empty); `action` runs when no
  // subcommand is selected (none: a subcommand is required).
  CommandLine(std::string name, std::string description, Usage usage, Action action = {});
  CommandLine(const CommandLine&) = delete;  // the help formatter points back at it
  CommandLine& operator=(const CommandLine&) = delete;

  CLI::App& app() { return app_; }

  // A subcommand of `parent` (app() or another subcommand). `description` is one line.
  CLI::App& Add(CLI::App& parent, std::string name, std::string description, Usage usage,
                Action action = {});

  // Parses argv and runs the selected command's action; returns the process exit status.
  int Run(int argc, const char* const* argv);

  // A problem found after parsing: "LABEL: problem" and the synopsis on stderr; returns the
  // command's usage status.
  int Fail(const CLI::App& command, std::string_view problem) const;

  // The deepest command argv selected (valid during and after Run).
  const CLI::App& selected() const;

  // What --help prints for `command`: synopsis, description, arguments, subcommands, footer.
  std::string Help(const CLI::App& command) const;

 private:
  struct Command {
    Usage usage;
    Action action;
  };
  const Command& command(const CLI::App& app) const;

  CLI::App app_;
  std::map<const CLI::App*, Command> commands_;
};

}  // namespace posecast::cli
