#include "client/lib/client.h"

#include <poll.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <fstream>
#include <sstream>

#include "protocol/crypto.h"
#include "protocol/frame.h"
#include "protocol/message_serialize.h"

namespace posecast::client {

using protocol::MessageType;
using protocol::MessageView;
using protocol::WireError;

int64_t SteadyClock::NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

bool ParseAddress(const std::string& text, std::string* host, uint16_t* port) {
  const size_t colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 >= text.size()) return false;
  std::string h = text.substr(0, colon);
  if (h.size() > 2 && h.front() == '[' && h.back() == ']') h = h.substr(1, h.size() - 2);
  unsigned value = 0;
  const char* begin = text.data() + colon + 1;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (ec != std::errc() || ptr != end || value == 0 || value > 65535) return false;
  *host = h;
  *port = static_cast<uint16_t>(value);
  return true;
}

Client::Client(ClientOptions options, Clock* clock)
    : options_(std::move(options)), clock_(clock != nullptr ? clock : &steady_) {
  ack_.acks.reserve(protocol::kMaxListIds);
  ack_bytes_.resize(protocol::kMessageHeaderBytes + 2 + 8 * protocol::kMaxListIds);
  datagram_buffer_.resize(2048);
  udp_ack_.acks.reserve(protocol::kMaxDatagramAcks);
  playout_ = PlayoutDelay(options_.playout);
}

EntityState* Client::FindEntity(uint32_t id) {
  const auto it = by_id_.find(id);
  return it == by_id_.end() ? nullptr : it->second;
}

EntityState* Client::FindEntityByName(const std::string& name) {
  for (auto& e : entities_) {
    if (e->name == name) return e.get();
  }
  return nullptr;
}

const RigState* Client::FindRig(const std::string& name) const {
  const auto it = rigs_.find(name);
  return it == rigs_.end() ? nullptr : it->second.get();
}

template <class Answer>
bool Client::Request(const auto& message, uint32_t request_id, Answer* answer, std::string* error) {
  if (!connection_.Send(message)) {
    *error = "send failed: " + connection_.last_error();
    return false;
  }
  const int64_t deadline = clock_->NowNs() + int64_t{options_.request_timeout_ms} * 1'000'000;
  while (true) {
    const int64_t left_ms = (deadline - clock_->NowNs()) / 1'000'000;
    if (left_ms <= 0) {
      *error = std::string("no answer to ") + protocol::ToString(message.kType) + " in time";
      return false;
    }
    MessageView view;
    std::span<const uint8_t> framed;
    const auto result = connection_.Receive(static_cast<int>(left_ms), &view, &framed);
    if (result == Connection::Result::kTimeout) continue;
    if (result != Connection::Result::kMessage) {
      *error = "connection lost: " + connection_.last_error();
      return false;
    }
    if (view.type == MessageType::kError) {
      protocol::Error e;
      if (protocol::DecodeMessage(view, e) == WireError::kNone &&
          (e.request_id == request_id || e.request_id == 0)) {
        *error = std::string(protocol::ToString(e.code)) + ": " + e.text;
        return false;
      }
      continue;
    }
    if (view.type == Answer::kType) {
      Answer a;
      if (protocol::DecodeMessage(view, a) != WireError::kNone) {
        *error = std::string("malformed ") + protocol::ToString(Answer::kType);
        return false;
      }
      if constexpr (requires { a.request_id; }) {
        if (a.request_id != request_id) continue;
      }
      *answer = std::move(a);
      return true;
    }
    Dispatch(view, framed);
  }
}

