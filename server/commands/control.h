// Shared by `posecast set` and `posecast fire`: argument parsing and a one-shot controller
// connection (no subscription) that resolves ENTITY by name (or numeric id).
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "client/lib/client.h"
#include "server/commands/commands.h"

namespace posecast::cli {

struct ControlArgs {
  std::vector<std::string_view> positional;
  std::string token;
  bool has_token = false;
};

inline bool ParseControlArgs(const char*, Args args, size_t positional, ControlArgs* out) {
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--token") {
      if (i + 1 >= args.size()) return false;
      out->token = std::string(args[++i]);
      out->has_token = true;
    } else if (args[i].starts_with("--")) {
      return false;
    } else {
      out->positional.push_back(args[i]);
    }
  }
  return out->positional.size() == positional;
}

template <class Action>
int RunControl(const char* command, const ControlArgs& args, Action action) {
  client::ClientOptions options;
  if (!client::ParseAddress(std::string(args.positional[0]), &options.host, &options.port)) {
    std::fprintf(stderr, "posecast %s: expected HOST:PORT, got '%.*s'\n", command,
                 static_cast<int>(args.positional[0].size()), args.positional[0].data());
    return 2;
  }
  options.role = args.has_token ? protocol::Role::kController : protocol::Role::kViewer;
  options.token = args.token;
  options.subscribe = false;
  options.reconnect = false;
  options.client_name = std::string("posecast-") + command;
  client::Client client(options);
  std::string error;
  if (!client.Connect(&error)) {
    std::fprintf(stderr, "posecast %s: refused: %s\n", command, error.c_str());
    return 1;
  }
  const std::string entity(args.positional[1]);
  const client::EntityState* e = client.FindEntityByName(entity);
  if (e == nullptr) {
    char* end = nullptr;
    const unsigned long id = std::strtoul(entity.c_str(), &end, 10);
    if (end != entity.c_str() && *end == '\0') e = client.FindEntity(static_cast<uint32_t>(id));
  }
  if (e == nullptr) {
    std::fprintf(stderr, "posecast %s: refused: no entity '%s' on the daemon\n", command, entity.c_str());
    return 1;
  }
  if (!action(client, e->id, &error)) {
    std::fprintf(stderr, "posecast %s: refused: %s\n", command, error.c_str());
    return 1;
  }
  return 0;
}

}  // namespace posecast::cli
