// End to end on simulated time: the real Engine (ManualClock, one RunTick per 1/60 s) and the
// daemon's UDP rules (UdpCore) stream the demo entity to the real client library (HandleDatagram,
// no sockets) through fault-injecting links (netsim/link.h) in both directions. Seeds fixed, so
// every run is the same. Stated bounds (asserted):
//   - 10% loss and 50 ± 30 ms one-way delay both ways: every delivered datagram decodes, or, in
//     the corruption run, is refused by its checksum before anything is read; every decoded pose
//     is the server's pose of that tick (codec tolerance), and the pose shown is never older than
//     kMaxStaleTicks;
//   - after a 1 s outage the client shows a freshly decoded pose within one round trip plus two
//     ticks of the link coming back;
//   - replayed and spoofed datagrams (to either end) change nothing, and an address that only
//     sends binds with a spoofed source never receives more bytes than it sent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "client/lib/client.h"
#include "netsim/link.h"
#include "server/daemon/engine.h"
#include "server/daemon/udp_transport.h"

namespace posecast {
namespace {

constexpr int64_t kTickNs = 16'666'667;
constexpr int64_t kMs = 1'000'000;
constexpr double kMaxStaleTicks = 12.0;  // 200 ms: the bound stated for 10% loss, 50±30 ms

struct SimClientClock final : client::Clock {
  int64_t now = 0;
  int64_t NowNs() override { return now; }
};

struct Scenario {
  netsim::LinkConfig up, down;
  int64_t duration_ns = 8'000'000'000;
  int64_t outage_start_ns = -1, outage_ns = 0;
  bool spoofed_binds = false;  // an attacker replays the client's bind from a victim address
};

struct Result {
  uint64_t datagrams_delivered = 0, corrupted_delivered = 0;
  uint64_t accepted = 0, refused = 0, corrupted_accepted = 0;
  std::map<protocol::WireError, uint64_t> corrupted_by_error;  // ReadDatagram on damaged ones
  uint64_t decode_failures = 0, frames_decoded = 0, pose_mismatches = 0;
  double max_stale = 0.0, p99_stale = 0.0;
  int64_t recovery_ns = -1;  // outage end -> first freshly decoded pose shown
  double rtt_ns = 0.0;
  uint64_t victim_received = 0, victim_sent = 0;  // bytes to / from the spoofed address
  uint64_t frame_bytes = 0, blocks = 0;
  int joints = 0;
  double final_delay_ticks = 0.0;
};

class Sim {
 public:
  explicit Sim(const Scenario& s)
      : scenario_(s), up_(s.up), down_(s.down), engine_(engine_clock_, Options(), nullptr),
        core_(daemon::UdpKeys(), daemon::UdpCore::Options{}) {}

  static daemon::EngineOptions Options() {
    daemon::EngineOptions o;
    o.tick_rate_hz = 60;
    o.workers = 0;
    return o;
  }

