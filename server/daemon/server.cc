#include "server/daemon/server.h"

#include <sys/eventfd.h>
#include <unistd.h>

#include <cinttypes>
#include <random>
#include <sstream>

#include "server/daemon/reload.h"

namespace posecast::daemon {

namespace {

// A tiny HTTP/1.0 responder for GET /metrics: reads the request head (bounded), answers once,
// closes. Anything else gets 404; a peer that never finishes its request is dropped after 2 s.
class MetricsConnection : public std::enable_shared_from_this<MetricsConnection> {
 public:
  MetricsConnection(Server& server, asio::ip::tcp::socket socket)
      : server_(server), socket_(std::move(socket)), timer_(socket_.get_executor()) {}
  void Start() {
    timer_.expires_after(std::chrono::seconds(2));
    timer_.async_wait([self = shared_from_this()](std::error_code ec) {
      if (!ec) {
        std::error_code ignored;
        self->socket_.close(ignored);
      }
    });
    Read();
  }

 private:
  void Read() {
    socket_.async_read_some(asio::buffer(buffer_.data() + used_, buffer_.size() - used_),
                            [self = shared_from_this()](std::error_code ec, size_t n) {
                              if (ec) return;
                              self->used_ += n;
                              const std::string_view head(self->buffer_.data(), self->used_);
                              if (head.find("\r\n\r\n") != std::string_view::npos ||
                                  head.find("\n\n") != std::string_view::npos ||
                                  self->used_ == self->buffer_.size()) {
                                self->Respond(head);
                              } else {
                                self->Read();
                              }
                            });
  }
  void Respond(std::string_view head) {
    const bool ok = head.rfind("GET /metrics", 0) == 0 || head.rfind("GET / ", 0) == 0;
    const std::string body = ok ? server_.MetricsText() : std::string("not found\n");
    std::ostringstream out;
    out << "HTTP/1.0 " << (ok ? "200 OK" : "404 Not Found") << "\r\n"
        << "Content-Type: " << (ok ? "text/plain; version=0.0.4" : "text/plain") << "\r\n"
        << "Content-Length: " << body.size() << "\r\nConnection: close\r\n\r\n"
        << body;
    reply_ = out.str();
    asio::async_write(socket_, asio::buffer(reply_),
                      [self = shared_from_this()](std::error_code, size_t) {
                        std::error_code ignored;
                        self->socket_.shutdown(asio::ip::tcp::socket::shutdown_both, ignored);
                        self->socket_.close(ignored);
                        self->timer_.cancel();
                      });
  }

  Server& server_;
  asio::ip::tcp::socket socket_;
  asio::steady_timer timer_;
  std::array<char, 4096> buffer_{};
  size_t used_ = 0;
  std::string reply_;
};

bool Resolve(asio::io_context& io, const HostPort& address, asio::ip::tcp::endpoint* out,
             std::string* error) {
  std::error_code ec;
  asio::ip::tcp::resolver resolver(io);
  auto results = resolver.resolve(address.host, std::to_string(address.port),
                                  asio::ip::tcp::resolver::numeric_service, ec);
  if (ec || results.empty()) {
    *error = "cannot resolve " + address.ToString() + ": " + ec.message();
    return false;
  }
  *out = results.begin()->endpoint();
  return true;
}

bool Listen(asio::ip::tcp::acceptor& acceptor, const asio::ip::tcp::endpoint& endpoint,
            std::string* error) {
  std::error_code ec;
  acceptor.open(endpoint.protocol(), ec);
  if (!ec) acceptor.set_option(asio::ip::tcp::acceptor::reuse_address(true), ec);
  if (!ec) acceptor.bind(endpoint, ec);
  if (!ec) acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    *error = ec.message();
    return false;
  }
  return true;
}

}  // namespace

Server::Server(DaemonConfig config, std::optional<std::filesystem::path> config_path, LogRing& log)
    : config_(std::move(config)), config_path_(std::move(config_path)), log_(log) {}

