// capacity_loadgen: one process playing many posecastd viewers for the capacity benchmark
// (tests/bench/capacity.sh). Every session connects over TCP, says hello as a viewer, subscribes
// to its own slice of the daemon's entities (compact encoding, every tick) and then only reads
// frames and acknowledges their compact blocks, as `posecast watch` does, without decoding the
// poses: the daemon does the same work (it codes against acknowledged baselines) while the load
// generator stays cheap enough to share a 2-core machine with the daemon it measures.
//
// It reports, as one JSON object on stdout: sessions, frames and blocks received, tick gaps,
// acks sent, its own CPU time, and the latency from each frame's tick start (the daemon's
// absolute tick deadline, learned from a Ping/Pong: daemon and load generator read the same
// monotonic clock on one machine) to the moment its bytes were read here. That is an upper
// bound of the daemon's tick-start-to-wire latency: it adds loopback delivery and this process's
// wake-up.
//
//   capacity_loadgen --port P [--host 127.0.0.1] [--viewers 100] [--entities-per-viewer 100]
//                    [--seconds 30] [--warmup 3] [--encoding compact|raw] [--metrics-port M]
//                    [--daemon-pid PID] [--transport tcp|udp]
//
// --transport udp streams frames over UDP (PROTOCOL.md §8): each session binds a UDP socket with
// the HelloAnswer cookie, proves its address with a frame_ack carrying the bind_ack token, then
// subscribes with transport udp; acks (at most 64 per datagram) and 250 ms keep-alives go back
// as frame_ack datagrams. Split pieces are counted but not acknowledged (not reassembled).
//
// With --metrics-port it also reads the daemon's /metrics (HTTP on the same host) when counting
// starts and when it ends, and reports the tick duration quantiles (the daemon's window of recent
// ticks, read at the end) and the overruns, skipped ticks and dropped frames during the run.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>

#include "protocol/datagram.h"
#include "protocol/frame.h"
#include "protocol/message_serialize.h"
#include "protocol/messages.h"
#include "protocol/palette_codec.h"

namespace {

using posecast::protocol::WireError;
namespace proto = posecast::protocol;

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

struct Options {
  std::string host = "127.0.0.1";
  uint16_t port = 0;
  int viewers = 100;
  int entities_per_viewer = 100;
  double seconds = 30.0;
  double warmup = 3.0;  // seconds after the last subscription before counting starts
  proto::Encoding encoding = proto::Encoding::kCompact;
  uint16_t metrics_port = 0;
  int daemon_pid = 0;  // for its CPU time (/proc/PID/stat), 0: not read
  bool udp = false;
};

// Latency histogram: 10 µs bins up to 200 ms, the last bin collects everything beyond.
class Histogram {
 public:
  static constexpr int64_t kBinNs = 10'000;
  static constexpr size_t kBins = 20'000;
  Histogram() : bins_(kBins + 1, 0) {}
  void Add(int64_t ns, uint64_t weight) {
    const size_t bin = ns < 0 ? 0 : std::min<size_t>(static_cast<size_t>(ns / kBinNs), kBins);
    bins_[bin] += weight;
    count_ += weight;
  }
  uint64_t count() const { return count_; }
  // Upper edge of the bin holding quantile q, in milliseconds.
  double QuantileMs(double q) const {
    if (count_ == 0) return 0.0;
    const uint64_t rank = static_cast<uint64_t>(q * static_cast<double>(count_ - 1)) + 1;
    uint64_t seen = 0;
    for (size_t i = 0; i < bins_.size(); ++i) {
      seen += bins_[i];
      if (seen >= rank) return static_cast<double>((i + 1) * kBinNs) / 1e6;
    }
    return static_cast<double>(bins_.size() * kBinNs) / 1e6;
  }

