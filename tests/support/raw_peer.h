// Talking to a real posecastd without the client library, for the daemon tests and the soak's
// load tool: raw TCP sockets on 127.0.0.1 (for hostile peers), an HTTP GET (metrics), and
// RawPeer, a minimal protocol peer (the client library has no entity-control calls): Hello,
// requests answered by request_id, and a record of the entity ids in every frame and of every
// event it receives. gtest-free, so tools can use it too.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "protocol/frame.h"
#include "protocol/message_serialize.h"
#include "protocol/messages.h"
#include "protocol/palette_codec.h"

namespace posecast::testing {

// A TCP connection to 127.0.0.1:port (-1 when refused).
inline int RawConnect(uint16_t port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(port);
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

inline bool SendAll(int fd, const std::vector<uint8_t>& bytes) {
  size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n = ::send(fd, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    sent += static_cast<size_t>(n);
  }
  return true;
}

// True when the peer closed the connection within timeout_ms (reads and discards data).
inline bool ClosedByPeer(int fd, int timeout_ms) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  char buffer[4096];
  timeval tv{0, 50'000};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  while (std::chrono::steady_clock::now() < end) {
    const ssize_t n = ::recv(fd, buffer, sizeof(buffer), 0);
    if (n == 0) return true;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) return true;
  }
  return false;
}

// HTTP/1.0 GET on 127.0.0.1:port: the whole response ("" when the connection fails).
inline std::string HttpGet(uint16_t port, const std::string& path, int timeout_ms = 5000) {
  const int fd = RawConnect(port);
  if (fd < 0) return {};
  const std::string request = "GET " + path + " HTTP/1.0\r\n\r\n";
  SendAll(fd, std::vector<uint8_t>(request.begin(), request.end()));
  timeval tv{timeout_ms / 1000, (timeout_ms % 1000) * 1000};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  std::string out;
  char buffer[4096];
  ssize_t n;
  while ((n = ::recv(fd, buffer, sizeof(buffer), 0)) > 0)
    out.append(buffer, static_cast<size_t>(n));
  ::close(fd);
  return out;
}

// Value of a metric line "NAME VALUE" in Prometheus text (NAME may carry {labels}); -1 when
// absent.
inline double MetricValue(const std::string& text, const std::string& name) {
  const size_t at = text.find("\n" + name + " ");
  if (at == std::string::npos) return -1;
  return std::strtod(text.c_str() + at + name.size() + 2, nullptr);
}

class RawPeer {
 public:
  RawPeer(uint16_t port, protocol::Role role, const std::string& token,
          const std::string& name = "raw_peer")
      : fd_(RawConnect(port)) {
    if (fd_ < 0) return;
    protocol::Hello hello;
    hello.role = role;
    hello.token = token;
    hello.client_name = name;
    Send(hello);
    ok_ = WaitFor(protocol::MessageType::kHelloAnswer, 5000);
  }
  ~RawPeer() {
    if (fd_ >= 0) ::close(fd_);
  }
  RawPeer(const RawPeer&) = delete;
  RawPeer& operator=(const RawPeer&) = delete;