Server::~Server() {
  if (wake_fd_ >= 0 && !wake_.is_open()) ::close(wake_fd_);
}

bool Server::Start() {
  EngineOptions options;
  options.tick_rate_hz = config_.tick_rate_hz;
  options.workers = config_.workers > 0
                        ? config_.workers
                        : std::max(0, static_cast<int>(std::thread::hardware_concurrency()) - 1);
  options.limits = config_.limits;
  engine_ = std::make_unique<Engine>(clock_, options, &log_);

  std::string error;
  // Bind first: the kernel completes connections from now on (they are served once the I/O
  // thread runs), and the startup lines come first.
  asio::ip::tcp::endpoint endpoint;
  if (!Resolve(io_, config_.listen, &endpoint, &error) || !Listen(acceptor_, endpoint, &error)) {
    log_.Printf("posecastd: error listen address=%s problem=\"%s\"", config_.listen.ToString().c_str(), error.c_str());
    return false;
  }
  listen_port_ = acceptor_.local_endpoint().port();
  HostPort bound = config_.listen;
  bound.port = listen_port_;
  log_.Printf("posecastd: listening on %s", bound.ToString().c_str());
  udp_ = std::make_unique<UdpTransport>(io_);
  udp_->set_clock([this] { return clock_.NowNs(); });
  udp_->core().on_slot_sent = [this](const Outbox::Slot& slot) { RecordTickToWire(slot); };
  if (udp_->Open(endpoint.address(), listen_port_, &error)) {
    log_.Printf("posecastd: info udp_socket port=%u (frames for transport=udp subscriptions)", udp_->port());
  } else {
    log_.Printf("posecastd: warn udp_unavailable problem=\"%s\" (frames over TCP only)", error.c_str());
    udp_.reset();
  }
  if (config_.metrics) {
    metrics_acceptor_.emplace(io_);
    if (!Resolve(io_, *config_.metrics, &endpoint, &error) || !Listen(*metrics_acceptor_, endpoint, &error)) {
      log_.Printf("posecastd: error metrics_listen address=%s problem=\"%s\"", config_.metrics->ToString().c_str(), error.c_str());
      return false;
    }
    HostPort m = *config_.metrics;
    m.port = metrics_acceptor_->local_endpoint().port();
    log_.Printf("posecastd: metrics on http://%s/metrics", m.ToString().c_str());
  }
  admission_ = std::make_unique<Admission>(config_.controller_tokens);
  log_.Printf("posecastd: controller token: %s", admission_->first_token().c_str());
  services_ = std::make_unique<SessionServices>(SessionServices{
      *engine_, log_, clock_, config_.limits, counters_, *admission_, udp_.get(),
      config_.advertise_udp, [this] { return sessions_.size(); },
      [this](uint64_t id, const std::string& reason) { Remove(id, reason); },
      [this](const Outbox::Slot& slot) { RecordTickToWire(slot); }});
  RigConfig default_rig{"default", "default", {}};
  for (const RigConfig& r : config_.rigs) {
    if (r.name == "default") default_rig = r;  // its capsule overrides
  }
  if (!engine_->AddRig(default_rig, &error)) {
    log_.Printf("posecastd: error rig_load rig=default problem=\"%s\"", error.c_str());
    return false;
  }
  for (const RigConfig& r : config_.rigs) {
    if (!engine_->AddRig(r, &error)) {
      log_.Printf("posecastd: error rig_load rig=%s problem=\"%s\"", r.name.c_str(), error.c_str());
      return false;
    }
  }
  std::vector<std::string> problems;
  if (!engine_->AddGraph({"default", "default", "default"}, &problems)) {
    for (const std::string& p : problems) log_.Printf("posecastd: error graph_load problem=\"%s\"", p.c_str());
    return false;
  }
  for (const GraphConfig& g : config_.graphs) {
    if (!engine_->AddGraph(g, &problems)) {
      for (const std::string& p : problems) log_.Printf("posecastd: error graph_load problem=\"%s\"", p.c_str());
      return false;
    }
  }

  // Entities: the state directory first (ids and parameter values survive restarts), then
  // whatever the config declares that the state did not hold.
  if (config_.state_dir) {
    std::optional<EngineSnapshot> state = ReadStateFile(*config_.state_dir, &error);
    if (!state && !error.empty()) {
      log_.Printf("posecastd: error state_read problem=\"%s\" (starting from the config)", error.c_str());
    }
    if (state) {
      for (const EngineSnapshot::Entity& e : state->entities) {
        CreateOptions options;
        options.id = e.id;
        options.graph_state = e.graph_state;
        const CreateResult r = engine_->Create(e.config, options);
        if (r.id == 0) {
          log_.Printf("posecastd: warn state_entity_skipped name=%s problem=\"%s\"", e.config.id.c_str(), r.error.c_str());
          continue;
        }
        if (!r.warning.empty()) {
          log_.Printf("posecastd: warn graph_state_refused id=%u name=%s problem=\"%s\"", r.id,
                      e.config.id.c_str(), r.warning.c_str());
        }
        log_.Printf("posecastd: info entity_restored id=%u name=%s graph=%s graph_state=%s", r.id,
                    e.config.id.c_str(), e.config.graph.c_str(),
                    r.graph_state_restored ? "restored" : (e.graph_state.empty() ? "none" : "fresh"));
      }
      engine_->RestoreNextId(state->next_id);
    }
    state_writer_ = std::make_unique<StateWriter>(*config_.state_dir, &log_);
    // The tick only copies into preallocated shadows and kicks the writer thread, which builds
    // the snapshot (strings, graph bytes) and writes it: nothing allocates on the tick thread.
    Engine* engine = engine_.get();
    state_writer_->SetSource([engine] { return engine->CollectSnapshot(); });
    StateWriter* writer = state_writer_.get();
    engine_->set_snapshot_ready(config_.state_interval_ns, [writer] { writer->Kick(); });
  }
  const std::vector<EntityConfig> wanted = DeclaredEntities(config_);
  for (const EntityConfig& w : wanted) declared_.push_back(w.id);
  for (const EntityConfig& w : wanted) {
    if (engine_->FindEntityByName(w.id) != 0) continue;
    const uint32_t id = engine_->CreateEntity(w, 0, &error);
    if (id == 0) {
      log_.Printf("posecastd: error entity_create problem=\"%s\"", error.c_str());
      return false;
    }
    log_.Printf("posecastd: info entity_created id=%u name=%s graph=%s", id, w.id.c_str(), w.graph.c_str());
  }

  log_.Printf("posecastd: info config tick_rate_hz=%d workers=%d threads=%d max_clients=%d entities=%zu state_dir=%s",
              config_.tick_rate_hz, options.workers, engine_->threads(), config_.limits.max_clients,
              engine_->catalog()->entities.size(),
              config_.state_dir ? config_.state_dir->string().c_str() : "off");
  log_.Flush();

  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) {
    log_.Printf("posecastd: error eventfd problem=\"cannot create\"");
    return false;
  }
  wake_.assign(wake_fd_);
  const int fd = wake_fd_;
  engine_->set_on_frames([fd] {
    const uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(fd, &one, sizeof(one));
  });
  signals_.add(SIGTERM);
  signals_.add(SIGINT);
  signals_.add(SIGHUP);
  WaitSignal();
  WaitWake();
  DoAccept();
  if (metrics_acceptor_) DoAcceptMetrics();
  return true;
}