 private:
  std::vector<uint64_t> bins_;
  uint64_t count_ = 0;
};

struct Session {
  int fd = -1;
  std::vector<uint8_t> in;  // received, not yet parsed: in[0, in_end)
  size_t in_end = 0;
  std::vector<uint8_t> out;  // acks not yet accepted by the socket
  std::unordered_map<uint32_t, uint32_t> last_tick;  // entity id -> newest tick seen (+1; 0 none)
  std::vector<uint8_t> ack_bytes;
  proto::FrameAck ack;
  bool closed = false;
  // UDP stream (--transport udp).
  int udp_fd = -1;
  uint64_t session_id = 0;
  proto::UdpCookie address_token{};
  uint16_t tx_sequence = 0;
  proto::SequenceWindow rx_window;
  int64_t last_udp_send_ns = 0;
  proto::DatagramFrameAck udp_ack;
};

struct Totals {
  uint64_t frames = 0, blocks = 0, compact_blocks = 0, keyframes = 0, bytes = 0, acks = 0;
  uint64_t gaps = 0, bad_messages = 0, closed_sessions = 0, ack_overflows = 0, pieces = 0;
  uint64_t datagrams = 0;
  Histogram latency;
};

// Tick timing learned from one Pong: tick k starts at ref_start + (k - ref_tick) * period.
struct TickClock {
  uint32_t ref_tick = 0;
  int64_t ref_start_ns = 0;
  int64_t period_ns = 16'666'667;
  int64_t Start(uint32_t tick) const {
    return ref_start_ns + (static_cast<int64_t>(tick) - static_cast<int64_t>(ref_tick)) * period_ns;
  }
};

bool SendAll(int fd, const std::vector<uint8_t>& bytes, std::string* error) {
  size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n = ::send(fd, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      *error = std::string("send: ") + std::strerror(errno);
      return false;
    }
    sent += static_cast<size_t>(n);
  }
  return true;
}

template <class M>
bool SendMessage(int fd, const M& message, std::string* error) {
  WireError e = WireError::kNone;
  const std::vector<uint8_t> bytes = proto::EncodeMessage(message, &e);
  if (e != WireError::kNone) {
    *error = "cannot encode message";
    return false;
  }
  return SendAll(fd, bytes, error);
}

// Blocking read of the next message of type Answer (others, e.g. early frames, are skipped),
// within timeout_ms. Used only while setting sessions up.
template <class Answer>
bool Await(Session& s, Answer* answer, int timeout_ms, std::string* error) {
  const int64_t deadline = NowNs() + int64_t{timeout_ms} * 1'000'000;
  while (true) {
    proto::MessageView view;
    size_t consumed = 0;
    WireError werr = WireError::kNone;
    const auto status = proto::ParseStreamMessage(std::span<const uint8_t>(s.in.data(), s.in_end),
                                                  proto::kMaxMessageBytes, view, consumed, werr);
    if (status == proto::ParseStatus::kMalformed) {
      *error = "malformed message from the daemon";
      return false;
    }
    if (status == proto::ParseStatus::kComplete) {
      bool done = false;
      if (view.type == proto::MessageType::kError) {
        proto::Error e;
        if (proto::DecodeMessage(view, e) == WireError::kNone) {
          *error = std::string(proto::ToString(e.code)) + ": " + e.text;
        } else {
          *error = "error from the daemon";
        }
        return false;
      }
      if (view.type == Answer::kType) {
        if (proto::DecodeMessage(view, *answer) != WireError::kNone) {
          *error = std::string("malformed ") + proto::ToString(Answer::kType);
          return false;
        }
        done = true;
      }
      std::memmove(s.in.data(), s.in.data() + consumed, s.in_end - consumed);
      s.in_end -= consumed;
      if (done) return true;
      continue;
    }
    const int64_t left_ms = (deadline - NowNs()) / 1'000'000;
    if (left_ms <= 0) {
      *error = std::string("no ") + proto::ToString(Answer::kType) + " in time";
      return false;
    }
    pollfd p{s.fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left_ms)) <= 0) continue;
    if (s.in_end == s.in.size()) {
      *error = "message larger than the receive buffer";
      return false;
    }
    const ssize_t n = ::recv(s.fd, s.in.data() + s.in_end, s.in.size() - s.in_end, 0);
    if (n <= 0) {
      *error = "connection closed during setup";
      return false;
    }
    s.in_end += static_cast<size_t>(n);
  }
}

int Connect(const Options& o, std::string* error) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const std::string port = std::to_string(o.port);
  if (const int rc = ::getaddrinfo(o.host.c_str(), port.c_str(), &hints, &res); rc != 0) {
    *error = std::string("resolve ") + o.host + ": " + gai_strerror(rc);
    return -1;
  }
  int fd = -1;
  for (addrinfo* a = res; a != nullptr && fd < 0; a = a->ai_next) {
    fd = ::socket(a->ai_family, a->ai_socktype, a->ai_protocol);
    if (fd < 0) continue;
    if (::connect(fd, a->ai_addr, a->ai_addrlen) != 0) {
      *error = std::string("connect: ") + std::strerror(errno);
      ::close(fd);
      fd = -1;
    }
  }
  ::freeaddrinfo(res);
  if (fd >= 0) {
    const int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  }
  return fd;
}