  Result Run() {
    std::string error;
    EXPECT_TRUE(engine_.AddRig({"default", "default"}, &error)) << error;
    std::vector<std::string> problems;
    EXPECT_TRUE(engine_.AddGraph({"default", "default", "default"}, &problems));
    const uint32_t id = engine_.CreateEntity(daemon::DemoEntity(), 0, &error);
    EXPECT_NE(id, 0u) << error;
    const auto catalog = engine_.catalog();
    const daemon::CatalogEntity* entity = catalog->FindEntity(id);
    EXPECT_NE(entity, nullptr);
    const daemon::LoadedRig& rig = *entity->rig_asset;
    result_.joints = rig.codec.num_joints();

    // Session 1: hello (cookie), UDP subscription.
    protocol::HelloAnswer hello;
    hello.session_id = 1;
    hello.udp_cookie = core_.Register(1, 0);
    auto outbox = std::make_shared<daemon::Outbox>(8, 4096);
    core_.SetOutbox(1, outbox);
    daemon::Command sub;
    sub.kind = daemon::Command::Kind::kSubscribe;
    sub.session_id = 1;
    sub.outbox = outbox;
    sub.transport = protocol::Transport::kUdp;
    sub.encoding = protocol::Encoding::kCompact;
    engine_.Push(std::move(sub));

    client::ClientOptions options;
    options.transport = protocol::Transport::kUdp;
    client_ = std::make_unique<client::Client>(options, &client_clock_);
    protocol::EntityEntry entry;
    entry.entity_id = id;
    entry.name = entity->name;
    entry.rig = entity->rig;
    entry.graph = entity->graph;
    protocol::RigInfo info;
    info.rig = rig.name;
    info.content_hash = rig.hash;
    info.joint_names = rig.joint_names;
    info.codec = rig.codec;
    client_->AttachOffline(hello, {entry}, {info});
    client_->SetTimeReference(0.0, 0, 0);  // tick k starts at k * period on both clocks
    client_->datagram_sender = [this](std::span<const uint8_t> d) {
      if (d.size() >= 4 && d[3] == static_cast<uint8_t>(protocol::DatagramType::kBind)) {
        captured_bind_.assign(d.begin(), d.end());
      }
      up_.Send(d, now_);
    };
    client_->on_frame = [&](const client::FrameInfo& f) {
      result_.frame_bytes += f.bytes;
      ++result_.blocks;
      CheckPose(f.entity_id, f.tick);
    };
    client_->BeginUdpBind();

    struct Sink final : daemon::DatagramSink {
      Sim* sim;
      bool SendTo(const daemon::UdpEndpoint& to, std::span<const uint8_t> d) override {
        if (to == sim->client_ep_) {
          sim->down_.Send(d, sim->now_);
        } else {
          sim->result_.victim_received += d.size();
        }
        return true;
      }
    } sink;
    sink.sim = this;

    std::vector<double> stale;
    std::vector<glm::mat4> palette(static_cast<size_t>(result_.joints));
    int64_t tick = 0;
    const int64_t outage_end = scenario_.outage_start_ns + scenario_.outage_ns;
    for (now_ = 0; now_ < scenario_.duration_ns; now_ += kMs) {
      client_clock_.now = now_;
      engine_clock_.SleepUntilNs(now_);
      if (now_ >= tick * kTickNs) {
        engine_.RunTick(tick, 1);
        RecordServerPose(id, static_cast<uint32_t>(tick));
        core_.Flush(now_, sink);
        ++tick;
      }
      up_.Deliver(now_, [&](std::span<const uint8_t> d, bool) { core_.OnDatagram(client_ep_, d, now_, sink); });
      down_.Deliver(now_, [&](std::span<const uint8_t> d, bool corrupted) {
        ++result_.datagrams_delivered;
        result_.corrupted_delivered += corrupted ? 1 : 0;
        if (corrupted) {
          protocol::DatagramHeader h;
          std::span<const uint8_t> payload;
          ++result_.corrupted_by_error[protocol::ReadDatagram(d, h, payload)];
        }
        const uint64_t failures = client_->decode_failures();
        const bool accepted = client_->HandleDatagram(d);
        (accepted ? result_.accepted : result_.refused) += 1;
        if (accepted && d.size() >= 4 &&
            d[3] == static_cast<uint8_t>(protocol::DatagramType::kFrame)) {
          last_accepted_frame_.assign(d.begin(), d.end());
        }
        result_.corrupted_accepted += corrupted && accepted ? 1 : 0;
        // Every clean datagram decodes; a damaged one is refused whole, so none fails either.
        if (client_->decode_failures() != failures) {
          ADD_FAILURE() << "a clean datagram failed to decode at " << now_ / kMs
                        << " ms: " << client_->last_error();
        }
      });
      client_->ServiceUdp();
      if (scenario_.spoofed_binds && !captured_bind_.empty() && now_ % (100 * kMs) == 0) {
        result_.victim_sent += captured_bind_.size();
        core_.OnDatagram(victim_ep_, captured_bind_, now_, sink);
      }
      // Render at 60 Hz (phase-shifted from the ticks), after the stream has started.
      if (now_ % kTickNs < kMs && now_ > 500 * kMs) {
        const double render = client_->RenderTick();
        client::JitterBuffer::SampleInfo info;
        if (client_->Sample(id, render, palette, nullptr, &info)) {
          const double age = client_->ServerTickNow() - info.effective_tick;
          const bool in_outage = scenario_.outage_ns > 0 && now_ >= scenario_.outage_start_ns &&
                                 now_ < outage_end + 500 * kMs;
          if (!in_outage) stale.push_back(age);
          const bool fresh = info.mode != client::JitterBuffer::SampleMode::kHeld &&
                             info.mode != client::JitterBuffer::SampleMode::kExtrapolated &&
                             age <= client_->playout().delay() + 1.0;
          if (scenario_.outage_ns > 0 && now_ >= outage_end && result_.recovery_ns < 0 && fresh) {
            result_.recovery_ns = now_ - outage_end;
          }
        }
      }
    }
    std::sort(stale.begin(), stale.end());
    if (!stale.empty()) {
      result_.max_stale = stale.back();
      result_.p99_stale = stale[static_cast<size_t>(0.99 * static_cast<double>(stale.size() - 1))];
    }
    result_.decode_failures = client_->decode_failures();
    result_.frames_decoded = client_->frames_decoded();
    result_.final_delay_ticks = client_->playout().delay();
    result_.rtt_ns = (scenario_.up.delay_ms + scenario_.down.delay_ms) * 1e6;
    return result_;
  }