void Server::WaitSignal() {
  signals_.async_wait([this](std::error_code ec, int signal) {
    if (ec) return;
    if (signal == SIGHUP) {
      log_.Printf("posecastd: info signal name=SIGHUP action=reload");
      // On the I/O thread: files, graphs and new instances are built here; the tick only
      // applies the prepared changes (no allocation there).
      Reload();
      WaitSignal();
      return;
    }
    log_.Printf("posecastd: info signal name=%s action=shutdown", signal == SIGTERM ? "SIGTERM" : "SIGINT");
    RequestStop();
  });
}

void Server::WaitWake() {
  wake_.async_read_some(asio::buffer(&wake_value_, sizeof(wake_value_)),
                        [this](std::error_code ec, size_t) {
                          if (ec) return;
                          for (auto& [id, session] : sessions_) session->KickWrite();
                          if (udp_) udp_->Flush(clock_.NowNs());
                          WaitWake();
                        });
}

void Server::DoAccept() {
  acceptor_.async_accept([this](std::error_code ec, asio::ip::tcp::socket socket) {
    if (!acceptor_.is_open()) return;
    if (!ec) {
      counters_.accepted.fetch_add(1);
      if (static_cast<int>(sessions_.size()) >= config_.limits.max_clients) {
        counters_.refused_full.fetch_add(1);
        auto session = std::make_shared<Session>(*services_, std::move(socket), next_session_id_++);
        sessions_[session->id()] = session;
        session->Start();
        session->Fail(protocol::ErrorCode::kServerFull, "too many clients", "server_full");
      } else {
        auto session = std::make_shared<Session>(*services_, std::move(socket), next_session_id_++);
        sessions_[session->id()] = session;
        log_.Printf("posecastd: info session_open session=%llu peer=%s",
                    static_cast<unsigned long long>(session->id()), session->peer().c_str());
        session->Start();
      }
    }
    DoAccept();
  });
}