// A UDP socket connected to the daemon's UDP port (the kernel then drops other sources).
int OpenUdp(const std::string& host, uint16_t port, std::string* error) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  const std::string service = std::to_string(port);
  if (const int rc = ::getaddrinfo(host.c_str(), service.c_str(), &hints, &res); rc != 0) {
    *error = std::string("resolve ") + host + ": " + gai_strerror(rc);
    return -1;
  }
  int fd = -1;
  for (addrinfo* a = res; a != nullptr && fd < 0; a = a->ai_next) {
    fd = ::socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK, a->ai_protocol);
    if (fd >= 0 && ::connect(fd, a->ai_addr, a->ai_addrlen) != 0) {
      ::close(fd);
      fd = -1;
    }
  }
  ::freeaddrinfo(res);
  if (fd < 0) *error = "cannot open a UDP socket to the daemon";
  const int buffer = 4 << 20;  // a tick's datagrams for 100 entities arrive in one burst
  if (fd >= 0) ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &buffer, sizeof(buffer));
  return fd;
}

// Sends `acks` as frame_ack datagrams of at most 64 (one empty one when there are none: the
// keep-alive and address proof).
void SendUdpAcks(Session& s, std::span<const proto::FrameAckEntry> acks) {
  size_t at = 0;
  do {
    const size_t n = std::min(proto::kMaxDatagramAcks, acks.size() - at);
    s.udp_ack.cookie = s.address_token;
    s.udp_ack.acks.assign(acks.begin() + static_cast<long>(at), acks.begin() + static_cast<long>(at + n));
    std::array<uint8_t, proto::kDatagramHeaderBytes + 18 + 8 * proto::kMaxDatagramAcks> out{};
    proto::DatagramHeader h;
    h.type = proto::DatagramType::kFrameAck;
    h.sequence = s.tx_sequence++;
    h.ack = s.rx_window.newest();
    h.ack_bits = s.rx_window.ack_bits();
    const size_t size =
        proto::WriteFrameAck(s.udp_ack, std::span<uint8_t>(out).subspan(proto::kDatagramHeaderBytes));
    const std::span<uint8_t> datagram(out.data(), proto::kDatagramHeaderBytes + size);
    if (size == 0 || !proto::SealDatagram(h, datagram)) return;
    ::send(s.udp_fd, datagram.data(), datagram.size(), MSG_DONTWAIT);
    at += n;
  } while (at < acks.size());
  s.last_udp_send_ns = NowNs();
}

// Bind (resent every 100 ms) until the bind_ack, then the address proof.
bool BindUdp(const Options& o, Session& s, const proto::HelloAnswer& answer, std::string* error) {
  if (answer.udp_mode == proto::UdpMode::kNone) {
    *error = "the daemon offers no UDP stream (HelloAnswer.udp_mode = none)";
    return false;
  }
  // Where the TCP connection went, unless the daemon advertises another endpoint.
  const bool advertised = answer.udp_mode == proto::UdpMode::kAdvertised;
  s.udp_fd = OpenUdp(advertised ? answer.udp_host : o.host, advertised ? answer.udp_port : o.port, error);
  if (s.udp_fd < 0) return false;
  s.session_id = answer.session_id;
  const int64_t deadline = NowNs() + 5'000'000'000;
  while (NowNs() < deadline) {
    std::array<uint8_t, proto::kMinBindBytes> out{};
    proto::DatagramHeader h;
    h.type = proto::DatagramType::kBind;
    h.sequence = s.tx_sequence++;
    const proto::DatagramBind bind{answer.session_id, answer.udp_cookie};
    const size_t n = proto::WriteBind(bind, std::span<uint8_t>(out).subspan(proto::kDatagramHeaderBytes));
    const std::span<uint8_t> datagram(out.data(), proto::kDatagramHeaderBytes + n);
    if (n == 0 || !proto::SealDatagram(h, datagram)) break;
    ::send(s.udp_fd, datagram.data(), datagram.size(), MSG_DONTWAIT);
    pollfd p{s.udp_fd, POLLIN, 0};
    if (::poll(&p, 1, 100) <= 0) continue;
    std::array<uint8_t, proto::kMaxDatagramBytes> in{};
    const ssize_t got = ::recv(s.udp_fd, in.data(), in.size(), MSG_DONTWAIT);
    if (got <= 0) continue;
    proto::DatagramHeader rh;
    std::span<const uint8_t> payload;
    proto::DatagramBindAck ack;
    if (proto::ReadDatagram(std::span<const uint8_t>(in.data(), static_cast<size_t>(got)), rh,
                            payload) != WireError::kNone ||
        rh.type != proto::DatagramType::kBindAck ||
        proto::ReadBindAck(payload, ack) != WireError::kNone || ack.session_id != s.session_id) {
      continue;
    }
    s.rx_window.Accept(rh.sequence);
    s.address_token = ack.address_token;
    SendUdpAcks(s, {});
    return true;
  }
  *error = "no bind_ack from the daemon's UDP port";
  return false;
}

