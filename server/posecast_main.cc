// `posecast`: one dispatcher for every subcommand (see commands/commands.h).
#include <cstdio>
#include <string_view>
#include <vector>

#include "server/commands/commands.h"

namespace posecast::cli {
namespace {

int RunVersion(Args) {
  std::printf("posecast 0.1.0\n");
  return 0;
}

// {name, usage line, function}; one entry per subcommand.
constexpr Command kCommands[] = {
    Command{"inspect", "inspect FILE|default", RunInspect},
    Command{"eval", "eval FILE|default --clip NAME|INDEX --times T1,T2,... [--skin N] [--vertices]",
            RunEval},
    Command{"version", "version", RunVersion},
    Command{"graph",
            "graph check FILE | show default | run FILE|default --ticks N [--inputs F.jsonl] "
            "[--rig PATH] [--snapshot-at K --restore]",
            RunGraph},
    Command{"hid",
            "hid replay FILE [--descriptor F] [--json] [--realtime] | list | monitor [SELECTOR]",
            RunHid},
    Command{"take", "take export TAKE --out clip.glb [--name NAME] | replay TAKE [--json]", RunTake},
    Command{"export-default", "export-default OUT.glb", RunExportDefault},
    Command{"demo", "demo [--out FILE.glb]", RunDemo},
    Command{"watch", "watch HOST:PORT [--seconds S] [--encoding compact|raw] [--transport udp|tcp] [--json]", RunWatch},
    Command{"set", "set HOST:PORT ENTITY PARAM VALUE --token T", RunSet},
    Command{"fire", "fire HOST:PORT ENTITY TRIGGER --token T", RunFire},
};

void PrintUsage(std::FILE* out) {
  std::fprintf(out, "usage: posecast <command> [args]\n\ncommands:\n");
  for (const Command& c : kCommands) {
    std::fprintf(out, "  posecast %.*s\n", static_cast<int>(c.usage.size()), c.usage.data());
  }
}

}  // namespace
}  // namespace posecast::cli

int main(int argc, char** argv) {
  using namespace posecast::cli;
  if (argc < 2) {
    PrintUsage(stderr);
    return 2;
  }
  const std::string_view name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    PrintUsage(stdout);
    return 0;
  }
  std::vector<std::string_view> rest(argv + 2, argv + argc);
  for (const Command& c : kCommands) {
    if (c.name == name) return c.run(Args(rest));
  }
  std::fprintf(stderr, "posecast: unknown command '%s'\n", argv[1]);
  PrintUsage(stderr);
  return 2;
}