void Client::OnPong(const protocol::Pong& pong) {
  const int64_t now = clock_->NowNs();
  const double rtt = static_cast<double>(now - static_cast<int64_t>(pong.client_time_ns));
  if (rtt < 0) return;
  // Keep the sample with the smallest round trip (least queueing), refreshed when close to it.
  if (!synced_ || rtt <= rtt_ns_ * 1.25 + 200'000.0) {
    offset_ns_ = static_cast<double>(pong.server_time_ns) -
                 (static_cast<double>(pong.client_time_ns) + rtt / 2.0);
    rtt_ns_ = synced_ ? std::min(rtt_ns_, rtt) : rtt;
    ref_tick_ = pong.server_tick;
    ref_tick_start_ns_ = static_cast<int64_t>(pong.tick_start_ns);
    synced_ = true;
  }
}

bool Client::SyncTime(std::string* error) {
  for (int i = 0; i < 5; ++i) {
    protocol::Ping ping;
    ping.ping_id = next_ping_id_++;
    ping.client_time_ns = static_cast<uint64_t>(clock_->NowNs());
    protocol::Pong pong;
    // Pings carry no request id: match on ping_id via a filtered wait.
    if (!connection_.Send(ping)) {
      *error = "send failed";
      return false;
    }
    const int64_t deadline = clock_->NowNs() + int64_t{options_.request_timeout_ms} * 1'000'000;
    bool got = false;
    while (!got) {
      const int64_t left_ms = (deadline - clock_->NowNs()) / 1'000'000;
      if (left_ms <= 0) {
        *error = "no pong in time";
        return false;
      }
      MessageView view;
      std::span<const uint8_t> framed;
      const auto result = connection_.Receive(static_cast<int>(left_ms), &view, &framed);
      if (result == Connection::Result::kTimeout) continue;
      if (result != Connection::Result::kMessage) {
        *error = "connection lost: " + connection_.last_error();
        return false;
      }
      if (view.type == MessageType::kPong &&
          protocol::DecodeMessage(view, pong) == WireError::kNone && pong.ping_id == ping.ping_id) {
        OnPong(pong);
        got = true;
      } else {
        Dispatch(view, framed);
      }
    }
  }
  next_ping_ns_ = clock_->NowNs() + 1'000'000'000;
  return true;
}

void Client::SetupEntity(const protocol::EntityEntry& entry, RigState* rig) {
  if (FindEntity(entry.entity_id) != nullptr) return;
  auto e = std::make_unique<EntityState>();
  e->id = entry.entity_id;
  e->name = entry.name;
  e->rig = entry.rig;
  e->graph = entry.graph;
  e->rig_state = rig;
  e->frames =
      JitterBuffer(rig->codec.num_joints(), rig->codec.num_morph_weights, options_.jitter_capacity);
  receiver_.Add(entry.entity_id, rig->codec);
  by_id_[e->id] = e.get();
  entities_.push_back(std::move(e));
}

bool Client::ListEntities(std::string* error) {
  uint32_t after = 0;
  while (true) {
    protocol::EntityListRequest request;
    request.request_id = next_request_++;
    request.after_id = after;
    protocol::EntityList list;
    if (!Request(request, request.request_id, &list, error)) return false;
    for (const protocol::EntityEntry& entry : list.entities) {
      auto it = rigs_.find(entry.rig);
      if (it == rigs_.end()) {
        protocol::RigInfoRequest rig_request;
        rig_request.request_id = next_request_++;
        rig_request.rig = entry.rig;
        protocol::RigInfo info;
        if (!Request(rig_request, rig_request.request_id, &info, error)) return false;
        auto rig = std::make_unique<RigState>();
        rig->name = info.rig;
        rig->hash = info.content_hash;
        rig->joint_names = std::move(info.joint_names);
        rig->codec = std::move(info.codec);
        rig->size_h = info.size_h;
        it = rigs_.emplace(entry.rig, std::move(rig)).first;
      }
      SetupEntity(entry, it->second.get());
    }
    if (list.complete || list.entities.empty()) return true;
    after = list.entities.back().entity_id;
  }
}