// Hello, (first session) entity list and tick clock, subscribe to `ids`.
bool SetUp(const Options& o, Session& s, std::vector<uint32_t>* all_ids, TickClock* clock,
           int index, std::string* error) {
  s.fd = Connect(o, error);
  if (s.fd < 0) return false;
  s.in.resize(proto::kMaxMessageBytes + proto::kMessageHeaderBytes);
  s.ack_bytes.resize(proto::kMessageHeaderBytes + 2 + 8 * proto::kMaxListIds);
  s.ack.acks.reserve(proto::kMaxListIds);
  proto::Hello hello;
  hello.role = proto::Role::kViewer;
  hello.client_name = "capacity-loadgen";
  proto::HelloAnswer answer;
  if (!SendMessage(s.fd, hello, error) || !Await(s, &answer, 30000, error)) return false;
  if (o.udp && !BindUdp(o, s, answer, error)) return false;
  if (all_ids->empty()) {
    for (uint32_t after = 0;;) {  // the list comes in pages
      proto::EntityListRequest request;
      request.request_id = 1;
      request.after_id = after;
      proto::EntityList list;
      if (!SendMessage(s.fd, request, error) || !Await(s, &list, 30000, error)) return false;
      for (const proto::EntityEntry& e : list.entities) all_ids->push_back(e.entity_id);
      if (list.complete || list.entities.empty()) break;
      after = list.entities.back().entity_id;
    }
    std::sort(all_ids->begin(), all_ids->end());
    if (all_ids->empty()) {
      *error = "the daemon serves no entity";
      return false;
    }
    clock->period_ns = 1'000'000'000 / std::max<int>(1, answer.tick_rate_hz);
    proto::Ping ping;
    ping.ping_id = 1;
    ping.client_time_ns = static_cast<uint64_t>(NowNs());
    proto::Pong pong;
    if (!SendMessage(s.fd, ping, error) || !Await(s, &pong, 30000, error)) return false;
    clock->ref_tick = pong.server_tick;
    clock->ref_start_ns = static_cast<int64_t>(pong.tick_start_ns);
  }
  // Viewer `index` takes the next entities_per_viewer ids after the previous viewer's (wrapping),
  // so that with enough entities every viewer watches its own slice.
  const size_t n = all_ids->size();
  const size_t count = std::min<size_t>(n, static_cast<size_t>(o.entities_per_viewer));
  proto::Subscribe sub;
  sub.request_id = 2;
  sub.encoding = static_cast<uint8_t>(o.encoding);
  sub.rate_divisor = 1;
  sub.transport = o.udp ? proto::Transport::kUdp : proto::Transport::kTcp;
  const size_t first = (static_cast<size_t>(index) * count) % n;
  for (size_t k = 0; k < count; ++k) {
    const uint32_t id = (*all_ids)[(first + k) % n];
    sub.entity_ids.push_back(id);
    s.last_tick[id] = 0;
  }
  proto::Ok ok;
  if (!SendMessage(s.fd, sub, error) || !Await(s, &ok, 30000, error)) return false;
  ::fcntl(s.fd, F_SETFL, ::fcntl(s.fd, F_GETFL) | O_NONBLOCK);
  return true;
}