  client::Client& client() { return *client_; }
  // The newest frame datagram the client accepted, byte for byte (checksum and all).
  const std::vector<uint8_t>& last_accepted_frame() const { return last_accepted_frame_; }
  const daemon::UdpCounters& udp_counters() const { return core_.counters(); }

 private:
  void RecordServerPose(uint32_t id, uint32_t tick) {
    const std::span<const glm::mat4> p = engine_.palette(id);
    std::vector<glm::mat4>& copy = server_poses_[tick];
    copy.assign(p.begin(), p.end());
    while (server_poses_.size() > 256) server_poses_.erase(server_poses_.begin());
  }
  void CheckPose(uint32_t id, uint32_t tick) {
    const client::EntityState* e = client_->FindEntity(id);
    const client::JitterBuffer::Frame* f = e != nullptr ? e->frames.Find(tick) : nullptr;
    const auto it = server_poses_.find(tick);
    if (f == nullptr || it == server_poses_.end()) return;
    float worst = 0.0f;
    for (size_t j = 0; j < it->second.size(); ++j) {
      for (int c = 0; c < 4; ++c) {
        for (int r = 0; r < 3; ++r) worst = std::max(worst, std::fabs(f->palette[j][c][r] - it->second[j][c][r]));
      }
    }
    if (worst > 2e-3f) ++result_.pose_mismatches;
  }