void Server::DoAcceptMetrics() {
  metrics_acceptor_->async_accept([this](std::error_code ec, asio::ip::tcp::socket socket) {
    if (!metrics_acceptor_->is_open()) return;
    if (!ec) std::make_shared<MetricsConnection>(*this, std::move(socket))->Start();
    DoAcceptMetrics();
  });
}

void Server::Remove(uint64_t id, const std::string& reason) {
  counters_.CountDisconnect(reason);
  log_.Printf("posecastd: info session_closed session=%llu reason=%s",
              static_cast<unsigned long long>(id), reason.c_str());
  // Deferred: the session may be inside one of its own handlers.
  asio::post(io_, [this, id] { sessions_.erase(id); });
}

void Server::RequestStop() {
  stop_.store(true);
}

void Server::Reload() {
  counters_.reloads.fetch_add(1);
  if (!config_path_) {
    log_.Printf("posecastd: info reload skipped=no_config_file");
    return;
  }
  ConfigResult result = LoadConfigFile(*config_path_);
  if (!result.config) {
    for (const std::string& p : result.problems) {
      log_.Printf("posecastd: error reload_refused problem=\"%s\"", p.c_str());
    }
    return;
  }
  // A partial reload (some entity could not be created) still changed the entities: the
  // config's bindings then follow what exists.
  const std::string label = config_path_->filename().string();
  if (ApplyReload(*engine_, *result.config, label, &declared_, log_) == ReloadOutcome::kRefused) {
    return;
  }
  if (on_reload_) on_reload_(*result.config);
}