void FlushOut(Session& s) {
  while (!s.out.empty()) {
    const ssize_t n = ::send(s.fd, s.out.data(), s.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // EAGAIN: try again after the next read
    s.out.erase(s.out.begin(), s.out.begin() + n);
  }
}

// One PaletteFrame: count blocks, note gaps, acknowledge compact blocks.
void OnFrame(Session& s, std::span<const uint8_t> body, size_t framed_bytes, int64_t read_ns,
             const TickClock& clock, bool counting, Totals& t) {
  proto::FrameView frame;
  if (proto::ReadFrame(body, frame) != WireError::kNone) {
    ++t.bad_messages;
    return;
  }
  s.ack.acks.clear();
  proto::ByteReader reader(frame.blocks);
  int blocks = 0;
  for (int k = 0; k < frame.block_count; ++k) {
    proto::BlockHeader header;
    if (!proto::ReadBlockHeader(reader, header)) {
      ++t.bad_messages;
      break;
    }
    ++blocks;
    if (header.piece) {  // UDP only: parts of one entity's block, not reassembled here
      if (counting) ++t.pieces;
      continue;
    }
    auto it = s.last_tick.find(header.entity_id);
    if (it != s.last_tick.end()) {
      const uint32_t seen = it->second;
      if (counting && seen != 0 && frame.tick + 1 > seen + 1) t.gaps += frame.tick - seen;
      if (frame.tick + 1 > seen) it->second = frame.tick + 1;
    }
    if (header.encoding == proto::Encoding::kCompact) {
      if (counting) {
        ++t.compact_blocks;
        if (header.baseline_count == 0) ++t.keyframes;
      }
      if (s.ack.acks.size() < proto::kMaxListIds) {
        s.ack.acks.push_back({header.entity_id, frame.tick});
      } else {
        ++t.ack_overflows;
      }
    }
  }
  if (counting) {
    ++t.frames;
    t.blocks += static_cast<uint64_t>(blocks);
    t.bytes += framed_bytes;
    t.latency.Add(read_ns - clock.Start(frame.tick), static_cast<uint64_t>(blocks));
  }
  if (s.udp_fd >= 0) {
    if (!s.ack.acks.empty()) {
      SendUdpAcks(s, s.ack.acks);
      if (counting) t.acks += s.ack.acks.size();
    }
  } else if (!s.ack.acks.empty()) {
    size_t written = 0;
    if (proto::EncodeMessage(s.ack, s.ack_bytes, written) == WireError::kNone) {
      s.out.insert(s.out.end(), s.ack_bytes.begin(), s.ack_bytes.begin() + written);
      if (counting) t.acks += s.ack.acks.size();
    }
  }
}

void OnReadable(Session& s, const TickClock& clock, bool counting, Totals& t) {
  while (!s.closed) {
    if (s.in_end == s.in.size()) {  // cannot happen with a conforming daemon
      s.closed = true;
      ++t.bad_messages;
      break;
    }
    const ssize_t n = ::recv(s.fd, s.in.data() + s.in_end, s.in.size() - s.in_end, MSG_DONTWAIT);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
    if (n <= 0) {
      s.closed = true;
      break;
    }
    const int64_t read_ns = NowNs();
    s.in_end += static_cast<size_t>(n);
    size_t begin = 0;
    while (true) {
      proto::MessageView view;
      size_t consumed = 0;
      WireError werr = WireError::kNone;
      const auto status = proto::ParseStreamMessage(
          std::span<const uint8_t>(s.in.data() + begin, s.in_end - begin), proto::kMaxMessageBytes,
          view, consumed, werr);
      if (status == proto::ParseStatus::kNeedMore) break;
      if (status == proto::ParseStatus::kMalformed) {
        ++t.bad_messages;
        s.closed = true;
        break;
      }
      if (view.type == proto::MessageType::kPaletteFrame) {
        OnFrame(s, view.payload, consumed, read_ns, clock, counting, t);
      }
      begin += consumed;
    }
    if (begin > 0) {
      std::memmove(s.in.data(), s.in.data() + begin, s.in_end - begin);
      s.in_end -= begin;
    }
  }
  FlushOut(s);
}

// GET /metrics over HTTP/1.0; the body's "name{labels} value" lines by their left part.
std::optional<std::unordered_map<std::string, double>> ScrapeMetrics(const Options& o) {
  Options m = o;
  m.port = o.metrics_port;
  std::string error;
  const int fd = Connect(m, &error);
  if (fd < 0) return std::nullopt;
  const std::string request = "GET /metrics HTTP/1.0\r\nHost: " + o.host + "\r\n\r\n";
  std::string text;
  if (SendAll(fd, std::vector<uint8_t>(request.begin(), request.end()), &error)) {
    char buffer[16384];
    while (true) {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 3000) <= 0) break;
      const ssize_t n = ::recv(fd, buffer, sizeof(buffer), 0);
      if (n <= 0) break;
      text.append(buffer, static_cast<size_t>(n));
    }
  }
  ::close(fd);
  std::unordered_map<std::string, double> values;
  size_t pos = text.find("\r\n\r\n");
  pos = pos == std::string::npos ? 0 : pos + 4;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string::npos) eol = text.size();
    const std::string line = text.substr(pos, eol - pos);
    pos = eol + 1;
    if (line.empty() || line[0] == '#') continue;
    const size_t space = line.rfind(' ');
    if (space == std::string::npos) continue;
    values[line.substr(0, space)] = std::strtod(line.c_str() + space + 1, nullptr);
  }
  if (values.empty()) return std::nullopt;
  return values;
}

