// `posecast fire HOST:PORT ENTITY TRIGGER --token T`: fires a trigger parameter (e.g. `wave`).
#include <cstdio>
#include <string>

#include "server/commands/commands.h"
#include "server/commands/control.h"

namespace posecast::cli {

int RunFire(Args args) {
  ControlArgs control;
  if (!ParseControlArgs("fire", args, 3, &control)) {
    std::fprintf(stderr, "usage: posecast fire HOST:PORT ENTITY TRIGGER --token T\n");
    return 2;
  }
  return RunControl("fire", control, [&](client::Client& c, uint32_t id, std::string* error) {
    return c.FireTrigger(id, std::string(control.positional[2]), error);
  });
}

}  // namespace posecast::cli