  Scenario scenario_;
  std::vector<uint8_t> last_accepted_frame_;
  netsim::Link up_, down_;
  daemon::ManualClock engine_clock_;
  daemon::Engine engine_;
  daemon::UdpCore core_;
  SimClientClock client_clock_;
  std::unique_ptr<client::Client> client_;
  daemon::UdpEndpoint client_ep_{asio::ip::make_address("127.0.0.1"), 40000};
  daemon::UdpEndpoint victim_ep_{asio::ip::make_address("127.0.0.1"), 40001};
  std::vector<uint8_t> captured_bind_;
  std::map<uint32_t, std::vector<glm::mat4>> server_poses_;
  int64_t now_ = 0;
  Result result_;
};

netsim::LinkConfig Lossy(uint64_t seed) {
  netsim::LinkConfig c;
  c.loss = 0.10;
  c.delay_ms = 50;
  c.jitter_ms = 30;
  c.seed = seed;
  return c;
}

TEST(UdpSim, LossAndJitterEveryDatagramDecodesAndThePoseStaysFresh) {
  Scenario s;
  s.up = Lossy(11);
  s.down = Lossy(12);
  Sim sim(s);
  const Result r = sim.Run();
  EXPECT_GT(r.datagrams_delivered, 350u);  // ~480 sent in 8 s, 10% lost
  EXPECT_EQ(r.refused, 0u);
  EXPECT_EQ(r.decode_failures, 0u);
  EXPECT_EQ(r.pose_mismatches, 0u);
  EXPECT_EQ(r.frames_decoded, r.blocks);
  EXPECT_LE(r.max_stale, kMaxStaleTicks);
  std::printf("[udp sim] 10%% loss, 50±30 ms: %llu datagrams, %llu poses, stale p99 %.2f max %.2f ticks, "
              "playout delay %.2f ticks, %.3f B/joint/tick\n",
              static_cast<unsigned long long>(r.datagrams_delivered),
              static_cast<unsigned long long>(r.frames_decoded), r.p99_stale, r.max_stale,
              r.final_delay_ticks,
              static_cast<double>(r.frame_bytes) / (static_cast<double>(r.joints) * static_cast<double>(r.blocks)));
}

TEST(UdpSim, AfterAOneSecondOutageFullFidelityReturnsWithinOneRoundTripPlusTwoTicks) {
  Scenario s;
  s.up = Lossy(21);
  s.down = Lossy(22);
  s.outage_start_ns = 3'000'000'000;
  s.outage_ns = 1'000'000'000;
  s.up.outages.push_back({s.outage_start_ns, s.outage_start_ns + s.outage_ns});
  s.down.outages.push_back({s.outage_start_ns, s.outage_start_ns + s.outage_ns});
  Sim sim(s);
  const Result r = sim.Run();
  ASSERT_GE(r.recovery_ns, 0) << "never recovered";
  EXPECT_LE(static_cast<double>(r.recovery_ns), r.rtt_ns + 2.0 * kTickNs);
  EXPECT_EQ(r.decode_failures, 0u);
  EXPECT_EQ(r.pose_mismatches, 0u);
  EXPECT_LE(r.max_stale, kMaxStaleTicks);  // outside the outage (and 0.5 s after it)
  std::printf("[udp sim] 1 s outage: fresh pose %.1f ms after the link returned (bound %.1f ms)\n",
              static_cast<double>(r.recovery_ns) / 1e6, (r.rtt_ns + 2.0 * kTickNs) / 1e6);
}

TEST(UdpSim, CorruptionDuplicationAndReorderingAreRejectedCleanlyAndTheStreamGoesOn) {
  Scenario s;
  s.up = Lossy(31);
  s.down = Lossy(32);
  for (netsim::LinkConfig* c : {&s.up, &s.down}) {
    c->duplicate = 0.05;
    c->corrupt = 0.05;
    c->reorder = 0.05;
    c->reorder_ms = 40;
  }
  s.duration_ns = 30'000'000'000;  // enough damaged datagrams to mean something
  Sim sim(s);
  const Result r = sim.Run();
  EXPECT_GT(r.corrupted_delivered, 40u);
  EXPECT_EQ(r.corrupted_accepted, 0u);  // the checksum refused every damaged datagram
  EXPECT_EQ(r.corrupted_by_error.count(protocol::WireError::kNone), 0u);
  std::string by_error;
  for (const auto& [error, n] : r.corrupted_by_error) by_error += std::string(" ") + protocol::ToString(error) + "=" + std::to_string(n);
  std::printf("[udp sim] damaged datagrams by the first check they failed:%s\n", by_error.c_str());
  const client::Client::UdpStats& stats = sim.client().udp_stats();
  EXPECT_GT(stats.damaged, 0u);
  EXPECT_LE(stats.damaged, r.corrupted_delivered);
  EXPECT_GT(sim.udp_counters().rejected_damaged.load(), 0u);  // damaged acks, the other way
  EXPECT_EQ(r.decode_failures, 0u);
  EXPECT_EQ(r.pose_mismatches, 0u);  // so no wrong pose is ever shown
  EXPECT_GT(r.frames_decoded, 1250u);
  EXPECT_LE(r.max_stale, kMaxStaleTicks);
  std::printf("[udp sim] 5%% corruption/duplication/reordering: %llu corrupted delivered (%llu failed the "
              "checksum, 0 accepted), %llu refused in all, %llu poses decoded, 0 wrong\n",
              static_cast<unsigned long long>(r.corrupted_delivered), static_cast<unsigned long long>(stats.damaged),
              static_cast<unsigned long long>(r.refused), static_cast<unsigned long long>(r.frames_decoded));
}

TEST(UdpSim, SpoofedBindSourcesNeverGetMoreBytesThanTheySentAndReplaysChangeNothing) {
  Scenario s;
  s.up = Lossy(41);
  s.down = Lossy(42);
  s.duration_ns = 3'000'000'000;
  s.spoofed_binds = true;
  Sim sim(s);
  const Result r = sim.Run();
  EXPECT_GT(r.victim_sent, 0u);
  EXPECT_LE(r.victim_received, r.victim_sent);
  EXPECT_GT(r.frames_decoded, 100u);  // the real client kept its stream
  // Replays into the client: a frame datagram it already accepted, byte for byte (so it passes
  // the checksum and every other check but the sequence window), is refused as a replay and
  // changes nothing.
  client::Client& c = sim.client();
  const client::EntityState* e = c.entities().front().get();
  const uint32_t newest = e->frames.newest_tick();
  const uint64_t decoded = c.frames_decoded();
  const std::vector<uint8_t> replay = sim.last_accepted_frame();
  ASSERT_FALSE(replay.empty());
  protocol::DatagramHeader header;
  std::span<const uint8_t> payload;
  ASSERT_EQ(protocol::ReadDatagram(replay, header, payload), protocol::WireError::kNone)
      << "the replayed datagram must pass the checksum, or the test shows nothing";
  ASSERT_EQ(header.type, protocol::DatagramType::kFrame);
  const client::Client::UdpStats before = c.udp_stats();
  EXPECT_FALSE(c.HandleDatagram(replay));
  EXPECT_EQ(c.udp_stats().replayed, before.replayed + 1);
  EXPECT_EQ(c.udp_stats().damaged, before.damaged);
  EXPECT_EQ(c.frames_decoded(), decoded);
  EXPECT_EQ(e->frames.newest_tick(), newest);
  // A forged frame datagram with junk instead of a checksum is refused as damaged, not as a
  // replay, and changes nothing either.
  std::vector<uint8_t> forged(40, 0);
  forged[0] = 'P';
  forged[1] = 'C';
  forged[2] = protocol::kDatagramVersion;
  forged[3] = static_cast<uint8_t>(protocol::DatagramType::kFrame);
  EXPECT_FALSE(c.HandleDatagram(forged));
  EXPECT_EQ(c.udp_stats().replayed, before.replayed + 1);
  EXPECT_EQ(c.udp_stats().damaged, before.damaged + 1);
  EXPECT_EQ(c.frames_decoded(), decoded);
  EXPECT_EQ(e->frames.newest_tick(), newest);
}

}  // namespace
}  // namespace posecast