  bool ok() const { return ok_; }
  // True once the daemon closed the connection (or it never opened).
  bool closed() const { return closed_; }
  template <class M>
  void Send(const M& m) {
    if (fd_ >= 0) SendAll(fd_, protocol::EncodeMessage(m));
  }
  // Sends a request and returns the answer's type (kHello on timeout); *error_text gets an
  // Error's code name and text; *created the id of an EntityCreated.
  template <class M>
  protocol::MessageType Request(M m, std::string* error_text, uint32_t* created = nullptr,
                                int timeout_ms = 30000) {  // generous: ASan, loaded machine
    m.request_id = ++next_request_;
    Send(m);
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (std::chrono::steady_clock::now() < end && !closed_) {
      protocol::MessageView view;
      if (!Next(&view, 100)) continue;
      if (view.type == protocol::MessageType::kOk) {
        protocol::Ok ok;
        if (protocol::DecodeMessage(view, ok) == protocol::WireError::kNone &&
            ok.request_id == m.request_id) {
          return view.type;
        }
      } else if (view.type == protocol::MessageType::kError) {
        protocol::Error e;
        if (protocol::DecodeMessage(view, e) == protocol::WireError::kNone &&
            e.request_id == m.request_id) {
          *error_text = std::string(protocol::ToString(e.code)) + ": " + e.text;
          return view.type;
        }
      } else if (view.type == protocol::MessageType::kEntityCreated) {
        protocol::EntityCreated c;
        if (protocol::DecodeMessage(view, c) == protocol::WireError::kNone &&
            c.request_id == m.request_id) {
          if (created != nullptr) *created = c.entity_id;
          return view.type;
        }
      } else if (view.type == protocol::MessageType::kEntityList ||
                 view.type == protocol::MessageType::kPoseAnswer) {
        last_answer_.assign(view.payload.begin(), view.payload.end());
        last_answer_type_ = view.type;
        return view.type;
      }
    }
    return protocol::MessageType::kHello;  // timeout marker
  }
  // The daemon's entity list (empty on failure).
  std::vector<protocol::EntityEntry> List() {
    std::string error;
    if (Request(protocol::EntityListRequest{}, &error) != protocol::MessageType::kEntityList) {
      return {};
    }
    protocol::EntityList l;
    const protocol::MessageView view{protocol::MessageType::kEntityList, last_answer_};
    if (protocol::DecodeMessage(view, l) != protocol::WireError::kNone) return {};
    return l.entities;
  }
  // Joint world transforms of `entity` at `tick` from the daemon's pose history (empty when
  // refused or unanswered).
  std::vector<std::array<float, 12>> Pose(uint32_t entity, uint32_t tick) {
    protocol::PoseQuery q;
    q.entity_id = entity;
    q.tick = tick;
    std::string error;
    if (Request(q, &error) != protocol::MessageType::kPoseAnswer) return {};
    protocol::PoseAnswer a;
    const protocol::MessageView view{protocol::MessageType::kPoseAnswer, last_answer_};
    if (protocol::DecodeMessage(view, a) != protocol::WireError::kNone) return {};
    return a.joint_world;
  }
  // Reads for `ms`, recording frames (entity ids per tick) and events.
  void Pump(int ms) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
    while (std::chrono::steady_clock::now() < end && !closed_) {
      protocol::MessageView view;
      Next(&view, 20);
    }
  }
  bool WaitFor(protocol::MessageType type, int ms) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
    while (std::chrono::steady_clock::now() < end && !closed_) {
      protocol::MessageView view;
      if (Next(&view, 50) && view.type == type) return true;
    }
    return false;
  }
  // Newest tick of a frame holding `id` (-1 when none did).
  int64_t NewestTickOf(uint32_t id) const {
    for (auto it = frame_entities.rbegin(); it != frame_entities.rend(); ++it) {
      if (std::find(it->second.begin(), it->second.end(), id) != it->second.end()) return it->first;
    }
    return -1;
  }
  // True when a frame at or after from_tick held `id`.
  bool FramesHold(uint32_t from_tick, uint32_t id) const {
    for (const auto& [tick, ids] : frame_entities) {
      if (tick >= from_tick && std::find(ids.begin(), ids.end(), id) != ids.end()) return true;
    }
    return false;
  }
  uint32_t newest_tick() const {
    return frame_entities.empty() ? 0 : frame_entities.rbegin()->first;
  }

  std::map<uint32_t, std::vector<uint32_t>> frame_entities;  // tick -> entity ids in its frame
  std::vector<protocol::Event> events;
  std::vector<uint8_t> last_answer_;
  protocol::MessageType last_answer_type_ = protocol::MessageType::kHello;
  uint64_t frames = 0;

 private:
  // One message (recorded if it is a frame or events); false when none arrived in time.
  bool Next(protocol::MessageView* view, int timeout_ms) {
    while (!closed_) {
      size_t consumed = 0;
      protocol::WireError error = protocol::WireError::kNone;
      const auto status =
          protocol::ParseStreamMessage(std::span<const uint8_t>(buffer_).subspan(0, used_),
                                       protocol::kMaxMessageBytes, *view, consumed, error);
      if (status == protocol::ParseStatus::kMalformed) {
        closed_ = true;
        return false;
      }
      if (status == protocol::ParseStatus::kComplete) {
        current_.assign(buffer_.begin(), buffer_.begin() + static_cast<long>(consumed));
        std::memmove(buffer_.data(), buffer_.data() + consumed, used_ - consumed);
        used_ -= consumed;
        protocol::ReadMessage(current_, *view);
        Record(*view);
        return true;
      }
      if (buffer_.size() - used_ < 65536) buffer_.resize(buffer_.size() * 2);
      timeval tv{timeout_ms / 1000, (timeout_ms % 1000) * 1000};
      ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
      const ssize_t n = ::recv(fd_, buffer_.data() + used_, buffer_.size() - used_, 0);
      if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
        closed_ = true;
        return false;
      }
      if (n < 0) return false;
      used_ += static_cast<size_t>(n);
    }
    return false;
  }
  void Record(const protocol::MessageView& view) {
    if (view.type == protocol::MessageType::kPaletteFrame) {
      protocol::FrameView frame;
      if (protocol::ReadFrame(view.payload, frame) != protocol::WireError::kNone) return;
      ++frames;
      protocol::ByteReader reader(frame.blocks);
      std::vector<uint32_t>& ids = frame_entities[frame.tick];
      for (int b = 0; b < frame.block_count; ++b) {
        protocol::BlockHeader h;
        if (!protocol::ReadBlockHeader(reader, h)) break;
        ids.push_back(h.entity_id);
      }
      // Bounded: a long-lived peer keeps the last few seconds of frames.
      while (frame_entities.size() > 1024) frame_entities.erase(frame_entities.begin());
    } else if (view.type == protocol::MessageType::kEvents) {
      protocol::Events e;
      if (protocol::DecodeMessage(view, e) == protocol::WireError::kNone) {
        events.insert(events.end(), e.events.begin(), e.events.end());
      }
    }
  }
  int fd_ = -1;
  bool ok_ = false;
  bool closed_ = false;
  uint32_t next_request_ = 0;
  std::vector<uint8_t> buffer_ = std::vector<uint8_t>(1 << 18);
  size_t used_ = 0;
  std::vector<uint8_t> current_;
};

}  // namespace posecast::testing
