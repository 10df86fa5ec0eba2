// `posecast fire HOST:PORT ENTITY TRIGGER --token T`: fires a trigger parameter (e.g. `wave`).
#include <cstdio>
#include <memory>
#include <string>

#include "server/commands/commands.h"
#include "server/commands/control.h"

namespace posecast::cli {

void AddFire(CommandLine& cl, CLI::App& parent) {
  struct FireArgs {
    ControlArgs control;
    std::string trigger;
  };
  auto a = std::make_shared<FireArgs>();
  CLI::App& cmd = cl.Add(
      parent, "fire", "fires an entity's trigger parameter, e.g. wave (needs the token)",
      Usage{"posecast fire", "usage: posecast fire HOST:PORT ENTITY TRIGGER --token T"}, [a] {
        return RunControl("fire", a->control,
                          [&](client::Client& c, uint32_t id, std::string* error) {
                            return c.FireTrigger(id, a->trigger, error);
                          });
      });
  AddControlArgs(cmd, &a->control);
  cmd.add_option("TRIGGER", a->trigger, "trigger parameter name")->required()->type_name("");
  AddTokenOption(cmd, &a->control);
}

}  // namespace posecast::cli