void Client::MaybeRefreshEntities() {
  // Blocks of an entity we do not know (created after our list): re-read the list, at most
  // once a second.
  if (!refresh_entities_) return;
  const int64_t now = clock_->NowNs();
  if (now < next_refresh_ns_) return;
  refresh_entities_ = false;
  next_refresh_ns_ = now + 1'000'000'000;
  std::string error;
  if (!ListEntities(&error)) last_error_ = "entity list refresh: " + error;
}

void Client::AttachOffline(const protocol::HelloAnswer& hello,
                           const std::vector<protocol::EntityEntry>& entities,
                           const std::vector<protocol::RigInfo>& rigs) {
  entities_.clear();
  by_id_.clear();
  receiver_.Clear();
  tick_rate_hz_ = hello.tick_rate_hz;
  period_ns_ = 1'000'000'000 / std::max<int>(1, hello.tick_rate_hz);
  session_id_ = hello.session_id;
  cookie_ = hello.udp_cookie;
  for (const protocol::RigInfo& info : rigs) {
    auto rig = std::make_unique<RigState>();
    rig->name = info.rig;
    rig->hash = info.content_hash;
    rig->joint_names = info.joint_names;
    rig->codec = info.codec;
    rig->size_h = info.size_h;
    rigs_[info.rig] = std::move(rig);
  }
  for (const protocol::EntityEntry& entry : entities) {
    const auto it = rigs_.find(entry.rig);
    if (it != rigs_.end()) SetupEntity(entry, it->second.get());
  }
  transport_ = protocol::Transport::kUdp;
  rx_window_.Reset();
  udp_state_ = UdpState::kOff;
  ready_ = true;
}

void Client::SetTimeReference(double offset_ns, uint32_t ref_tick, int64_t ref_tick_start_ns) {
  offset_ns_ = offset_ns;
  ref_tick_ = ref_tick;
  ref_tick_start_ns_ = ref_tick_start_ns;
  synced_ = true;
}

bool Client::Connect(std::string* error) {
  ready_ = false;
  synced_ = false;
  entities_.clear();
  by_id_.clear();
  receiver_.Clear();
  refresh_entities_ = false;
  udp_.Close();
  udp_state_ = UdpState::kOff;
  rx_window_.Reset();
  playout_.Reset();
  transport_ = protocol::Transport::kTcp;
  if (!connection_.Connect(options_.host, options_.port, options_.connect_timeout_ms, error)) {
    return false;
  }
  protocol::Hello hello;
  hello.role = options_.role;
  hello.token = options_.token;
  hello.client_name = options_.client_name;
  protocol::HelloAnswer answer;
  if (!Request(hello, 0, &answer, error)) {
    connection_.Close();
    return false;
  }
  tick_rate_hz_ = answer.tick_rate_hz;
  period_ns_ = 1'000'000'000 / std::max<int>(1, answer.tick_rate_hz);
  session_id_ = answer.session_id;
  cookie_ = answer.udp_cookie;
  if (!SyncTime(error)) {
    connection_.Close();
    return false;
  }
  if (!ListEntities(error)) {
    connection_.Close();
    return false;
  }
  if (options_.subscribe && options_.transport == protocol::Transport::kUdp) {
    // Bind first so the first frames already reach a proven address.
    // Where the TCP connection went, unless the daemon advertises another endpoint (or the
    // options override it).
    uint16_t port = options_.port;
    std::string host = options_.host;
    if (answer.udp_mode == protocol::UdpMode::kAdvertised) {
      host = answer.udp_host;
      port = answer.udp_port;
    }
    if (options_.udp_port != 0) port = options_.udp_port;
    if (!options_.udp_host.empty()) host = options_.udp_host;
    std::string why;
    if (answer.udp_mode == protocol::UdpMode::kNone) {
      why = "the daemon offers no UDP stream";
    } else if (udp_.Open(host, port, &why)) {
      BeginUdpBind();
      const int64_t until = clock_->NowNs() + int64_t{options_.bind_timeout_ms} * 1'000'000;
      while (udp_state_ != UdpState::kBound && clock_->NowNs() < until) {
        pollfd p{udp_.fd(), POLLIN, 0};
        ::poll(&p, 1, 20);
        DrainUdp();
        ServiceUdp();
      }
      if (udp_state_ != UdpState::kBound)
        why = "no bind answer from " + host + ":" + std::to_string(port);
    }
    if (udp_state_ == UdpState::kBound) {
      transport_ = protocol::Transport::kUdp;
    } else {
      udp_.Close();
      udp_state_ = UdpState::kOff;
      if (!options_.udp_fallback_to_tcp) {
        *error = "UDP: " + why;
        connection_.Close();
        return false;
      }
      last_error_ = "UDP unavailable (" + why + "): streaming over TCP";
    }
  }
  if (options_.subscribe) {
    protocol::Subscribe sub;
    sub.request_id = next_request_++;
    sub.encoding = static_cast<uint8_t>(options_.encoding);
    sub.rate_divisor = static_cast<uint8_t>(std::clamp(options_.rate_divisor, 1, 60));
    sub.transport = transport_;
    protocol::Ok ok;
    if (!Request(sub, sub.request_id, &ok, error)) {
      connection_.Close();
      return false;
    }
  }
  ready_ = true;
  return true;
}