int Server::Run(int64_t for_ns) {
  engine_->StartClock();
  std::thread io_thread([this] { io_.run(); });
  engine_->Run(stop_, for_ns);
  // Shutdown: persist, stop accepting, end every session, let the context drain.
  if (state_writer_) {
    if (state_writer_->WriteNow(engine_->Snapshot())) {
      log_.Printf("posecastd: info state_written dir=%s", config_.state_dir->string().c_str());
    }
  }
  asio::post(io_, [this] {
    std::error_code ec;
    acceptor_.close(ec);
    if (udp_) udp_->Close();
    if (metrics_acceptor_) metrics_acceptor_->close(ec);
    signals_.cancel(ec);
    wake_.close(ec);
    std::vector<std::shared_ptr<Session>> live;
    for (auto& [id, s] : sessions_) live.push_back(s);
    for (auto& s : live) s->Stop("shutdown");
  });
  io_thread.join();
  wake_fd_ = -1;

  const SampleWindow::Summary d = engine_->TickDurations();
  const SampleWindow::Summary j = engine_->TickJitter();
  const EngineCounters& c = engine_->counters();
  log_.Printf("posecastd: tick statistics: ticks=%" PRIu64 " rate_hz=%d overruns=%" PRIu64
              " skipped=%" PRIu64 " duration_us p50=%.1f p90=%.1f p99=%.1f max=%.1f"
              " jitter_us p50=%.1f p99=%.1f max=%.1f frames_sent=%" PRIu64 " frames_dropped=%" PRIu64,
              c.ticks.load(), engine_->tick_rate_hz(), engine_->overruns(), engine_->skipped_ticks(),
              d.p50_us, d.p90_us, d.p99_us, d.max_us, j.p50_us, j.p99_us, j.max_us,
              c.frames_sent.load(), c.frames_dropped.load());
  log_.Flush();
  return 0;
}

