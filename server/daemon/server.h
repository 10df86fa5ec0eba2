// posecastd's network side and lifecycle: the TCP acceptor and session set, the metrics HTTP
// responder, signals (SIGTERM/SIGINT: clean shutdown; SIGHUP: reload the config), the state
// directory, and the tick thread running the Engine. The I/O context runs on one thread, so
// sessions need no strand; the tick thread talks to it only through commands and outboxes.
#pragma once

#include <asio.hpp>
#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "server/daemon/admission.h"
#include "server/daemon/clock.h"
#include "server/daemon/config.h"
#include "server/daemon/engine.h"
#include "server/daemon/log.h"
#include "server/daemon/server_counters.h"
#include "server/daemon/session.h"
#include "server/daemon/state_store.h"
#include "server/daemon/udp_transport.h"

namespace posecast::daemon {

class Server {
 public:
  // config_path (optional) is re-read on SIGHUP (server/daemon/reload.h says what changes).
  Server(DaemonConfig config, std::optional<std::filesystem::path> config_path, LogRing& log);
  ~Server();

  // Loads rigs, graphs and entities (restoring the state directory), binds the listeners and
  // logs the startup lines. False (with a logged reason) when the daemon cannot start.
  bool Start();
  // Runs until SIGTERM/SIGINT or, when for_ns > 0, that long; then shuts down cleanly and writes
  // the state. Returns the process exit status.
  int Run(int64_t for_ns);
  void RequestStop();
  // Called on the I/O thread after a SIGHUP reload applied `config` (not after a refused one):
  // what lives outside the server follows the new config (posecastd: controller bindings).
  void set_on_reload(std::function<void(const DaemonConfig& config)> fn) {
    on_reload_ = std::move(fn);
  }

  Engine& engine() { return *engine_; }
  LogRing& log() { return log_; }
  const DaemonConfig& config() const { return config_; }
  std::string MetricsText();
  uint16_t listen_port() const { return listen_port_; }

 private:
  void DoAccept();
  void DoAcceptMetrics();
  void WaitSignal();
  void WaitWake();
  void Reload();
  // I/O thread only (the window has one writer): a frame slot finished going to its socket.
  void RecordTickToWire(const Outbox::Slot& slot) {
    if (slot.tick_start_ns > 0) tick_to_wire_.Add(clock_.NowNs() - slot.tick_start_ns);
  }
  void Remove(uint64_t id, const std::string& reason);

  DaemonConfig config_;
  std::optional<std::filesystem::path> config_path_;
  LogRing& log_;
  SteadyClock clock_;
  std::unique_ptr<Engine> engine_;
  std::unique_ptr<StateWriter> state_writer_;
  asio::io_context io_{1};
  asio::ip::tcp::acceptor acceptor_{io_};
  std::optional<asio::ip::tcp::acceptor> metrics_acceptor_;
  asio::signal_set signals_{io_};
  int wake_fd_ = -1;
  asio::posix::stream_descriptor wake_{io_};
  uint64_t wake_value_ = 0;
  std::map<uint64_t, std::shared_ptr<Session>> sessions_;
  uint64_t next_session_id_ = 1;
  std::atomic<bool> stop_{false};
  std::atomic<bool> reload_requested_{false};
  uint16_t listen_port_ = 0;
  std::unique_ptr<UdpTransport> udp_;  // frames for transport=udp, on the listen port
  ServerCounters counters_;
  SampleWindow tick_to_wire_;  // tick start -> last byte of its frame handed to the kernel
  std::unique_ptr<Admission> admission_;
  std::unique_ptr<SessionServices> services_;  // what sessions get of the server
  std::vector<std::string> declared_;          // entity names the running config declares
  std::function<void(const DaemonConfig&)> on_reload_;
};

}  // namespace posecast::daemon
