// Subcommands of the `posecast` tool. Each Add* function (in commands/<name>.cc) adds its
// command under `parent` (the tool's root, see posecast_main.cc) with its options, its usage
// and the action that runs it; a new command is one more Add* here and one line in main.
// Errors go to stderr; stdout carries only the command's output.
#pragma once

#include <string_view>

#include "client/cli/command_line.h"

namespace posecast::cli {

void AddInspect(CommandLine& cl, CLI::App& parent);        // inspect.cc
void AddEval(CommandLine& cl, CLI::App& parent);           // eval.cc
void AddGraph(CommandLine& cl, CLI::App& parent);          // graph.cc: check | show | run
void AddHid(CommandLine& cl, CLI::App& parent);            // hid.cc: replay | list | monitor
void AddTake(CommandLine& cl, CLI::App& parent);           // take.cc: export | replay
void AddExportDefault(CommandLine& cl, CLI::App& parent);  // export_default.cc
void AddDemo(CommandLine& cl, CLI::App& parent);           // demo.cc
// Daemon tools (posecastd, client/lib): watch.cc, set.cc, fire.cc, pose.cc.
void AddWatch(CommandLine& cl, CLI::App& parent);
void AddSet(CommandLine& cl, CLI::App& parent);
void AddFire(CommandLine& cl, CLI::App& parent);
void AddPose(CommandLine& cl, CLI::App& parent);
void AddHit(CommandLine& cl, CLI::App& parent);  // hit.cc

// Writes the default character's GLB to `path` (via a temporary file); false with a message on
// stderr when it cannot. export_default.cc, also used by demo.
bool WriteDefaultCharacter(std::string_view path);

}  // namespace posecast::cli