std::string Server::MetricsText() {
  std::ostringstream out;
  const EngineCounters& c = engine_->counters();
  auto metric = [&](const char* name, const char* type, const char* help, auto value) {
    out << "# HELP " << name << " " << help << "\n# TYPE " << name << " " << type << "\n"
        << name << " " << value << "\n";
  };
  metric("posecast_ticks_total", "counter", "Ticks run.", c.ticks.load());
  metric("posecast_tick_rate_hz", "gauge", "Configured tick rate.", engine_->tick_rate_hz());
  metric("posecast_tick_overruns_total", "counter", "Ticks whose work ended after the next deadline.", engine_->overruns());
  metric("posecast_ticks_skipped_total", "counter", "Ticks skipped to catch up after overruns.", engine_->skipped_ticks());
  auto summary = [&](const char* name, const char* help, const SampleWindow::Summary& s) {
    out << "# HELP " << name << " " << help << "\n# TYPE " << name << " summary\n";
    out << name << "{quantile=\"0.5\"} " << s.p50_us * 1e-6 << "\n";
    out << name << "{quantile=\"0.9\"} " << s.p90_us * 1e-6 << "\n";
    out << name << "{quantile=\"0.99\"} " << s.p99_us * 1e-6 << "\n";
    out << name << "{quantile=\"1\"} " << s.max_us * 1e-6 << "\n";
    out << name << "_count " << s.count << "\n";
  };
  summary("posecast_tick_duration_seconds", "Tick work time (commands, evaluate, quantise, encode, enqueue) over the recent window.", engine_->TickDurations());
  summary("posecast_tick_to_wire_seconds", "Tick start to the last byte of that tick's frame handed to a client's socket (TCP write done, UDP datagrams sent), over the recent window.", tick_to_wire_.Summarize());
  const StageDurations stages = engine_->Stages();
  out << "# HELP posecast_tick_stage_seconds Wall time of each pass of the tick over the recent window: evaluate (graphs, FK, pose history), quantise (acknowledgements, demand, stream quantisation), encode (frames into outboxes).\n"
         "# TYPE posecast_tick_stage_seconds summary\n";
  for (const auto& [name, st] : {std::pair<const char*, const SampleWindow::Summary&>{"evaluate", stages.evaluate},
                                 {"quantise", stages.quantise}, {"encode", stages.encode}}) {
    out << "posecast_tick_stage_seconds{stage=\"" << name << "\",quantile=\"0.5\"} " << st.p50_us * 1e-6 << "\n";
    out << "posecast_tick_stage_seconds{stage=\"" << name << "\",quantile=\"0.99\"} " << st.p99_us * 1e-6 << "\n";
    out << "posecast_tick_stage_seconds_count{stage=\"" << name << "\"} " << st.count << "\n";
  }
  summary("posecast_tick_jitter_seconds", "Tick start lateness against its absolute deadline over the recent window.", engine_->TickJitter());
  metric("posecast_clients", "gauge", "Connected TCP sessions.", sessions_.size());
  metric("posecast_entities", "gauge", "Live entities.", c.entities.load());
  metric("posecast_subscriptions", "gauge", "Subscribed (client, entity) pairs.", c.subscriptions.load());
  out << "# HELP posecast_bytes_sent_total Frame bytes queued per encoding.\n# TYPE posecast_bytes_sent_total counter\n"
      << "posecast_bytes_sent_total{encoding=\"raw\"} " << c.bytes_raw.load() << "\n"
      << "posecast_bytes_sent_total{encoding=\"compact\"} " << c.bytes_compact.load() << "\n";
  out << "# HELP posecast_frame_bytes_total Frame bytes queued per transport (datagram headers included).\n"
         "# TYPE posecast_frame_bytes_total counter\n"
      << "posecast_frame_bytes_total{transport=\"tcp\"} " << c.bytes_tcp.load() << "\n"
      << "posecast_frame_bytes_total{transport=\"udp\"} " << c.bytes_udp.load() << "\n";
  metric("posecast_poses_quantised_total", "counter", "Poses quantised for the stream (only entities somebody streams compact).", c.quantised.load());
  metric("posecast_block_cache_hits_total", "counter", "Compact blocks copied from an entity's block cache (another receiver had the same baselines this tick).", c.block_cache_hits.load());
  metric("posecast_block_cache_misses_total", "counter", "Compact blocks coded (no receiver before had the same baselines this tick).", c.block_cache_misses.load());
  metric("posecast_bytes_written_total", "counter", "Bytes written to TCP sockets.", counters_.bytes_written.load());
  metric("posecast_frames_sent_total", "counter", "Frames queued to subscribers.", c.frames_sent.load());
  metric("posecast_frames_dropped_total", "counter", "Queued frames overwritten because a client was slow.", c.frames_dropped.load());
  metric("posecast_keyframes_total", "counter", "Compact blocks sent without a baseline.", c.keyframes.load());
  metric("posecast_events_sent_total", "counter", "Graph events sent in Events messages.", c.events_sent.load());
  metric("posecast_events_dropped_total", "counter", "Graph events dropped (a client's event queue was full).", c.events_dropped.load());
  metric("posecast_state_captures_skipped_total", "counter", "State captures skipped because the writer still held the previous one.", c.snapshots_skipped.load());
  metric("posecast_raw_fallbacks_total", "counter", "Compact blocks sent raw (pose not representable).", c.raw_fallbacks.load());
  metric("posecast_encode_errors_total", "counter", "Blocks that could not be encoded.", c.encode_errors.load());
  metric("posecast_decode_errors_total", "counter", "Client messages that failed to decode.", counters_.decode_errors.load());
  metric("posecast_messages_received_total", "counter", "Client messages received.", counters_.messages_received.load());
  metric("posecast_control_refused_total", "counter", "Control requests or controller hellos refused.", counters_.refused_control.load());
  metric("posecast_connections_accepted_total", "counter", "TCP connections accepted.", counters_.accepted.load());
  metric("posecast_connections_refused_full_total", "counter", "Connections refused at the client limit.", counters_.refused_full.load());
  metric("posecast_reloads_total", "counter", "SIGHUP reloads.", counters_.reloads.load());
  metric("posecast_log_lines_dropped_total", "counter", "Log lines dropped (ring full).", log_.dropped());
  {
    std::lock_guard<std::mutex> lock(counters_.disconnect_mutex);
    out << "# HELP posecast_disconnects_total Sessions ended, by reason.\n# TYPE posecast_disconnects_total counter\n";
    for (const auto& [reason, n] : counters_.disconnects) {
      out << "posecast_disconnects_total{reason=\"" << reason << "\"} " << n << "\n";
    }
  }
  if (udp_) out << udp_->core().MetricsText();
  return out.str();
}

}  // namespace posecast::daemon
