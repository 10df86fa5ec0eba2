// Shared by `posecast set` and `posecast fire`: their common arguments and a one-shot controller
// connection (no subscription) that resolves ENTITY by name (or numeric id).
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "client/cli/values.h"
#include "client/lib/client.h"
#include "server/commands/commands.h"

namespace posecast::cli {

// ENTITY and --token of a control command, and its action's address.
struct ControlArgs {
  client::ClientOptions address;  // host and port
  std::string entity;
  std::string token;
  bool has_token = false;  // --token given (even empty): connect as a controller
};

// Adds the positionals HOST:PORT and ENTITY, and --token, to a control command.
inline void AddControlArgs(CLI::App& cmd, ControlArgs* args) {
  AddValue<client::ClientOptions>(
      cmd, "ADDRESS", &args->address,
      [](const std::string& text, client::ClientOptions* c) {
        return client::ParseAddress(text, &c->host, &c->port);
      },
      "HOST:PORT", "posecastd's address (HOST:PORT)")
      ->required()
      ->type_name("");
  cmd.add_option("ENTITY", args->entity, "entity name (or numeric id)")->required()->type_name("");
}
inline void AddTokenOption(CLI::App& cmd, ControlArgs* args) {
  cmd.add_option_function<std::string>(
         "--token",
         [args](const std::string& token) {
           args->token = token;
           args->has_token = true;
         },
         "controller token (posecastd logs it at start); without it the daemon refuses")
      ->type_name("T");
}

template <class Action>
int RunControl(const char* command, const ControlArgs& args, Action action) {
  client::ClientOptions options;
  options.host = args.address.host;
  options.port = args.address.port;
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
  const std::string& entity = args.entity;
  const client::EntityState* e = client.FindEntityByName(entity);
  if (e == nullptr) {
    char* end = nullptr;
    const unsigned long id = std::strtoul(entity.c_str(), &end, 10);
    if (end != entity.c_str() && *end == '\0') e = client.FindEntity(static_cast<uint32_t>(id));
  }
  if (e == nullptr) {
    std::fprintf(stderr, "posecast %s: refused: no entity '%s' on the daemon\n", command,
                 entity.c_str());
    return 1;
  }
  if (!action(client, e->id, &error)) {
    std::fprintf(stderr, "posecast %s: refused: %s\n", command, error.c_str());
    return 1;
  }
  return 0;
}

}  // namespace posecast::cli