void Client::Disconnect() {
  connection_.Close();
  udp_.Close();
  udp_state_ = UdpState::kOff;
  ready_ = false;
}

void Client::MaybePing() {
  const int64_t now = clock_->NowNs();
  if (now < next_ping_ns_) return;
  next_ping_ns_ = now + 1'000'000'000;
  protocol::Ping ping;
  ping.ping_id = next_ping_id_++;
  ping.client_time_ns = static_cast<uint64_t>(now);
  connection_.Send(ping);
}

bool Client::Poll(int timeout_ms) {
  if (!connected()) {
    if (!options_.reconnect) return false;
    const int64_t now = clock_->NowNs();
    if (now < next_reconnect_ns_) {
      const int64_t wait_ms = std::min<int64_t>(timeout_ms, (next_reconnect_ns_ - now) / 1'000'000);
      if (wait_ms > 0) {
        struct timespec ts {
          static_cast<time_t>(wait_ms / 1000), static_cast<long>((wait_ms % 1000) * 1'000'000)
        };
        nanosleep(&ts, nullptr);
      }
      return false;
    }
    std::string error;
    if (!Connect(&error)) {
      last_error_ = error;
      next_reconnect_ns_ = clock_->NowNs() + 250'000'000;
      return false;
    }
    ++reconnects_;
  }
  const int64_t deadline = clock_->NowNs() + int64_t{timeout_ms} * 1'000'000;
  while (connection_.connected()) {
    MaybePing();
    MaybeRefreshEntities();
    const int64_t left_ms = std::max<int64_t>(0, (deadline - clock_->NowNs()) / 1'000'000);
    MessageView view;
    std::span<const uint8_t> framed;
    if (udp_.open()) {
      // Both sockets: drain UDP, take TCP messages already there, else wait on either.
      DrainUdp();
      ServiceUdp();
      const auto result = connection_.Receive(0, &view, &framed);
      if (result == Connection::Result::kMessage) {
        Dispatch(view, framed);
        if (clock_->NowNs() >= deadline) break;
        continue;
      }
      if (result != Connection::Result::kTimeout) {
        last_error_ = connection_.last_error();
        ready_ = false;
        return false;
      }
      if (left_ms <= 0) break;
      pollfd fds[2] = {{connection_.fd(), POLLIN, 0}, {udp_.fd(), POLLIN, 0}};
      ::poll(fds, 2, static_cast<int>(std::min<int64_t>(left_ms, options_.keepalive_ms)));
      continue;
    }
    const auto result = connection_.Receive(static_cast<int>(left_ms), &view, &framed);
    if (result == Connection::Result::kTimeout) break;
    if (result != Connection::Result::kMessage) {
      last_error_ = connection_.last_error();
      ready_ = false;
      return false;
    }
    Dispatch(view, framed);
    if (clock_->NowNs() >= deadline) break;
  }
  return connected();
}

