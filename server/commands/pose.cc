// `posecast pose HOST:PORT ENTITY [--tick T] [--joints a,b,...] [--token T]`: the entity's pose
// at a past tick (or the newest) from the daemon's pose history, as one JSON object:
// {"entity":NAME,"tick":T,"model":[16],"joints":[{"name":NAME,"world":[16]}]}, matrices 4x4
// column-major (translation in elements 12-14), world = model * joint world, in metres.
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "server/commands/commands.h"
#include "server/commands/control.h"
#include "server/commands/json_text.h"

namespace posecast::cli {
namespace {

// A 3x4 column-major matrix as the 16 floats of its 4x4 (bottom row 0 0 0 1).
std::string Matrix16(const std::array<float, 12>& m) {
  std::string out = "[";
  char buf[32];
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) {
      const float v = r < 3 ? m[static_cast<size_t>(c * 3 + r)] : (c == 3 ? 1.0f : 0.0f);
      std::snprintf(buf, sizeof(buf), "%s%.9g", c == 0 && r == 0 ? "" : ",",
                    static_cast<double>(v));
      out += buf;
    }
  }
  return out + "]";
}

}  // namespace

void AddPose(CommandLine& cl, CLI::App& parent) {
  struct PoseArgs {
    ControlArgs control;
    uint32_t tick = protocol::kNewestTick;
    std::vector<std::string> joints;
  };
  auto a = std::make_shared<PoseArgs>();
  CLI::App& cmd = cl.Add(
      parent, "pose", "prints an entity's pose at a past tick (or the newest) as JSON",
      Usage{"posecast pose",
            "usage: posecast pose HOST:PORT ENTITY [--tick T] [--joints a,b,...] [--token T]"},
      [a] {
        return RunControl(
            "pose", a->control, [&](client::Client& c, uint32_t id, std::string* error) {
              const client::EntityState* e = c.FindEntity(id);
              if (e == nullptr || e->rig_state == nullptr) {
                *error = "entity " + std::to_string(id) + " has no rig";
                return false;
              }
              const std::vector<std::string>& names = e->rig_state->joint_names;
              std::vector<size_t> wanted;
              for (const std::string& j : a->joints) {
                size_t k = 0;
                while (k < names.size() && names[k] != j) ++k;
                if (k == names.size()) {
                  *error = "rig '" + e->rig + "' has no joint '" + j + "'";
                  return false;
                }
                wanted.push_back(k);
              }
              protocol::PoseAnswer answer;
              if (!c.QueryPose(id, a->tick, &answer, error)) return false;
              if (answer.joint_world.size() != names.size()) {
                *error = "the daemon answered " + std::to_string(answer.joint_world.size()) +
                         " joints for a rig of " + std::to_string(names.size());
                return false;
              }
              if (a->joints.empty()) {
                for (size_t k = 0; k < names.size(); ++k) wanted.push_back(k);
              }
              std::string out = "{\"entity\":" + JsonString(e->name) +
                                ",\"tick\":" + std::to_string(answer.tick) +
                                ",\"model\":" + Matrix16(answer.model) + ",\"joints\":[";
              for (size_t i = 0; i < wanted.size(); ++i) {
                if (i != 0) out += ",";
                out += "{\"name\":" + JsonString(names[wanted[i]]) +
                       ",\"world\":" + Matrix16(answer.joint_world[wanted[i]]) + "}";
              }
              out += "]}\n";
              std::fputs(out.c_str(), stdout);
              return true;
            });
      });
  AddControlArgs(cmd, &a->control);
  cmd.add_option("--tick", a->tick, "the tick to query (default: the newest held)")->type_name("T");
  cmd.add_option("--joints", a->joints, "only these joints, comma-separated, in this order")
      ->delimiter(',')
      ->type_name("a,b,...");
  AddTokenOption(cmd, &a->control);
}

}  // namespace posecast::cli
