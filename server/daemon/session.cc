#include "server/daemon/session.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "protocol/message_serialize.h"
#include "server/daemon/server.h"

namespace posecast::daemon {

using protocol::ErrorCode;
using protocol::MessageType;
using protocol::MessageView;
using protocol::WireError;

namespace {
constexpr size_t kReadChunk = 16384;
constexpr int64_t kWatchdogPeriodNs = 250'000'000;
}  // namespace

Session::Session(Server& server, asio::ip::tcp::socket socket, uint64_t id)
    : server_(server), socket_(std::move(socket)), id_(id), watchdog_(socket_.get_executor()) {
  std::error_code ec;
  const auto endpoint = socket_.remote_endpoint(ec);
  peer_ = ec ? std::string("unknown") : endpoint.address().to_string() + ":" + std::to_string(endpoint.port());
  socket_.set_option(asio::ip::tcp::no_delay(true), ec);
  const Limits& limits = server_.config().limits;
  read_buffer_.resize(limits.max_message_bytes + protocol::kMessageHeaderBytes + kReadChunk);
  outbox_ = std::make_shared<Outbox>(limits.send_queue_frames, 4096);
  tokens_ = limits.message_burst;
}

void Session::Start() {
  started_ns_ = server_.clock().NowNs();
  refill_ns_ = started_ns_;
  ArmWatchdog();
  DoRead();
}

void Session::Stop(const std::string& reason) {
  if (stopped_) return;
  stopped_ = true;
  std::error_code ec;
  socket_.shutdown(asio::ip::tcp::socket::shutdown_both, ec);
  socket_.close(ec);
  watchdog_.cancel();
  Command c;
  c.kind = Command::Kind::kSessionClosed;
  c.session_id = id_;
  server_.engine().Push(std::move(c));
  if (UdpTransport* udp = server_.udp()) udp->core().Unregister(id_);
  server_.Remove(id_, reason);
}

void Session::Fail(ErrorCode code, const std::string& text, const std::string& reason) {
  if (stopped_ || closing_) return;
  ReplyError(0, code, text);
  closing_ = true;
  close_reason_ = reason;
  server_.log().Printf("posecastd: warn session_error session=%llu peer=%s reason=%s detail=\"%s\"",
                       static_cast<unsigned long long>(id_), peer_.c_str(), reason.c_str(),
                       text.c_str());
  DoWrite();
}

void Session::ArmWatchdog() {
  watchdog_.expires_after(std::chrono::nanoseconds(kWatchdogPeriodNs));
  watchdog_.async_wait([self = shared_from_this()](std::error_code ec) {
    if (ec || self->stopped_) return;
    const int64_t now = self->server_.clock().NowNs();
    const Limits& limits = self->server_.config().limits;
    if (!self->hello_done_ && now - self->started_ns_ > limits.handshake_timeout_ns) {
      if (!self->closing_) {
        self->Fail(ErrorCode::kHandshakeTimeout, "no hello within the handshake timeout",
                   "handshake_timeout");
      } else {
        self->Stop("handshake_timeout");
      }
    }
    if (self->writing_ && now - self->write_started_ns_ > limits.write_stall_timeout_ns) {
      self->Stop("write_stall");  // the peer stopped reading
      return;
    }
    if (self->closing_ && now - self->started_ns_ > limits.handshake_timeout_ns * 2 &&
        !self->writing_) {
      self->Stop(self->close_reason_);
      return;
    }
    self->ArmWatchdog();
  });
}

void Session::DoRead() {
  if (stopped_) return;
  const size_t room = read_buffer_.size() - buffered_;
  socket_.async_read_some(
      asio::buffer(read_buffer_.data() + buffered_, room),
      [self = shared_from_this()](std::error_code ec, size_t n) {
        if (self->stopped_) return;
        if (ec) {
          self->Stop(ec == asio::error::eof ? "peer_closed" : "read_error");
          return;
        }
        self->OnBytes(n);
      });
}

bool Session::TakeToken() {
  const Limits& limits = server_.config().limits;
  const int64_t now = server_.clock().NowNs();
  tokens_ = std::min<double>(limits.message_burst,
                             tokens_ + static_cast<double>(now - refill_ns_) * 1e-9 *
                                           limits.max_messages_per_second);
  refill_ns_ = now;
  if (tokens_ < 1.0) return false;
  tokens_ -= 1.0;
  return true;
}

void Session::OnBytes(size_t n) {
  buffered_ += n;
  size_t offset = 0;
  const uint32_t max_bytes = server_.config().limits.max_message_bytes;
  while (!stopped_ && !closing_) {
    MessageView view;
    size_t consumed = 0;
    WireError error = WireError::kNone;
    const auto status = protocol::ParseStreamMessage(
        std::span<const uint8_t>(read_buffer_.data() + offset, buffered_ - offset), max_bytes,
        view, consumed, error);
    if (status == protocol::ParseStatus::kNeedMore) break;
    if (status == protocol::ParseStatus::kMalformed) {
      server_.counters().decode_errors.fetch_add(1);
      Fail(ErrorCode::kMalformed, std::string("bad message frame: ") + protocol::ToString(error),
           error == WireError::kTooLarge ? "oversized_message" : "malformed_message");
      return;
    }
    server_.counters().messages_received.fetch_add(1);
    if (!TakeToken()) {
      Fail(ErrorCode::kLimitExceeded, "message rate limit exceeded", "rate_limit");
      return;
    }
    offset += consumed;
    if (!Handle(view)) return;
  }
  if (stopped_) return;
  if (offset > 0) {
    std::memmove(read_buffer_.data(), read_buffer_.data() + offset, buffered_ - offset);
    buffered_ -= offset;
  }
  if (!closing_) DoRead();
}

template <class M>
void Session::Reply(const M& message) {
  if (stopped_) return;
  WireError error = WireError::kNone;
  std::vector<uint8_t> bytes = protocol::EncodeMessage(message, &error);
  if (error != WireError::kNone) {
    server_.log().Printf("posecastd: error encode_failed session=%llu type=%s error=%s",
                         static_cast<unsigned long long>(id_), protocol::ToString(M::kType),
                         protocol::ToString(error));
    return;
  }
  control_bytes_ += bytes.size();
  control_.push_back(std::move(bytes));
  if (control_bytes_ > server_.config().limits.send_queue_bytes) {
    Stop("send_queue_full");
    return;
  }
  DoWrite();
}

void Session::ReplyError(uint32_t request_id, ErrorCode code, const std::string& text) {
  protocol::Error e;
  e.request_id = request_id;
  e.code = code;
  e.text = text.substr(0, protocol::kMaxErrorTextBytes);
  Reply(e);
}

void Session::ReplyOk(uint32_t request_id) {
  protocol::Ok ok;
  ok.request_id = request_id;
  Reply(ok);
}

bool Session::MayControl(uint32_t request_id, const char* what) {
  server_.counters().control_requests.fetch_add(1);
  if (controller_) return true;
  server_.counters().refused_control.fetch_add(1);
  ReplyError(request_id, ErrorCode::kNotAuthorized, std::string("viewers cannot ") + what);
  return false;
}

const CatalogEntity* Session::EntityOrReply(const Catalog& catalog, uint32_t request_id,
                                            uint32_t entity_id) {
  const CatalogEntity* e = catalog.FindEntity(entity_id);
  if (e == nullptr) ReplyError(request_id, ErrorCode::kUnknownEntity, "no entity " + std::to_string(entity_id));
  return e;
}

void Session::SendMessageBytes(std::span<const uint8_t> message) {
  if (stopped_ || closing_) return;
  if (control_bytes_ + message.size() > server_.config().limits.send_queue_bytes) return;
  control_bytes_ += message.size();
  control_.emplace_back(message.begin(), message.end());
  DoWrite();
}

void Session::KickWrite() {
  if (!stopped_ && subscribed_) DoWrite();
}

void Session::DoWrite() {
  if (stopped_ || writing_) return;
  const void* data = nullptr;
  size_t size = 0;
  if (!control_.empty()) {
    data = control_.front().data();
    size = control_.front().size();
  } else if (!closing_) {
    writing_slot_ = outbox_->TakeOldest();
    if (writing_slot_ != nullptr) {
      data = writing_slot_->data.data();
      size = writing_slot_->size;
    }
  }
  if (data == nullptr) {
    if (closing_) Stop(close_reason_);
    return;
  }
  writing_ = true;
  write_started_ns_ = server_.clock().NowNs();
  asio::async_write(socket_, asio::buffer(data, size),
                    [self = shared_from_this()](std::error_code ec, size_t n) {
                      self->writing_ = false;
                      if (self->writing_slot_ != nullptr) {
                        if (!ec) self->server_.RecordTickToWire(*self->writing_slot_);
                        self->outbox_->Release(self->writing_slot_);
                        self->writing_slot_ = nullptr;
                      } else if (!self->control_.empty()) {
                        self->control_bytes_ -= self->control_.front().size();
                        self->control_.pop_front();
                      }
                      if (self->stopped_) return;
                      if (ec) {
                        self->Stop("write_error");
                        return;
                      }
                      self->server_.counters().bytes_written.fetch_add(n);
                      self->DoWrite();
                    });
}

bool Session::HandleHello(const MessageView& view) {
  protocol::Hello hello;
  if (view.type != MessageType::kHello) {
    Fail(ErrorCode::kUnexpectedMessage,
         std::string("expected hello, got ") + protocol::ToString(view.type), "out_of_order");
    return false;
  }
  if (protocol::DecodeMessage(view, hello) != WireError::kNone) {
    server_.counters().decode_errors.fetch_add(1);
    Fail(ErrorCode::kMalformed, "hello does not decode", "malformed_message");
    return false;
  }
  if (hello.min_version > protocol::kProtocolVersion || hello.max_version < protocol::kProtocolVersion ||
      hello.min_version > hello.max_version) {
    Fail(ErrorCode::kUnsupportedVersion, "this daemon speaks protocol version 1 only",
         "unsupported_version");
    return false;
  }
  if (hello.role == protocol::Role::kController && !server_.IsControllerToken(hello.token)) {
    server_.counters().refused_control.fetch_add(1);
    Fail(ErrorCode::kNotAuthorized, "controller token refused", "bad_token");
    return false;
  }
  hello_done_ = true;
  controller_ = hello.role == protocol::Role::kController;
  protocol::HelloAnswer answer;
  answer.role = hello.role;
  answer.session_id = id_;
  answer.tick_rate_hz = static_cast<uint16_t>(server_.engine().tick_rate_hz());
  answer.current_tick = server_.engine().current_tick();
  answer.max_message_bytes = std::max<uint32_t>(1024, server_.config().limits.max_message_bytes);
  if (UdpTransport* udp = server_.udp()) {
    answer.udp_port = udp->port();
    answer.udp_cookie = udp->core().Register(id_, server_.clock().NowNs());
  } else {
    answer.udp_port = 0;
  }
  Reply(answer);
  server_.log().Printf("posecastd: info session_hello session=%llu peer=%s role=%s client=\"%s\"",
                       static_cast<unsigned long long>(id_), peer_.c_str(),
                       controller_ ? "controller" : "viewer", hello.client_name.c_str());
  return true;
}

namespace {
template <class M>
bool Decode(const MessageView& view, M& out) {
  return protocol::DecodeMessage(view, out) == WireError::kNone;
}
}  // namespace

bool Session::Handle(const MessageView& view) {
  if (!hello_done_) return HandleHello(view);
  const std::shared_ptr<const Catalog> catalog = server_.engine().catalog();
  auto malformed = [&] {
    server_.counters().decode_errors.fetch_add(1);
    Fail(ErrorCode::kMalformed, std::string(protocol::ToString(view.type)) + " does not decode",
         "malformed_message");
    return false;
  };
  switch (view.type) {
    case MessageType::kPing: {
      protocol::Ping ping;
      if (!Decode(view, ping)) return malformed();
      protocol::Pong pong;
      pong.ping_id = ping.ping_id;
      pong.client_time_ns = ping.client_time_ns;
      pong.server_time_ns = static_cast<uint64_t>(server_.clock().NowNs());
      pong.server_tick = server_.engine().current_tick();
      pong.tick_start_ns = static_cast<uint64_t>(server_.engine().TickStartNs(pong.server_tick));
      Reply(pong);
      return true;
    }
    case MessageType::kRigCatalogueRequest: {
      protocol::RigCatalogueRequest req;
      if (!Decode(view, req)) return malformed();
      protocol::RigCatalogue out;
      out.request_id = req.request_id;
      for (const auto& r : catalog->rigs) {
        protocol::RigEntry entry;
        entry.name = r->name;
        entry.content_hash = r->hash;
        entry.asset_bytes = static_cast<uint32_t>(r->bytes.size());
        entry.joint_count = static_cast<uint16_t>(r->codec.num_joints());
        entry.morph_count = static_cast<uint16_t>(r->codec.num_morph_weights);
        out.rigs.push_back(std::move(entry));
      }
      for (const GraphEntry& g : catalog->graphs) out.graphs.push_back(g.name);
      Reply(out);
      return true;
    }
    case MessageType::kRigInfoRequest: {
      protocol::RigInfoRequest req;
      if (!Decode(view, req)) return malformed();
      const LoadedRig* rig = catalog->FindRig(req.rig);
      if (rig == nullptr) {
        ReplyError(req.request_id, ErrorCode::kUnknownRig, "no rig named '" + req.rig + "'");
        return true;
      }
      protocol::RigInfo info;
      info.request_id = req.request_id;
      info.rig = rig->name;
      info.content_hash = rig->hash;
      info.joint_names = rig->joint_names;
      info.codec = rig->codec;
      Reply(info);
      return true;
    }
    case MessageType::kAssetFetch: {
      protocol::AssetFetch req;
      if (!Decode(view, req)) return malformed();
      const LoadedRig* rig = catalog->FindRigByHash(req.content_hash);
      if (rig == nullptr) {
        ReplyError(req.request_id, ErrorCode::kUnknownAsset, "no asset with that content hash");
        return true;
      }
      if (req.offset > rig->bytes.size()) {
        ReplyError(req.request_id, ErrorCode::kBadValue, "offset past the end of the asset");
        return true;
      }
      protocol::AssetChunk chunk;
      chunk.request_id = req.request_id;
      chunk.content_hash = rig->hash;
      chunk.total_bytes = static_cast<uint32_t>(rig->bytes.size());
      chunk.offset = req.offset;
      const size_t n = std::min<size_t>(req.max_bytes, rig->bytes.size() - req.offset);
      chunk.data.assign(rig->bytes.begin() + req.offset, rig->bytes.begin() + req.offset + static_cast<long>(n));
      Reply(chunk);
      return true;
    }
    case MessageType::kEntityListRequest: {
      protocol::EntityListRequest req;
      if (!Decode(view, req)) return malformed();
      protocol::EntityList list;
      list.request_id = req.request_id;
      for (const CatalogEntity& e : catalog->entities) {
        protocol::EntityEntry entry;
        entry.entity_id = e.id;
        entry.name = e.name;
        entry.rig = e.rig;
        entry.graph = e.graph;
        entry.placement = e.placement;
        list.entities.push_back(std::move(entry));
      }
      Reply(list);
      return true;
    }
    case MessageType::kSetParameter:
    case MessageType::kFireTrigger: {
      uint32_t request_id = 0, entity_id = 0;
      std::string name;
      protocol::SetParameter set;
      const bool is_set = view.type == MessageType::kSetParameter;
      if (is_set) {
        if (!Decode(view, set)) return malformed();
        request_id = set.request_id;
        entity_id = set.entity_id;
        name = set.name;
      } else {
        protocol::FireTrigger fire;
        if (!Decode(view, fire)) return malformed();
        request_id = fire.request_id;
        entity_id = fire.entity_id;
        name = fire.name;
      }
      if (!MayControl(request_id, "control entities")) return true;
      const CatalogEntity* e = EntityOrReply(*catalog, request_id, entity_id);
      if (e == nullptr) return true;
      const int param = e->def->FindParam(name);
      if (param < 0) {
        ReplyError(request_id, is_set ? ErrorCode::kUnknownParameter : ErrorCode::kUnknownTrigger,
                   "graph '" + e->graph + "' has no parameter '" + name + "'");
        return true;
      }
      const graph::ParamSignature& sig = e->def->params[static_cast<size_t>(param)].signature;
      Command c;
      c.session_id = id_;
      c.entity_id = entity_id;
      c.param = param;
      if (is_set) {
        std::string why;
        if (!ToGraphValue(sig, set.value, &c.value, &why)) {
          ReplyError(request_id, ErrorCode::kBadValue, why);
          return true;
        }
        c.kind = Command::Kind::kSetParam;
      } else {
        if (sig.type != graph::ValueType::kTrigger) {
          ReplyError(request_id, ErrorCode::kUnknownTrigger, "'" + name + "' is not a trigger");
          return true;
        }
        c.kind = Command::Kind::kFire;
      }
      server_.engine().Push(std::move(c));
      ReplyOk(request_id);
      return true;
    }
    case MessageType::kEntityCreate: {
      protocol::EntityCreate m;
      if (!Decode(view, m)) return malformed();
      if (!MayControl(m.request_id, "create entities")) return true;
      EntityConfig config;
      config.id = m.name;
      config.graph = m.graph;
      std::copy(m.placement.translation, m.placement.translation + 3, config.position);
      std::copy(m.placement.rotation, m.placement.rotation + 4, config.rotation);
      config.scale = m.placement.scale;
      if (!std::isfinite(config.position[0]) || !std::isfinite(config.position[1]) ||
          !std::isfinite(config.position[2])) {
        ReplyError(m.request_id, ErrorCode::kBadValue, "placement translation is not finite");
        return true;
      }
      CreateOptions options;
      options.rig = m.rig;  // empty: the graph's rig
      // Built here on the I/O thread (instance, buffers, catalog); the tick only inserts it.
      const CreateResult r = server_.engine().Create(config, options);
      if (r.id == 0) {
        ReplyError(m.request_id, r.code, r.error);
        return true;
      }
      server_.log().Printf("posecastd: info entity_created id=%u name=%s graph=%s session=%llu", r.id,
                           config.id.c_str(), config.graph.c_str(), static_cast<unsigned long long>(id_));
      protocol::EntityCreated created;
      created.request_id = m.request_id;
      created.entity_id = r.id;
      Reply(created);
      return true;
    }
    case MessageType::kEntityDestroy: {
      protocol::EntityDestroy m;
      if (!Decode(view, m)) return malformed();
      if (!MayControl(m.request_id, "destroy entities")) return true;
      if (!server_.engine().DestroyEntity(m.entity_id)) {
        ReplyError(m.request_id, ErrorCode::kUnknownEntity, "no entity " + std::to_string(m.entity_id));
        return true;
      }
      server_.log().Printf("posecastd: info entity_destroyed id=%u session=%llu", m.entity_id,
                           static_cast<unsigned long long>(id_));
      ReplyOk(m.request_id);
      return true;
    }
    case MessageType::kSetJointOverride: {
      protocol::SetJointOverride m;
      if (!Decode(view, m)) return malformed();
      if (!MayControl(m.request_id, "control entities")) return true;
      const CatalogEntity* e = EntityOrReply(*catalog, m.request_id, m.entity_id);
      if (e == nullptr) return true;
      // Joints by skeleton slot name (the index GraphInstance::SetJointOverride takes).
      const std::vector<std::string>& names = e->def->rig->skeleton.names;
      const auto it = std::find(names.begin(), names.end(), m.joint);
      if (it == names.end()) {
        ReplyError(m.request_id, ErrorCode::kUnknownJoint,
                   "rig '" + e->rig + "' has no joint '" + m.joint + "'");
        return true;
      }
      Command c;
      c.session_id = id_;
      c.entity_id = m.entity_id;
      c.param = static_cast<int>(it - names.begin());
      if (m.enabled) {
        if (!std::isfinite(m.translation[0]) || !std::isfinite(m.translation[1]) ||
            !std::isfinite(m.translation[2]) || !(m.weight >= 0.0f && m.weight <= 1.0f)) {
          ReplyError(m.request_id, ErrorCode::kBadValue, "override translation or weight out of range");
          return true;
        }
        c.kind = Command::Kind::kSetJointOverride;
        c.rotation = glm::normalize(glm::quat(m.rotation[3], m.rotation[0], m.rotation[1], m.rotation[2]));
        c.translation = glm::vec3(m.translation[0], m.translation[1], m.translation[2]);
        c.has_translation = m.has_translation;
        c.model_space = m.space == protocol::OverrideSpace::kModel;
        c.weight = m.weight;
      } else {
        c.kind = Command::Kind::kClearJointOverride;
      }
      server_.engine().Push(std::move(c));
      ReplyOk(m.request_id);
      return true;
    }
    case MessageType::kSetIkTarget: {
      protocol::SetIkTarget m;
      if (!Decode(view, m)) return malformed();
      if (!MayControl(m.request_id, "control entities")) return true;
      const CatalogEntity* e = EntityOrReply(*catalog, m.request_id, m.entity_id);
      if (e == nullptr) return true;
      const int slot = FindTargetSlot(*e->def, m.chain);
      if (slot < 0) {
        ReplyError(m.request_id, ErrorCode::kUnknownJoint,
                   "graph '" + e->graph + "' declares no IK target '" + m.chain + "'");
        return true;
      }
      Command c;
      c.session_id = id_;
      c.entity_id = m.entity_id;
      c.param = slot;
      if (m.enabled) {
        if (!std::isfinite(m.target[0]) || !std::isfinite(m.target[1]) || !std::isfinite(m.target[2]) ||
            !(m.weight >= 0.0f && m.weight <= 1.0f)) {
          ReplyError(m.request_id, ErrorCode::kBadValue, "IK target or weight out of range");
          return true;
        }
        // World space on the wire, model space in the graph: undo the entity's placement.
        const glm::vec4 model =
            glm::inverse(e->placement_matrix) * glm::vec4(m.target[0], m.target[1], m.target[2], 1.0f);
        c.kind = Command::Kind::kSetTarget;
        c.target = glm::vec3(model);
        c.weight = m.weight;
      } else {
        c.kind = Command::Kind::kClearTarget;
      }
      server_.engine().Push(std::move(c));
      ReplyOk(m.request_id);
      return true;
    }
    case MessageType::kSubscribe: {
      protocol::Subscribe sub;
      if (!Decode(view, sub)) return malformed();
      std::shared_ptr<Outbox> target = outbox_;
      if (sub.transport == protocol::Transport::kUdp) {
        UdpTransport* udp = server_.udp();
        if (udp == nullptr) {
          ReplyError(sub.request_id, ErrorCode::kUnexpectedMessage,
                     "this daemon has no UDP socket (streams over TCP only)");
          return true;
        }
        if (!udp_outbox_) {
          udp_outbox_ = std::make_shared<Outbox>(server_.config().limits.send_queue_frames, 4096);
          udp->core().SetOutbox(id_, udp_outbox_);
        }
        target = udp_outbox_;
      }
      Command c;
      c.kind = Command::Kind::kSubscribe;
      c.session_id = id_;
      c.outbox = target;
      c.transport = sub.transport;
      c.encoding = sub.encoding == 0 ? protocol::Encoding::kRaw : protocol::Encoding::kCompact;
      c.rate_divisor = sub.rate_divisor;
      c.entity_ids = std::move(sub.entity_ids);
      server_.engine().Push(std::move(c));
      subscribed_ = true;
      ReplyOk(sub.request_id);
      return true;
    }
    case MessageType::kUnsubscribe: {
      protocol::Unsubscribe unsub;
      if (!Decode(view, unsub)) return malformed();
      Command c;
      c.kind = Command::Kind::kUnsubscribe;
      c.session_id = id_;
      c.entity_ids = std::move(unsub.entity_ids);
      server_.engine().Push(std::move(c));
      ReplyOk(unsub.request_id);
      return true;
    }
    case MessageType::kFrameAck: {
      protocol::FrameAck ack;
      if (!Decode(view, ack)) return malformed();
      outbox_->PushAcks(ack.acks);
      return true;
    }
    case MessageType::kPoseQuery: {
      protocol::PoseQuery q;
      if (!Decode(view, q)) return malformed();
      const CatalogEntity* e = EntityOrReply(*catalog, q.request_id, q.entity_id);
      if (e == nullptr) return true;
      protocol::PoseAnswer answer;
      answer.request_id = q.request_id;
      answer.entity_id = q.entity_id;
      answer.tick = q.tick;
      if (!e->history->Find(q.tick, answer.joint_world)) {
        uint32_t oldest = 0, newest = 0;
        const bool any = e->history->Range(&oldest, &newest);
        ReplyError(q.request_id, ErrorCode::kTickUnavailable,
                   any ? "tick " + std::to_string(q.tick) + " not held; history holds " +
                             std::to_string(oldest) + ".." + std::to_string(newest)
                       : "no pose recorded yet");
        return true;
      }
      Reply(answer);
      return true;
    }
    case MessageType::kStatsRequest: {
      protocol::StatsRequest req;
      if (!Decode(view, req)) return malformed();
      Engine& engine = server_.engine();
      const SampleWindow::Summary d = engine.TickDurations();
      protocol::Stats s;
      s.request_id = req.request_id;
      s.server_tick = engine.current_tick();
      s.tick_rate_hz = static_cast<uint16_t>(engine.tick_rate_hz());
      s.clients = static_cast<uint32_t>(server_.session_count());
      s.entities = static_cast<uint32_t>(catalog->entities.size());
      s.subscriptions = static_cast<uint32_t>(std::max<int64_t>(0, engine.counters().subscriptions.load()));
      s.tick_p50_us = static_cast<float>(d.p50_us);
      s.tick_p99_us = static_cast<float>(d.p99_us);
      s.overruns = engine.overruns();
      s.frames_sent = engine.counters().frames_sent.load();
      s.frames_dropped = engine.counters().frames_dropped.load();
      s.decode_errors = server_.counters().decode_errors.load();
      s.bytes_sent_raw = engine.counters().bytes_raw.load();
      s.bytes_sent_compact = engine.counters().bytes_compact.load();
      Reply(s);
      return true;
    }
    default:
      // Server-to-client messages (and a second hello) are out of order from a client.
      Fail(ErrorCode::kUnexpectedMessage,
           std::string("a client may not send ") + protocol::ToString(view.type), "out_of_order");
      return false;
  }
}

}  // namespace posecast::daemon