bool Client::Dispatch(const MessageView& view, std::span<const uint8_t> framed) {
  switch (view.type) {
    case MessageType::kPaletteFrame:
      OnFrame(view, framed.size());
      return true;
    case MessageType::kPong: {
      protocol::Pong pong;
      if (protocol::DecodeMessage(view, pong) == WireError::kNone) OnPong(pong);
      return true;
    }
    case MessageType::kError: {
      protocol::Error e;
      if (protocol::DecodeMessage(view, e) == WireError::kNone) {
        last_error_ = std::string(protocol::ToString(e.code)) + ": " + e.text;
      }
      return true;
    }
    default:
      return true;  // answers nobody waits for any more, events
  }
}

void Client::OnFrame(const MessageView& view, size_t framed_bytes) {
  AcceptFrame(view.payload, framed_bytes);
  if (!ack_.acks.empty()) {
    size_t written = 0;
    if (protocol::EncodeMessage(ack_, ack_bytes_, written) == WireError::kNone) {
      connection_.SendBytes(std::span<const uint8_t>(ack_bytes_.data(), written));
    }
  }
}

void Client::AcceptFrame(std::span<const uint8_t> body, size_t arrived_bytes) {
  ack_.acks.clear();
  protocol::FrameView frame;
  if (protocol::ReadFrame(body, frame) != WireError::kNone || frame.block_count == 0) {
    ++decode_failures_;
    return;
  }
  playout_.Observe(frame.tick, ServerTickNow());
  const int64_t now = clock_->NowNs();
  const double tick_time =
      static_cast<double>(ref_tick_start_ns_) +
      static_cast<double>(static_cast<int64_t>(frame.tick) - static_cast<int64_t>(ref_tick_)) *
          static_cast<double>(period_ns_);
  const double latency = static_cast<double>(now) + offset_ns_ - tick_time;
  protocol::StreamReceiver::FrameStats stats;
  receiver_.AcceptFrame(
      body, arrived_bytes,
      [&](const protocol::ReceivedPose& pose) {
        ++frames_decoded_;
        if (EntityState* e = FindEntity(pose.entity_id)) {
          if (JitterBuffer::Frame* slot = e->frames.Insert(pose.tick)) {
            std::copy(pose.palette.begin(), pose.palette.end(), slot->palette.begin());
            slot->model = pose.model;
            std::copy(pose.morph_weights.begin(), pose.morph_weights.end(), slot->morphs.begin());
          }
        }
        if (!on_frame) return;
        FrameInfo info;
        info.entity_id = pose.entity_id;
        info.tick = pose.tick;
        info.encoding = pose.encoding;
        info.bytes = pose.bytes;
        info.latency_ns = latency;
        info.keyframe = pose.keyframe;
        on_frame(info);
      },
      &stats, protocol::kMaxListIds);
  decode_failures_ += static_cast<uint64_t>(stats.rejected + stats.unknown_entity);
  if (stats.rejected > 0)
    last_error_ = std::string("block: ") + protocol::ToString(stats.last_error);
  if (stats.unknown_entity > 0) refresh_entities_ = true;
  ack_.acks = receiver_.acks();
}

bool Client::SetParameter(uint32_t entity_id, const std::string& name,
                          const protocol::ParamValue& value, std::string* error) {
  protocol::SetParameter m;
  m.request_id = next_request_++;
  m.entity_id = entity_id;
  m.name = name;
  m.value = value;
  protocol::Ok ok;
  return Request(m, m.request_id, &ok, error);
}

