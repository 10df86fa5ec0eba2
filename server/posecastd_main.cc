// posecastd: the fixed-tick animation daemon. Flags (relied on by checks outside the project):
//   posecastd [--listen HOST:PORT] [--metrics HOST:PORT] [--state-dir DIR] [--config FILE]
//             [--for DURATION] [--http HOST:PORT]
//             [--hid-replay FILE [--hid-descriptor F]] [--take-dir DIR]
#include <csignal>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "server/daemon/config.h"
#include "server/daemon/live_input.h"
#include "server/daemon/log.h"
#include "server/daemon/server.h"
#ifdef POSECAST_HAVE_WEB
#include "server/web/web_server.h"
#endif

namespace {

constexpr const char* kUsage =
    "usage: posecastd [--listen HOST:PORT] [--metrics HOST:PORT] [--state-dir DIR]\n"
    "                 [--config FILE] [--for DURATION] [--http HOST:PORT]\n"
    "                 [--hid-replay FILE [--hid-descriptor F]] [--take-dir DIR]\n"
    "\n"
    "Runs the posecast animation daemon: evaluates every entity's graph at a fixed tick and\n"
    "streams joint palettes to clients over UDP (or TCP), with TCP as the control channel.\n"
    "\n"
    "  --listen HOST:PORT   TCP and UDP address for clients (default 127.0.0.1:7430; port 0\n"
    "                       picks one)\n"
    "  --metrics HOST:PORT  serve Prometheus metrics over HTTP at /metrics (default: off)\n"
    "  --state-dir DIR      persist entities, parameters and graph state in DIR; restore at start\n"
    "                       (default: off)\n"
    "  --config FILE        TOML config: rigs, graphs, entities, listen addresses, tick rate,\n"
    "                       tokens, limits (re-read on SIGHUP)\n"
    "  --for DURATION       run that long (e.g. 10s, 2m, 500ms), print tick statistics, exit 0\n"
    "  --http HOST:PORT     serve the browser viewer at http://HOST:PORT/ and the protocol over\n"
    "                       WebSocket at /ws (default: off)\n"
    "  --hid-replay FILE    feed a controller recording (.hidrecord, .events, .usbtrace.txt)\n"
    "                       through the live input path, paced by its timestamps, instead of\n"
    "                       the hidraw/libusb devices (bindings: server/input/README.md)\n"
    "  --hid-descriptor F   report descriptor (.desc.hex) for an .events recording (default:\n"
    "                       the recording's name with .events replaced by .desc.hex)\n"
    "  --take-dir DIR       record takes into DIR: entities with record = true (or, when none\n"
    "                       says so, every entity with bindings); see `posecast take`\n"
    "  --help               print this help and exit\n"
    "\n"
    "Without a config: the default character with one demo entity `demo` whose speed wanders\n"
    "and which waves now and then. Command-line flags override the config file. SIGTERM and\n"
    "SIGINT shut down cleanly (writing the state directory); SIGHUP reloads the config.\n";

int Usage(const char* problem) {
  std::fprintf(stderr, "posecastd: %s\n%s", problem, kUsage);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace posecast::daemon;
  std::optional<std::string> listen, metrics, state_dir, config_path, for_text, http;
  std::optional<std::string> hid_replay, hid_descriptor, take_dir;
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    auto value = [&](std::optional<std::string>& out) {
      if (i + 1 >= argc) return false;
      out = argv[++i];
      return true;
    };
    bool ok = false;
    if (arg == "--listen") ok = value(listen);
    else if (arg == "--metrics") ok = value(metrics);
    else if (arg == "--state-dir") ok = value(state_dir);
    else if (arg == "--config") ok = value(config_path);
    else if (arg == "--for") ok = value(for_text);
    else if (arg == "--http") ok = value(http);
    else if (arg == "--hid-replay") ok = value(hid_replay);
    else if (arg == "--hid-descriptor") ok = value(hid_descriptor);
    else if (arg == "--take-dir") ok = value(take_dir);
    else return Usage(("unknown argument '" + std::string(arg) + "'").c_str());
    if (!ok) return Usage(("missing value for " + std::string(arg)).c_str());
  }

  DaemonConfig config;
  if (config_path) {
    ConfigResult result = LoadConfigFile(*config_path);
    if (!result.config) {
      for (const std::string& p : result.problems) std::fprintf(stderr, "posecastd: %s\n", p.c_str());
      return 1;
    }
    config = std::move(*result.config);
  }
  if (listen && !ParseHostPort(*listen, &config.listen)) {
    return Usage(("--listen: expected HOST:PORT, got '" + *listen + "'").c_str());
  }
  if (metrics) {
    HostPort m;
    if (!ParseHostPort(*metrics, &m)) {
      return Usage(("--metrics: expected HOST:PORT, got '" + *metrics + "'").c_str());
    }
    config.metrics = m;
  }
  if (state_dir) config.state_dir = *state_dir;
  HostPort http_address;
  if (http && !ParseHostPort(*http, &http_address)) {
    return Usage(("--http: expected HOST:PORT, got '" + *http + "'").c_str());
  }
#ifndef POSECAST_HAVE_WEB
  if (http) return Usage("--http: this posecastd was built without websocketpp");
#endif
  int64_t for_ns = 0;
  if (for_text && !ParseDuration(*for_text, &for_ns)) {
    return Usage(("--for: expected a duration such as 10s or 2m, got '" + *for_text + "'").c_str());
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
  if (config_path) input_flags.config_label = std::filesystem::path(*config_path).filename().string();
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
    options.http_host = http_address.host == "localhost" ? "127.0.0.1" : http_address.host;
    options.http_port = http_address.port;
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
    log.Printf("posecastd: http on %s:%u (web viewer at /, WebSocket at /ws)",
               http_address.host.c_str(), static_cast<unsigned>(web->port()));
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
