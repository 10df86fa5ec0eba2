// `posecast set HOST:PORT ENTITY PARAM VALUE --token T` and
// `posecast fire HOST:PORT ENTITY TRIGGER --token T` share this connection helper (control.h).
// VALUE: a number, true/false, an enum name, x,y for a vec2 or x,y,z for a vec3. Exit 0 on
// success, 1 with a message on refusal, 2 on a usage error. Without --token the tool connects
// as a viewer, which the daemon refuses.
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "server/commands/commands.h"
#include "server/commands/control.h"

namespace posecast::cli {

bool ParseParamValue(const std::string& text, protocol::ParamValue* out) {
  const std::string v(text);
  if (v.empty()) return false;
  if (v == "true" || v == "false") {
    out->type = protocol::ParamType::kBool;
    out->b = v == "true";
    return true;
  }
  auto number = [](const std::string& s, float* f) {
    char* end = nullptr;
    const double d = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0' || !std::isfinite(d) || std::fabs(d) > 3.0e38)
      return false;
    *f = static_cast<float>(d);
    return true;
  };
  const size_t comma = v.find(',');
  if (comma != std::string::npos) {
    const size_t second = v.find(',', comma + 1);
    if (second == std::string::npos) {
      out->type = protocol::ParamType::kVec2;
      return number(v.substr(0, comma), &out->f[0]) && number(v.substr(comma + 1), &out->f[1]);
    }
    out->type = protocol::ParamType::kVec3;
    return v.find(',', second + 1) == std::string::npos && number(v.substr(0, comma), &out->f[0]) &&
           number(v.substr(comma + 1, second - comma - 1), &out->f[1]) &&
           number(v.substr(second + 1), &out->f[2]);
  }
  if (number(v, &out->f[0])) {
    out->type = protocol::ParamType::kFloat;
    return true;
  }
  out->type = protocol::ParamType::kEnum;
  out->enum_name = v;
  return v.size() <= protocol::kMaxNameBytes;
}

void AddSet(CommandLine& cl, CLI::App& parent) {
  struct SetArgs {
    ControlArgs control;
    std::string param;
    protocol::ParamValue value;
  };
  auto a = std::make_shared<SetArgs>();
  CLI::App& cmd = cl.Add(
      parent, "set", "sets an entity's graph parameter (needs the controller token)",
      Usage{"posecast set", "usage: posecast set HOST:PORT ENTITY PARAM VALUE --token T"}, [a] {
        return RunControl("set", a->control,
                          [&](client::Client& c, uint32_t id, std::string* error) {
                            return c.SetParameter(id, a->param, a->value, error);
                          });
      });
  AddControlArgs(cmd, &a->control);
  cmd.add_option("PARAM", a->param, "parameter name")->required()->type_name("");
  AddValue<protocol::ParamValue>(cmd, "VALUE", &a->value, ParseParamValue,
                                 "a number, true/false, an enum name, x,y or x,y,z",
                                 "the value (typed by its spelling)")
      ->required()
      ->type_name("");
  AddTokenOption(cmd, &a->control);
}

}  // namespace posecast::cli
