// posecastd: the fixed-tick animation daemon. Flags (relied on by checks outside the project):
//   posecastd [--listen HOST:PORT] [--metrics HOST:PORT] [--state-dir DIR] [--config FILE]
//             [--for DURATION] [--http HOST:PORT]
//             [--hid-replay FILE [--hid-descriptor F]] [--take-dir DIR]
//             [--vmc-in HOST:PORT] [--vmc-out HOST:PORT] [--vmc-entity ID]
#include <csignal>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "client/cli/command_line.h"
#include "client/cli/values.h"
#include "server/daemon/allocator.h"
#include "server/daemon/config.h"
#include "server/daemon/live_input.h"
#include "server/daemon/log.h"
#include "server/daemon/server.h"
#ifdef POSECAST_HAVE_WEB
#include "server/web/web_server.h"
#endif

namespace {

using namespace posecast::daemon;

// Everything the command line sets; flags override the config file.
struct Flags {
  std::optional<std::string> config_path, state_dir, hid_replay, hid_descriptor, take_dir;
  std::optional<std::string> vmc_in, vmc_out, vmc_entity;  // HOST:PORT checked when parsed
  std::optional<HostPort> listen, metrics, http;
  int64_t for_ns = 0;  // --for: 0 runs until a signal
};

constexpr const char* kSynopsis =
    "usage: posecastd [--listen HOST:PORT] [--metrics HOST:PORT] [--state-dir DIR]\n"
    "                 [--config FILE] [--for DURATION] [--http HOST:PORT]\n"
    "                 [--hid-replay FILE [--hid-descriptor F]] [--take-dir DIR]\n"
    "                 [--vmc-in HOST:PORT] [--vmc-out HOST:PORT] [--vmc-entity ID]";

constexpr const char* kDescription =
    "Runs the posecast animation daemon: evaluates every entity's graph at a fixed tick and\n"
    "streams joint palettes to clients over UDP (or TCP), with TCP as the control channel.";

// The defaults of [limits] as the daemon applies them (config.h), so the help cannot drift.
std::string LimitsText() {
  const Limits limits;
  char text[512];
  std::snprintf(text, sizeof text,
                "Default limits (a config's [limits] changes them): %d clients, %g s handshake,\n"
                "%d live entities, %d ticks of pose history, %u-byte messages, %d messages/s per\n"
                "client (burst %d), %d queued frames per client, %g s write stall.\n",
                limits.max_clients, static_cast<double>(limits.handshake_timeout_ns) / 1e9,
                limits.max_entities, limits.history_ticks, limits.max_message_bytes,
                limits.max_messages_per_second, limits.message_burst, limits.send_queue_frames,
                static_cast<double>(limits.write_stall_timeout_ns) / 1e9);
  return text;
}

void AddFlags(CLI::App& app, Flags* f) {
  using posecast::cli::AddText;
  using posecast::cli::AddValue;
  const auto host_port = [](const std::string& text, std::optional<HostPort>* out) {
    HostPort h;
    if (!ParseHostPort(text, &h)) return false;
    *out = h;
    return true;
  };
  AddValue<std::optional<HostPort>>(
      app, "--listen", &f->listen, host_port, "HOST:PORT",
      "TCP and UDP address for clients (default 127.0.0.1:7430; port 0\npicks one)")
      ->type_name("HOST:PORT");
  AddValue<std::optional<HostPort>>(app, "--metrics", &f->metrics, host_port, "HOST:PORT",
                                    "serve Prometheus metrics over HTTP at /metrics (default: off)")
      ->type_name("HOST:PORT");
  AddText(app, "--state-dir", &f->state_dir,
          "persist entities, parameters and graph state in DIR; restore at start\n"
          "(default: off)")
      ->type_name("DIR");
  AddText(app, "--config", &f->config_path,
          "TOML config: rigs, graphs, entities, listen addresses, tick rate,\n"
          "tokens, limits (re-read on SIGHUP)")
      ->type_name("FILE");
  AddValue<int64_t>(app, "--for", &f->for_ns, ParseDuration, "a duration such as 10s or 2m",
                    "run that long (e.g. 10s, 2m, 500ms), print tick statistics, exit 0")
      ->type_name("DURATION");
  AddValue<std::optional<HostPort>>(
      app, "--http", &f->http, host_port, "HOST:PORT",
      "serve the browser viewer at http://HOST:PORT/ and the protocol over\n"
      "WebSocket at /ws (default: off)")
      ->type_name("HOST:PORT");
  AddText(app, "--hid-replay", &f->hid_replay,
          "feed a controller recording (.hidrecord, .events, .usbtrace.txt)\n"
          "through the live input path, paced by its timestamps, instead of\n"
          "the hidraw/libusb devices (bindings: server/input/README.md)")
      ->type_name("FILE");
  AddText(app, "--hid-descriptor", &f->hid_descriptor,
          "report descriptor (.desc.hex) for an .events recording (default:\n"
          "the recording's name with .events replaced by .desc.hex)")
      ->type_name("F");
  AddText(app, "--take-dir", &f->take_dir,
          "record takes into DIR: entities with record = true (or, when none\n"
          "says so, every entity with bindings or VMC input); see\n"
          "`posecast take`")
      ->type_name("DIR");
  // The VMC addresses go on to LiveInputFlags as text; checked here so a typo is a usage error.
  const auto host_port_text = [](const std::string& text, std::optional<std::string>* out) {
    HostPort h;
    if (!ParseHostPort(text, &h)) return false;
    *out = text;
    return true;
  };
  AddValue<std::optional<std::string>>(
      app, "--vmc-in", &f->vmc_in, host_port_text, "HOST:PORT",
      "receive a VMC performer (a tracker app sending OSC) on this UDP\n"
      "address and drive the --vmc-entity's bones and blend shapes;\n"
      "loopback senders only unless the config lists sources")
      ->type_name("HOST:PORT");
  AddValue<std::optional<std::string>>(
      app, "--vmc-out", &f->vmc_out, host_port_text, "HOST:PORT",
      "send the --vmc-entity's pose every tick as VMC (OSC bundles) to an\n"
      "avatar app (VSeeFace, VMagicMirror, ... usually port 39539)")
      ->type_name("HOST:PORT");
  AddText(app, "--vmc-entity", &f->vmc_entity,
          "the entity of --vmc-in / --vmc-out (default: the only entity)")
      ->type_name("ID");
}

int RunDaemon(const posecast::cli::CommandLine& cl, const Flags& flags) {
  const std::optional<std::string>& config_path = flags.config_path;
  DaemonConfig config;
  if (config_path) {
    ConfigResult result = LoadConfigFile(*config_path);
    if (!result.config) {
      for (const std::string& p : result.problems)
        std::fprintf(stderr, "posecastd: %s\n", p.c_str());
      return 1;
    }
    config = std::move(*result.config);
  }
  if (flags.listen) config.listen = *flags.listen;
  if (flags.metrics) config.metrics = *flags.metrics;
  if (flags.state_dir) config.state_dir = *flags.state_dir;
  const std::optional<HostPort>& http = flags.http;
#ifndef POSECAST_HAVE_WEB
  if (http) return cl.Fail(cl.selected(), "--http: this posecastd was built without websocketpp");
#endif
  const int64_t for_ns = flags.for_ns;
  const std::optional<std::string>& hid_replay = flags.hid_replay;
  const std::optional<std::string>& hid_descriptor = flags.hid_descriptor;
  const std::optional<std::string>& take_dir = flags.take_dir;
  if (flags.vmc_entity && !flags.vmc_in && !flags.vmc_out) {
    return cl.Fail(cl.selected(), "--vmc-entity needs --vmc-in HOST:PORT or --vmc-out HOST:PORT");
  }

  // SIGTERM/SIGINT/SIGHUP are handled by the server's signal_set (installed in Start); a peer
  // that hangs up must not kill the process.
  std::signal(SIGPIPE, SIG_IGN);
  LogRing log(stderr);
  Server server(std::move(config),
                config_path ? std::optional<std::filesystem::path>(*config_path) : std::nullopt,
                log);
  if (!server.Start()) {
    log.Flush();
    return 1;
  }
  // Controllers, bindings and takes (nothing runs when the config has no bindings).
  LiveInputFlags input_flags;
  input_flags.hid_replay = hid_replay.value_or("");
  input_flags.hid_descriptor = hid_descriptor.value_or("");
  if (take_dir) input_flags.take_dir = *take_dir;
  if (config_path)
    input_flags.config_label = std::filesystem::path(*config_path).filename().string();
  input_flags.vmc.in = flags.vmc_in.value_or("");
  input_flags.vmc.out = flags.vmc_out.value_or("");
  input_flags.vmc.entity = flags.vmc_entity.value_or("");
  input_flags.reloadable = config_path.has_value();  // SIGHUP re-reads the bindings too
  std::vector<std::string> input_problems;
  std::unique_ptr<LiveInput> live_input =
      LiveInput::Start(input_flags, server.config(), server.engine(), log, &input_problems);
  if (live_input == nullptr) {
    for (const std::string& p : input_problems) log.Printf("posecastd: %s", p.c_str());
    log.Flush();
    return 1;
  }
  server.set_on_reload(
      [&live_input](const DaemonConfig& reloaded) { live_input->Reload(reloaded); });
#ifdef POSECAST_HAVE_WEB
  // The browser transport bridges each WebSocket to a session on the client listener.
  std::unique_ptr<posecast::web::WebServer> web;
  if (http) {
    auto loopback = [](const std::string& host) {
      return host.empty() || host == "0.0.0.0" || host == "::" || host == "localhost"
                 ? std::string("127.0.0.1")
                 : host;
    };
    posecast::web::WebServerOptions options;
    options.http_host = http->host == "localhost" ? "127.0.0.1" : http->host;
    options.http_port = http->port;
    options.daemon_host = loopback(server.config().listen.host);
    options.daemon_port = server.listen_port();
    options.log = [&log](const std::string& line) { log.Printf("posecastd: %s", line.c_str()); };
    web = std::make_unique<posecast::web::WebServer>(std::move(options));
    std::string error;
    if (!web->Start(&error)) {
      log.Printf("posecastd: %s", error.c_str());
      log.Flush();
      return 1;
    }
    log.Printf("posecastd: http on %s:%u (web viewer at /, WebSocket at /ws)", http->host.c_str(),
               static_cast<unsigned>(web->port()));
  }
  const int status = server.Run(for_ns);
  live_input->Stop();
  if (web) web->Stop();
  return status;
#else
  const int status = server.Run(for_ns);
  live_input->Stop();
  return status;
#endif
}

}  // namespace

int main(int argc, char** argv) {
  ConfigureAllocator();  // first: before sessions and rigs are allocated
  using posecast::cli::CommandLine;
  Flags flags;
  CommandLine cl("posecastd", kDescription, posecast::cli::Usage{"posecastd", kSynopsis, 2},
                 [&cl, &flags] { return RunDaemon(cl, flags); });
  cl.app().footer(
      "Without a config: the default character with one demo entity `demo` whose speed wanders\n"
      "and which waves now and then. Command-line flags override the config file. SIGTERM and\n"
      "SIGINT shut down cleanly (writing the state directory); SIGHUP reloads the config.\n\n" +
      LimitsText());
  AddFlags(cl.app(), &flags);
  return cl.Run(argc, argv);
}
