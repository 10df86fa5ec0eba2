// `posecast set HOST:PORT ENTITY PARAM VALUE --token T` and
// `posecast fire HOST:PORT ENTITY TRIGGER --token T` share this connection helper (control.h).
// VALUE: a number, true/false, an enum name, x,y for a vec2 or x,y,z for a vec3. Exit 0 on
// success, 1 with a message on refusal, 2 on a usage error. Without --token the tool connects
// as a viewer, which the daemon refuses.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "server/commands/commands.h"
#include "server/commands/control.h"

namespace posecast::cli {

bool ParseParamValue(std::string_view text, protocol::ParamValue* out) {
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
    if (end == s.c_str() || *end != '\0' || !std::isfinite(d) || std::fabs(d) > 3.0e38) return false;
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
    return v.find(',', second + 1) == std::string::npos &&
           number(v.substr(0, comma), &out->f[0]) &&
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

int RunSet(Args args) {
  ControlArgs control;
  if (!ParseControlArgs("set", args, 4, &control)) {
    std::fprintf(stderr, "usage: posecast set HOST:PORT ENTITY PARAM VALUE --token T\n");
    return 2;
  }
  protocol::ParamValue value;
  if (!ParseParamValue(control.positional[3], &value)) {
    std::fprintf(stderr,
                 "posecast set: VALUE must be a number, true/false, an enum name, x,y or x,y,z\n");
    return 2;
  }
  return RunControl("set", control, [&](client::Client& c, uint32_t id, std::string* error) {
    return c.SetParameter(id, std::string(control.positional[2]), value, error);
  });
}

}  // namespace posecast::cli
