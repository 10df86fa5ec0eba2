// A posecastd client: connect, negotiate (hello, time sync), list entities, fetch rig info and
// assets by content hash (cached in memory and optionally on disk), subscribe, decode frames
// (raw or compact, acknowledging compact ones so the daemon codes against them) into a jitter
// buffer per entity, interpolate at render time, and reconnect after the daemon restarts.
// Single-threaded: call Poll() from one thread. No animation logic.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <glm/glm.hpp>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "client/lib/connection.h"
#include "client/lib/jitter_buffer.h"
#include "client/lib/udp_socket.h"
#include "protocol/datagram.h"
#include "protocol/frame.h"
#include "protocol/messages.h"
#include "protocol/palette_codec.h"
#include "protocol/stream_receiver.h"

namespace posecast::client {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual int64_t NowNs() = 0;
};
class SteadyClock final : public Clock {
 public:
  int64_t NowNs() override;
};

struct ClientOptions {
  std::string host = "127.0.0.1";
  uint16_t port = 7430;
  protocol::Role role = protocol::Role::kViewer;
  std::string token;
  std::string client_name = "posecast-client";
  bool subscribe = true;
  protocol::Encoding encoding = protocol::Encoding::kCompact;
  int rate_divisor = 1;
  int connect_timeout_ms = 2000;
  int request_timeout_ms = 3000;
  bool reconnect = true;
  double interpolation_delay_ticks = 2.0;  // fixed render delay when !adaptive_delay
  bool adaptive_delay = true;              // RenderTick() delay follows measured jitter
  PlayoutDelay::Options playout;
  int jitter_capacity = 16;  // frames held per entity
  // Frames over UDP (PROTOCOL.md §8): bind with the hello's cookie, prove the address with the
  // bind_ack's token, subscribe with transport udp. Without a bind_ack in bind_timeout_ms the
  // client streams over TCP (when udp_fallback_to_tcp) and says so in last_error().
  protocol::Transport transport = protocol::Transport::kTcp;
  // Where datagrams go: by default where the TCP connection went (host and port), unless the
  // daemon advertises another UDP endpoint (HelloAnswer). Set both to override (tests point
  // them at a proxy of the UDP port alone).
  std::string udp_host;   // empty: as above
  uint16_t udp_port = 0;  // 0: as above
  int bind_timeout_ms = 1000;
  bool udp_fallback_to_tcp = true;
  int keepalive_ms = 250;  // frame_ack keep-alive while bound
  std::optional<std::filesystem::path> asset_cache_dir;
};

struct RigState {
  std::string name;
  protocol::ContentHash hash{};
  std::vector<std::string> joint_names;
  protocol::RigCodec codec;
  float size_h = 1.0f;  // H: skinned vertices are within 1e-4 * H of the server's (scale 1)
};

struct EntityState {
  uint32_t id = 0;
  std::string name, rig, graph;
  const RigState* rig_state = nullptr;
  JitterBuffer frames;  // decoded poses (protocol::StreamReceiver decodes them)
};

// One decoded block, reported to on_frame (for tools measuring the stream).
struct FrameInfo {
  uint32_t entity_id = 0;
  uint32_t tick = 0;
  protocol::Encoding encoding = protocol::Encoding::kRaw;
  size_t bytes = 0;         // this block plus its share of the message and frame headers
  double latency_ns = 0.0;  // decode time minus the tick's server time (after time sync)
  bool keyframe = false;
};

class Client {
 public:
  explicit Client(ClientOptions options, Clock* clock = nullptr);

  // Connects and negotiates: hello, time sync, entity list, rig info, subscription.
  bool Connect(std::string* error);
  bool connected() const { return connection_.connected() && ready_; }
  // Closes the connection (and the UDP socket); no reconnect until the next Connect or Poll.
  void Disconnect();
  // Processes messages for up to timeout_ms. When the connection is gone and reconnect is on,
  // tries to reconnect (re-listing entities and re-subscribing). False when disconnected.
  bool Poll(int timeout_ms);

  // Controller requests (answered synchronously; frames arriving meanwhile are processed).
  bool SetParameter(uint32_t entity_id, const std::string& name, const protocol::ParamValue& value,
                    std::string* error);
  bool FireTrigger(uint32_t entity_id, const std::string& name, std::string* error);
  // Pose query: joint world transforms at a recent tick.
  bool QueryPose(uint32_t entity_id, uint32_t tick, std::vector<std::array<float, 12>>* joints,
                 std::string* error);
  // The whole answer (tick protocol::kNewestTick: the newest held): the tick answered, the
  // model matrix and the joints' world transforms, 3x4 column-major.
  bool QueryPose(uint32_t entity_id, uint32_t tick, protocol::PoseAnswer* answer,
                 std::string* error);
  // Hit query: the nearest hit of the query's ray at its tick (request_id is set here).
  bool QueryHit(protocol::HitQuery query, protocol::HitAnswer* answer, std::string* error);
  // Fetches a rig asset by content hash (memory cache, then the disk cache, then the daemon in
  // chunks; verified against the hash).
  bool FetchAsset(const protocol::ContentHash& hash, std::vector<uint8_t>* bytes,
                  std::string* error);

  const std::vector<std::unique_ptr<EntityState>>& entities() const { return entities_; }
  EntityState* FindEntity(uint32_t id);
  EntityState* FindEntityByName(const std::string& name);
  const RigState* FindRig(const std::string& name) const;