// User + system CPU seconds of another process on this machine, or -1.
double ProcessCpuSeconds(int pid) {
  const std::string path = "/proc/" + std::to_string(pid) + "/stat";
  FILE* f = std::fopen(path.c_str(), "r");
  if (f == nullptr) return -1.0;
  char buffer[1024];
  const size_t n = std::fread(buffer, 1, sizeof(buffer) - 1, f);
  std::fclose(f);
  buffer[n] = '\0';
  const char* p = std::strrchr(buffer, ')');  // the command name may hold spaces
  if (p == nullptr) return -1.0;
  // Fields after ")": state(3) ... utime(14) stime(15).
  unsigned long long utime = 0, stime = 0;
  if (std::sscanf(p + 1, " %*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %llu %llu", &utime,
                  &stime) != 2) {
    return -1.0;
  }
  return static_cast<double>(utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

void OnUdpReadable(Session& s, const TickClock& clock, bool counting, Totals& t) {
  std::array<uint8_t, proto::kMaxDatagramBytes + 1> in;
  while (true) {
    const ssize_t n = ::recv(s.udp_fd, in.data(), in.size(), MSG_DONTWAIT);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    const int64_t read_ns = NowNs();
    proto::DatagramHeader h;
    std::span<const uint8_t> payload;
    if (proto::ReadDatagram(std::span<const uint8_t>(in.data(), static_cast<size_t>(n)), h,
                            payload) != WireError::kNone ||
        h.type != proto::DatagramType::kFrame || !s.rx_window.Accept(h.sequence)) {
      if (counting) ++t.bad_messages;
      continue;
    }
    if (counting) ++t.datagrams;
    OnFrame(s, payload, static_cast<size_t>(n), read_ns, clock, counting, t);
  }
}

double CpuSeconds() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e6;
}

int Usage(const char* problem) {
  std::fprintf(stderr,
               "capacity_loadgen: %s\nusage: capacity_loadgen --port P [--host H] [--viewers 100] "
               "[--entities-per-viewer 100] [--seconds 30] [--warmup 3] [--encoding compact|raw]\n"
               "       [--metrics-port M] [--daemon-pid PID] [--transport tcp|udp]\n",
               problem);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return Usage(("missing value after " + a).c_str());
    const std::string v = argv[++i];
    char* end = nullptr;
    const double number = std::strtod(v.c_str(), &end);
    const bool numeric = end != v.c_str() && *end == '\0' && number >= 0 && number <= 1e6;
    if (a == "--host") {
      o.host = v;
    } else if (a == "--transport" && (v == "tcp" || v == "udp")) {
      o.udp = v == "udp";
    } else if (a == "--encoding" && (v == "compact" || v == "raw")) {
      o.encoding = v == "raw" ? proto::Encoding::kRaw : proto::Encoding::kCompact;
    } else if (!numeric) {
      return Usage(("bad option or value: " + a + " " + v).c_str());
    } else if (a == "--port" && number >= 1 && number <= 65535) {
      o.port = static_cast<uint16_t>(number);
    } else if (a == "--metrics-port" && number >= 1 && number <= 65535) {
      o.metrics_port = static_cast<uint16_t>(number);
    } else if (a == "--daemon-pid" && number >= 1) {
      o.daemon_pid = static_cast<int>(number);
    } else if (a == "--viewers" && number >= 1 && number <= 1000) {
      o.viewers = static_cast<int>(number);
    } else if (a == "--entities-per-viewer" && number >= 1 && number <= 1024) {
      o.entities_per_viewer = static_cast<int>(number);
    } else if (a == "--seconds" && number > 0) {
      o.seconds = number;
    } else if (a == "--warmup") {
      o.warmup = number;
    } else {
      return Usage(("bad option or value: " + a + " " + v).c_str());
    }
  }
  if (o.port == 0) return Usage("--port is required");

  std::vector<std::unique_ptr<Session>> sessions;
  std::vector<uint32_t> ids;
  TickClock clock;
  const int64_t setup_start = NowNs();
  for (int i = 0; i < o.viewers; ++i) {
    auto s = std::make_unique<Session>();
    std::string error;
    if (!SetUp(o, *s, &ids, &clock, i, &error)) {
      std::fprintf(stderr, "capacity_loadgen: viewer %d: %s\n", i, error.c_str());
      return 1;
    }
    sessions.push_back(std::move(s));
  }
  const double setup_seconds = static_cast<double>(NowNs() - setup_start) / 1e9;
  const int ep = ::epoll_create1(0);
  for (size_t i = 0; i < sessions.size(); ++i) {
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.u64 = i;
    ::epoll_ctl(ep, EPOLL_CTL_ADD, sessions[i]->fd, &ev);
    if (sessions[i]->udp_fd >= 0) {
      ev.data.u64 = i | (uint64_t{1} << 32);
      ::epoll_ctl(ep, EPOLL_CTL_ADD, sessions[i]->udp_fd, &ev);
    }
  }
  Totals totals;
  const int64_t count_start = NowNs() + static_cast<int64_t>(o.warmup * 1e9);
  const int64_t end = count_start + static_cast<int64_t>(o.seconds * 1e9);
  double cpu_at_count_start = -1.0;
  double daemon_cpu_start = -1.0;
  std::optional<std::unordered_map<std::string, double>> metrics_start, metrics_end;
  std::array<epoll_event, 128> events;
  while (true) {
    const int64_t now = NowNs();
    if (now >= end) break;
    const bool counting = now >= count_start;
    if (counting && cpu_at_count_start < 0) {
      if (o.metrics_port != 0) metrics_start = ScrapeMetrics(o);
      cpu_at_count_start = CpuSeconds();
      if (o.daemon_pid != 0) daemon_cpu_start = ProcessCpuSeconds(o.daemon_pid);
    }
    const int wait_ms = static_cast<int>(std::min<int64_t>(100, (end - now) / 1'000'000 + 1));
    const int n = ::epoll_wait(ep, events.data(), static_cast<int>(events.size()), wait_ms);
    if (o.udp) {  // keep-alives: a UDP session silent for 3 s gets no frames
      const int64_t t = NowNs();
      for (auto& s : sessions) {
        if (t - s->last_udp_send_ns > 250'000'000) SendUdpAcks(*s, {});
      }
    }
    for (int k = 0; k < n; ++k) {
      const uint64_t key = events[static_cast<size_t>(k)].data.u64;
      Session& s = *sessions[key & 0xffffffffu];
      if (s.closed) continue;
      if ((key >> 32) != 0) {
        OnUdpReadable(s, clock, counting, totals);
        continue;
      }
      OnReadable(s, clock, counting, totals);
      if (s.closed) {
        ++totals.closed_sessions;
        ::epoll_ctl(ep, EPOLL_CTL_DEL, s.fd, nullptr);
      }
    }
  }
  const double cpu = cpu_at_count_start < 0 ? 0.0 : CpuSeconds() - cpu_at_count_start;
  const double daemon_cpu_end = o.daemon_pid != 0 ? ProcessCpuSeconds(o.daemon_pid) : -1.0;
  if (o.metrics_port != 0) metrics_end = ScrapeMetrics(o);
  uint64_t subscriptions = 0;
  for (const auto& s : sessions) subscriptions += s->last_tick.size();

  nlohmann::ordered_json out;
  out["viewers"] = o.viewers;
  out["entities_served"] = ids.size();
  out["subscriptions"] = subscriptions;
  out["encoding"] = o.encoding == proto::Encoding::kRaw ? "raw" : "compact";
  out["transport"] = o.udp ? "udp" : "tcp";
  out["setup_seconds"] = setup_seconds;
  out["seconds"] = o.seconds;
  out["frames"] = totals.frames;
  out["blocks"] = totals.blocks;
  out["blocks_per_s"] = static_cast<double>(totals.blocks) / o.seconds;
  out["expected_blocks_per_s"] =
      static_cast<double>(subscriptions) * 1e9 / static_cast<double>(clock.period_ns);
  out["keyframes"] = totals.keyframes;
  out["pieces"] = totals.pieces;
  if (o.udp) out["datagrams"] = totals.datagrams;
  out["gaps"] = totals.gaps;
  out["acks"] = totals.acks;
  out["bytes"] = totals.bytes;
  out["bad_messages"] = totals.bad_messages;
  out["closed_sessions"] = totals.closed_sessions;
  out["loadgen_cpu_seconds"] = cpu;
  out["loadgen_cpu_share"] = cpu / o.seconds;
  out["tick_start_to_read_ms"] = {{"p50", totals.latency.QuantileMs(0.5)},
                                  {"p90", totals.latency.QuantileMs(0.9)},
                                  {"p99", totals.latency.QuantileMs(0.99)},
                                  {"max", totals.latency.QuantileMs(1.0)}};
  if (metrics_start && metrics_end) {
    const auto end_value = [&](const std::string& key) {
      const auto it = metrics_end->find(key);
      return it == metrics_end->end() ? 0.0 : it->second;
    };
    const auto delta = [&](const std::string& key) {
      const auto it = metrics_start->find(key);
      return end_value(key) - (it == metrics_start->end() ? 0.0 : it->second);
    };
    const auto quantiles_ms = [&](const std::string& name) {
      const std::string q = name + "{quantile=";
      return nlohmann::ordered_json{{"p50", end_value(q + "\"0.5\"}") * 1e3},
                            {"p90", end_value(q + "\"0.9\"}") * 1e3},
                            {"p99", end_value(q + "\"0.99\"}") * 1e3},
                            {"max", end_value(q + "\"1\"}") * 1e3}};
    };
    out["daemon"] = {
        {"tick_ms", quantiles_ms("posecast_tick_duration_seconds")},
        // Measured in the daemon: tick start to the frame's last byte handed to the socket.
        {"tick_to_wire_ms", quantiles_ms("posecast_tick_to_wire_seconds")},
        {"window_ticks", std::min(4096.0, end_value("posecast_tick_duration_seconds_count"))},
        {"ticks", delta("posecast_ticks_total")},
        {"overruns", delta("posecast_tick_overruns_total")},
        {"skipped_ticks", delta("posecast_ticks_skipped_total")},
        {"frames_sent", delta("posecast_frames_sent_total")},
        {"frames_dropped", delta("posecast_frames_dropped_total")},
        {"keyframes", delta("posecast_keyframes_total")},
        {"block_cache_hits", delta("posecast_block_cache_hits_total")},
        {"block_cache_misses", delta("posecast_block_cache_misses_total")},
        {"entities", end_value("posecast_entities")},
        {"subscriptions", end_value("posecast_subscriptions")}};
    if (daemon_cpu_start >= 0 && daemon_cpu_end >= 0) {
      // All daemon threads (tick, workers, network): what the load costs on a quiet machine.
      const double cpu = daemon_cpu_end - daemon_cpu_start;
      const double ticks = out["daemon"]["ticks"].get<double>();
      out["daemon"]["cpu_share"] = cpu / o.seconds;
      out["daemon"]["cpu_ms_per_tick"] = ticks > 0 ? cpu * 1e3 / ticks : 0.0;
    }
  } else if (o.metrics_port != 0) {
    out["daemon"] = nullptr;
  }
  std::printf("%s\n", out.dump().c_str());
  for (auto& s : sessions) {
    ::close(s->fd);
    if (s->udp_fd >= 0) ::close(s->udp_fd);
  }
  ::close(ep);
  return totals.closed_sessions == 0 ? 0 : 1;
}
