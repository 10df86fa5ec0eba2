#include "client/lib/client.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <fstream>
#include <sstream>

#include "anim/default_rig/sha256.h"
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
}

EntityState* Client::FindEntity(uint32_t id) {
  for (auto& e : entities_) {
    if (e->id == id) return e.get();
  }
  return nullptr;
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
      if (view.type == MessageType::kPong && protocol::DecodeMessage(view, pong) == WireError::kNone &&
          pong.ping_id == ping.ping_id) {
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

bool Client::Connect(std::string* error) {
  ready_ = false;
  synced_ = false;
  entities_.clear();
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
  if (!SyncTime(error)) {
    connection_.Close();
    return false;
  }
  protocol::EntityListRequest list_request;
  list_request.request_id = next_request_++;
  protocol::EntityList list;
  if (!Request(list_request, list_request.request_id, &list, error)) {
    connection_.Close();
    return false;
  }
  for (const protocol::EntityEntry& entry : list.entities) {
    auto it = rigs_.find(entry.rig);
    if (it == rigs_.end()) {
      protocol::RigInfoRequest rig_request;
      rig_request.request_id = next_request_++;
      rig_request.rig = entry.rig;
      protocol::RigInfo info;
      if (!Request(rig_request, rig_request.request_id, &info, error)) {
        connection_.Close();
        return false;
      }
      auto rig = std::make_unique<RigState>();
      rig->name = info.rig;
      rig->hash = info.content_hash;
      rig->joint_names = std::move(info.joint_names);
      rig->codec = std::move(info.codec);
      it = rigs_.emplace(entry.rig, std::move(rig)).first;
    }
    auto e = std::make_unique<EntityState>();
    e->id = entry.entity_id;
    e->name = entry.name;
    e->rig = entry.rig;
    e->graph = entry.graph;
    e->rig_state = it->second.get();
    const protocol::RigCodec& codec = e->rig_state->codec;
    e->baselines = protocol::PoseHistory(codec, 64);
    e->staging.Resize(codec);
    e->joint_scratch.resize(static_cast<size_t>(codec.num_joints()));
    e->frames = JitterBuffer(codec.num_joints(), codec.num_morph_weights, options_.jitter_capacity);
    entities_.push_back(std::move(e));
  }
  if (options_.subscribe) {
    protocol::Subscribe sub;
    sub.request_id = next_request_++;
    sub.encoding = static_cast<uint8_t>(options_.encoding);
    sub.rate_divisor = static_cast<uint8_t>(std::clamp(options_.rate_divisor, 1, 60));
    sub.transport = protocol::Transport::kTcp;
    protocol::Ok ok;
    if (!Request(sub, sub.request_id, &ok, error)) {
      connection_.Close();
      return false;
    }
  }
  ready_ = true;
  return true;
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
        struct timespec ts{static_cast<time_t>(wait_ms / 1000), static_cast<long>((wait_ms % 1000) * 1'000'000)};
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
    const int64_t left_ms = std::max<int64_t>(0, (deadline - clock_->NowNs()) / 1'000'000);
    MessageView view;
    std::span<const uint8_t> framed;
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
  protocol::FrameView frame;
  if (protocol::ReadFrame(view.payload, frame) != WireError::kNone || frame.block_count == 0) {
    ++decode_failures_;
    return;
  }
  const int64_t now = clock_->NowNs();
  const double tick_time =
      static_cast<double>(ref_tick_start_ns_) +
      static_cast<double>(static_cast<int64_t>(frame.tick) - static_cast<int64_t>(ref_tick_)) *
          static_cast<double>(period_ns_);
  const double latency = static_cast<double>(now) + offset_ns_ - tick_time;
  const size_t header_share =
      (framed_bytes - frame.blocks.size()) / static_cast<size_t>(frame.block_count);
  ack_.acks.clear();
  protocol::ByteReader reader(frame.blocks);
  for (int k = 0; k < frame.block_count; ++k) {
    const size_t before = reader.position();
    protocol::BlockHeader header;
    if (!protocol::ReadBlockHeader(reader, header)) {
      ++decode_failures_;
      return;
    }
    EntityState* e = FindEntity(header.entity_id);
    if (e == nullptr || header.piece) {
      ++decode_failures_;  // unknown entity (listed later) or split pieces (UDP only)
      continue;
    }
    const protocol::RigCodec& codec = e->rig_state->codec;
    JitterBuffer::Frame* slot = nullptr;
    bool keyframe = false;
    if (header.encoding == protocol::Encoding::kRaw) {
      if (e->frames.Find(frame.tick) != nullptr) continue;
      glm::mat4 model(1.0f);
      if (protocol::DecodeRawBlock(codec, header, e->joint_scratch, model, e->staging.morph_weights) !=
          WireError::kNone) {
        ++decode_failures_;
        continue;
      }
      slot = e->frames.Insert(frame.tick);
      if (slot == nullptr) continue;
      std::copy(e->joint_scratch.begin(), e->joint_scratch.end(), slot->palette.begin());
      slot->model = model;
      std::copy(e->staging.morph_weights.begin(), e->staging.morph_weights.end(), slot->morphs.begin());
    } else {
      protocol::Baselines base;
      if (header.baseline_count >= 1) base.a = e->baselines.Find(frame.tick - header.age_a);
      if (header.baseline_count >= 2) {
        base.b = e->baselines.Find(frame.tick - header.age_a - header.gap_b);
      }
      keyframe = header.baseline_count == 0;
      if (const WireError de = protocol::DecodeCompactBlock(codec, header, frame.tick, base, e->staging); de != WireError::kNone) {
        last_error_ = std::string("compact block: ") + protocol::ToString(de);
        ++decode_failures_;
        continue;
      }
      protocol::QuantizedPose* stored = e->baselines.Insert(frame.tick);
      if (stored == nullptr) continue;  // older than every baseline held: stale
      *stored = e->staging;
      slot = e->frames.Insert(frame.tick);
      if (slot != nullptr) {
        protocol::ReconstructPalette(codec, e->staging, slot->palette, e->joint_scratch);
        const float* m = e->staging.model;
        slot->model = glm::mat4(glm::vec4(m[0], m[1], m[2], 0), glm::vec4(m[3], m[4], m[5], 0),
                                glm::vec4(m[6], m[7], m[8], 0), glm::vec4(m[9], m[10], m[11], 1));
        std::copy(e->staging.morph_weights.begin(), e->staging.morph_weights.end(), slot->morphs.begin());
      }
      if (ack_.acks.size() < protocol::kMaxListIds) ack_.acks.push_back({e->id, frame.tick});
    }
    ++frames_decoded_;
    if (on_frame) {
      FrameInfo info;
      info.entity_id = e->id;
      info.tick = frame.tick;
      info.encoding = header.encoding;
      info.bytes = reader.position() - before + header_share;
      info.latency_ns = latency;
      info.keyframe = keyframe;
      on_frame(info);
    }
  }
  if (!ack_.acks.empty()) {
    size_t written = 0;
    if (protocol::EncodeMessage(ack_, ack_bytes_, written) == WireError::kNone) {
      connection_.SendBytes(std::span<const uint8_t>(ack_bytes_.data(), written));
    }
  }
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
  protocol::PoseQuery q;
  q.request_id = next_request_++;
  q.entity_id = entity_id;
  q.tick = tick;
  protocol::PoseAnswer answer;
  if (!Request(q, q.request_id, &answer, error)) return false;
  *joints = std::move(answer.joint_world);
  return true;
}

bool Client::FetchAsset(const protocol::ContentHash& hash, std::vector<uint8_t>* bytes,
                        std::string* error) {
  if (const auto it = assets_.find(hash); it != assets_.end()) {
    *bytes = it->second;
    return true;
  }
  std::string name;
  static const char* kDigits = "0123456789abcdef";
  for (uint8_t b : hash) {
    name.push_back(kDigits[b >> 4]);
    name.push_back(kDigits[b & 15]);
  }
  if (options_.asset_cache_dir) {
    std::ifstream in(*options_.asset_cache_dir / name, std::ios::binary);
    if (in) {
      std::vector<uint8_t> cached((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      if (default_rig::Sha256(cached) == hash) {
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
        out.size() + chunk.data.size() > chunk.total_bytes || (chunk.data.empty() && out.size() < chunk.total_bytes)) {
      *error = "asset chunk out of sequence";
      return false;
    }
    total = chunk.total_bytes;
    out.insert(out.end(), chunk.data.begin(), chunk.data.end());
  } while (out.size() < total);
  if (default_rig::Sha256(out) != hash) {
    *error = "asset bytes do not match their content hash";
    return false;
  }
  if (options_.asset_cache_dir) {
    std::error_code ec;
    std::filesystem::create_directories(*options_.asset_cache_dir, ec);
    const std::filesystem::path tmp = *options_.asset_cache_dir / (name + ".tmp");
    {
      std::ofstream file(tmp, std::ios::binary | std::ios::trunc);
      file.write(reinterpret_cast<const char*>(out.data()), static_cast<std::streamsize>(out.size()));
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

bool Client::Sample(uint32_t entity_id, double tick, std::span<glm::mat4> palette, glm::mat4* model) {
  EntityState* e = FindEntity(entity_id);
  return e != nullptr && e->frames.Sample(tick, palette, model);
}

}  // namespace posecast::client