  // Server tick now (fractional, from time sync) and the tick to render (minus the delay).
  double ServerTickNow();
  // With adaptive_delay the delay is the playout delay (measured lateness + k * jitter, slewed).
  double RenderTick() {
    const double now = ServerTickNow();
    return now -
           (options_.adaptive_delay ? playout_.Update(now) : options_.interpolation_delay_ticks);
  }
  // Interpolated palette and model matrix of an entity at a fractional tick.
  bool Sample(uint32_t entity_id, double tick, std::span<glm::mat4> palette, glm::mat4* model,
              JitterBuffer::SampleInfo* info = nullptr);

  // UDP path, public so simulations can drive it without sockets: one received datagram
  // (false: rejected or replayed, nothing changed), and the periodic work (bind resends,
  // keep-alives). With datagram_sender set, outgoing datagrams go there instead of the socket.
  bool HandleDatagram(std::span<const uint8_t> datagram);
  void ServiceUdp();
  void BeginUdpBind();
  bool udp_bound() const { return udp_state_ == UdpState::kBound; }
  std::function<void(std::span<const uint8_t>)> datagram_sender;
  // Sets up entities and rigs as Connect would, without a daemon (simulations): frames then
  // arrive through HandleDatagram.
  void AttachOffline(const protocol::HelloAnswer& hello,
                     const std::vector<protocol::EntityEntry>& entities,
                     const std::vector<protocol::RigInfo>& rigs);
  void SetTimeReference(double offset_ns, uint32_t ref_tick, int64_t ref_tick_start_ns);
  protocol::Transport transport() const { return transport_; }
  PlayoutDelay& playout() { return playout_; }
  struct UdpStats {
    uint64_t datagrams = 0, bytes = 0, rejected = 0, replayed = 0, acks_sent = 0;
    uint64_t damaged = 0;  // checksum failed (among rejected)
  };
  const UdpStats& udp_stats() const { return udp_stats_; }

  std::function<void(const FrameInfo&)> on_frame;
  int reconnects() const { return reconnects_; }
  uint16_t tick_rate_hz() const { return tick_rate_hz_; }
  double clock_offset_ns() const { return offset_ns_; }
  double rtt_ns() const { return rtt_ns_; }
  uint64_t bytes_received() const { return connection_.bytes_received(); }
  uint64_t frames_decoded() const { return frames_decoded_; }
  uint64_t decode_failures() const { return decode_failures_; }
  const std::string& last_error() const { return last_error_; }

 private:
  template <class Answer>
  bool Request(const auto& message, uint32_t request_id, Answer* answer, std::string* error);
  bool Dispatch(const protocol::MessageView& view, std::span<const uint8_t> framed);
  void OnFrame(const protocol::MessageView& view, size_t framed_bytes);
  // One frame body (TCP message or UDP datagram, `arrived_bytes` in all); acks go to ack_.acks.
  void AcceptFrame(std::span<const uint8_t> body, size_t arrived_bytes);
  void SetupEntity(const protocol::EntityEntry& entry, RigState* rig);
  // Lists every entity (paged), fetching the RigInfo of rigs not known yet; adds entities not
  // known yet. False with *error when a request fails.
  bool ListEntities(std::string* error);
  void MaybeRefreshEntities();
  void SendUdp(std::span<const uint8_t> datagram);
  void SendUdpAcks();
  void DrainUdp();
  enum class UdpState : uint8_t { kOff, kBinding, kBound };
  void OnPong(const protocol::Pong& pong);
  bool SyncTime(std::string* error);
  void MaybePing();

  ClientOptions options_;
  SteadyClock steady_;
  Clock* clock_;
  Connection connection_;
  bool ready_ = false;
  uint32_t next_request_ = 1;
  uint16_t tick_rate_hz_ = 60;
  int64_t period_ns_ = 16'666'667;
  std::map<std::string, std::unique_ptr<RigState>> rigs_;
  std::vector<std::unique_ptr<EntityState>> entities_;
  std::unordered_map<uint32_t, EntityState*> by_id_;
  protocol::StreamReceiver receiver_;
  bool refresh_entities_ = false;  // blocks of an entity not listed yet arrived
  int64_t next_refresh_ns_ = 0;
  std::map<protocol::ContentHash, std::vector<uint8_t>> assets_;
  // Time sync: server = client + offset. Tick reference from the best pong.
  double offset_ns_ = 0.0, rtt_ns_ = 0.0;
  bool synced_ = false;
  uint32_t ref_tick_ = 0;
  int64_t ref_tick_start_ns_ = 0;
  int64_t next_ping_ns_ = 0;
  uint32_t next_ping_id_ = 1;
  int64_t next_reconnect_ns_ = 0;
  int reconnects_ = 0;
  uint64_t frames_decoded_ = 0, decode_failures_ = 0;
  std::string last_error_;
  protocol::FrameAck ack_;
  std::vector<uint8_t> ack_bytes_;
  // UDP.
  protocol::Transport transport_ = protocol::Transport::kTcp;
  UdpSocket udp_;
  UdpState udp_state_ = UdpState::kOff;
  uint64_t session_id_ = 0;
  protocol::UdpCookie cookie_{}, address_token_{};
  protocol::SequenceWindow rx_window_;
  uint16_t tx_sequence_ = 0;
  int64_t next_bind_ns_ = 0, next_keepalive_ns_ = 0;
  std::vector<uint8_t> datagram_buffer_;
  protocol::DatagramFrameAck udp_ack_;
  UdpStats udp_stats_;
  PlayoutDelay playout_;
};

// Parses "HOST:PORT". False on error.
bool ParseAddress(const std::string& text, std::string* host, uint16_t* port);

}  // namespace posecast::client
