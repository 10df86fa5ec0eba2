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

int RunHid(Args args);  // commands/hid.cc
int RunTake(Args args);  // commands/take.cc: take export | replay

// export_default.cc: `posecast export-default OUT.glb`.
int RunExportDefault(Args args);
// Writes the default character's GLB to `path` (via a temporary file); false with a message on
// stderr when it cannot.
bool WriteDefaultCharacter(std::string_view path);
// demo.cc: `posecast demo [--out FILE.glb]`, the main job until the daemon exists.
int RunDemo(Args args);

// inspect.cc: `posecast inspect FILE|default`.
int RunInspect(Args args);
// eval.cc: `posecast eval FILE|default --clip NAME|INDEX --times T1,T2,... [--skin N] [--vertices]`.
int RunEval(Args args);

// graph.cc: `posecast graph check|show|run` (animation graphs, anim/graph/).
int RunGraph(Args args);

// watch.cc / set.cc / fire.cc: daemon tools (posecastd, client/lib).
int RunWatch(Args args);
int RunSet(Args args);
int RunFire(Args args);

}  // namespace posecast::cli