bool Client::FireTrigger(uint32_t entity_id, const std::string& name, std::string* error) {
  protocol::FireTrigger m;
  m.request_id = next_request_++;
  m.entity_id = entity_id;
  m.name = name;
  protocol::Ok ok;
  return Request(m, m.request_id, &ok, error);
}

bool Client::QueryPose(uint32_t entity_id, uint32_t tick,
                       std::vector<std::array<float, 12>>* joints, std::string* error) {
  protocol::PoseAnswer answer;
  if (!QueryPose(entity_id, tick, &answer, error)) return false;
  *joints = std::move(answer.joint_world);
  return true;
}

bool Client::QueryPose(uint32_t entity_id, uint32_t tick, protocol::PoseAnswer* answer,
                       std::string* error) {
  protocol::PoseQuery q;
  q.request_id = next_request_++;
  q.entity_id = entity_id;
  q.tick = tick;
  return Request(q, q.request_id, answer, error);
}

bool Client::QueryHit(protocol::HitQuery query, protocol::HitAnswer* answer, std::string* error) {
  query.request_id = next_request_++;
  return Request(query, query.request_id, answer, error);
}

bool Client::FetchAsset(const protocol::ContentHash& hash, std::vector<uint8_t>* bytes,
                        std::string* error) {
  if (const auto it = assets_.find(hash); it != assets_.end()) {
    *bytes = it->second;
    return true;
  }
  const std::string name = protocol::HexString(hash);
  if (options_.asset_cache_dir) {
    std::ifstream in(*options_.asset_cache_dir / name, std::ios::binary);
    if (in) {
      std::vector<uint8_t> cached((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
      if (protocol::Sha256(cached) == hash) {
        assets_[hash] = cached;
        *bytes = std::move(cached);
        return true;
      }
    }
  }
  std::vector<uint8_t> out;
  uint32_t total = 0;
  do {
    protocol::AssetFetch fetch;
    fetch.request_id = next_request_++;
    fetch.content_hash = hash;
    fetch.offset = static_cast<uint32_t>(out.size());
    protocol::AssetChunk chunk;
    if (!Request(fetch, fetch.request_id, &chunk, error)) return false;
    if (chunk.offset != out.size() || chunk.total_bytes > protocol::kMaxAssetBytes ||
        out.size() + chunk.data.size() > chunk.total_bytes ||
        (chunk.data.empty() && out.size() < chunk.total_bytes)) {
      *error = "asset chunk out of sequence";
      return false;
    }
    total = chunk.total_bytes;
    out.insert(out.end(), chunk.data.begin(), chunk.data.end());
  } while (out.size() < total);
  if (protocol::Sha256(out) != hash) {
    *error = "asset bytes do not match their content hash";
    return false;
  }
  if (options_.asset_cache_dir) {
    std::error_code ec;
    std::filesystem::create_directories(*options_.asset_cache_dir, ec);
    const std::filesystem::path tmp = *options_.asset_cache_dir / (name + ".tmp");
    {
      std::ofstream file(tmp, std::ios::binary | std::ios::trunc);
      file.write(reinterpret_cast<const char*>(out.data()),
                 static_cast<std::streamsize>(out.size()));
    }
    std::filesystem::rename(tmp, *options_.asset_cache_dir / name, ec);
  }
  assets_[hash] = out;
  *bytes = std::move(out);
  return true;
}

double Client::ServerTickNow() {
  const double server_now = static_cast<double>(clock_->NowNs()) + offset_ns_;
  return static_cast<double>(ref_tick_) +
         (server_now - static_cast<double>(ref_tick_start_ns_)) / static_cast<double>(period_ns_);
}

bool Client::Sample(uint32_t entity_id, double tick, std::span<glm::mat4> palette, glm::mat4* model,
                    JitterBuffer::SampleInfo* info) {
  EntityState* e = FindEntity(entity_id);
  return e != nullptr && e->frames.Sample(tick, palette, model, info);
}

}  // namespace posecast::client
