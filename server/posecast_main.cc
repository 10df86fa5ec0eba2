// `posecast`: one command line (cli/command_line.h) with every subcommand (commands/commands.h).
#include <cstdio>

#include "server/commands/commands.h"

int main(int argc, char** argv) {
  using namespace posecast::cli;
  CommandLine cl("posecast", "", Usage{"posecast", "usage: posecast <command> [args]", 2});
  CLI::App& root = cl.app();
  AddInspect(cl, root);
  AddEval(cl, root);
  cl.Add(root, "version", "prints the version",
         Usage{"posecast version", "usage: posecast version"},
         [] {
           std::printf("posecast 0.1.0\n");
           return 0;
         })
      .allow_extras();  // as it always has
  AddGraph(cl, root);
  AddHid(cl, root);
  AddTake(cl, root);
  AddExportDefault(cl, root);
  AddDemo(cl, root);
  AddWatch(cl, root);
  AddSet(cl, root);
  AddFire(cl, root);
  AddPose(cl, root);
  AddHit(cl, root);
  // `posecast help` is `posecast --help`; not listed.
  cl.Add(root, "help", "", Usage{"posecast help", "usage: posecast help"},
         [&cl] {
           std::fputs(cl.Help(cl.app()).c_str(), stdout);
           return 0;
         })
      .allow_extras()
      ->group("");
  return cl.Run(argc, argv);
}
