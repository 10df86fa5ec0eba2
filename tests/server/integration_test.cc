// Loopback integration with the real posecastd subprocess on 127.0.0.1 (ephemeral ports):
// raw palettes equal the daemon's own record, compact ones stay within the error bound, control
// is token-gated and takes effect on the next ticks, hostile peers are dropped while others keep
// streaming, and a restart with --state-dir restores entities while clients reconnect.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "client/lib/client.h"
#include "protocol/asset_rig.h"
#include "protocol/frame.h"
#include "protocol/message_serialize.h"
#include "server/daemon/pose_history.h"
#include "support/process.h"
#include "support/raw_peer.h"

namespace posecast {
namespace {

using testing::ClosedByPeer;
using testing::DaemonProcess;
using testing::HttpGet;
using testing::MetricValue;
using testing::RawConnect;
using testing::RawPeer;
using testing::SendAll;

std::filesystem::path TempDir(const std::string& name) {
  return posecast::testing::FreshTempDir("" + name);
}

client::ClientOptions Options(uint16_t port, protocol::Encoding encoding) {
  client::ClientOptions o;
  o.port = port;
  o.encoding = encoding;
  return o;
}

void PollFor(std::vector<client::Client*> clients, int ms) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
  while (std::chrono::steady_clock::now() < end) {
    for (client::Client* c : clients) c->Poll(5);
  }
}

// Polls until done() or timeout_ms (generous: sanitizer builds on a loaded machine are slow).
template <class Done>
bool PollUntil(std::vector<client::Client*> clients, int timeout_ms, Done done) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (!done()) {
    if (std::chrono::steady_clock::now() >= end) return false;
    for (client::Client* c : clients) c->Poll(5);
  }
  return true;
}

TEST(DaemonIntegration, RawEqualsDaemonPoseAndCompactStaysWithinBound) {
  DaemonProcess d({"--listen", "127.0.0.1:0", "--for", "8s"});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  client::Client raw(Options(port, protocol::Encoding::kRaw));
  client::Client compact(Options(port, protocol::Encoding::kCompact));
  std::string error;
  ASSERT_TRUE(raw.Connect(&error)) << error;
  ASSERT_TRUE(compact.Connect(&error)) << error;
  ASSERT_EQ(raw.entities().size(), 1u);
  const uint32_t id = raw.entities()[0]->id;
  EXPECT_EQ(raw.entities()[0]->name, "demo");
  const int joints = raw.entities()[0]->rig_state->codec.num_joints();

  std::map<uint32_t, std::vector<glm::mat4>> raw_frames, compact_frames;
  std::map<uint32_t, glm::mat4> raw_models;
  auto capture = [&](client::Client& c, std::map<uint32_t, std::vector<glm::mat4>>& into,
                     std::map<uint32_t, glm::mat4>* models) {
    c.on_frame = [&c, &into, models](const client::FrameInfo& info) {
      const client::EntityState* e = c.FindEntity(info.entity_id);
      const client::JitterBuffer::Frame* f = e->frames.Find(info.tick);
      if (f == nullptr) return;
      into[info.tick] = f->palette;
      if (models != nullptr) (*models)[info.tick] = f->model;
    };
  };
  capture(raw, raw_frames, &raw_models);
  capture(compact, compact_frames, nullptr);
  PollUntil({&raw, &compact}, 6000,
            [&] { return raw_frames.size() > 40 && compact_frames.size() > 40; });
  ASSERT_GT(raw_frames.size(), 30u);
  ASSERT_GT(compact_frames.size(), 30u);
  EXPECT_EQ(compact.decode_failures(), 0u);

  // Raw: the daemon's own record (pose query) answers exactly what a history fed this raw frame
  // answers (the encoding is deterministic), within its stated bound of the exact world joints.
  const uint32_t probe_tick = raw_frames.rbegin()->first;
  std::vector<std::array<float, 12>> world;
  ASSERT_TRUE(raw.QueryPose(id, probe_tick, &world, &error)) << error;
  ASSERT_EQ(static_cast<int>(world.size()), joints);
  const protocol::RigCodec& codec = raw.entities()[0]->rig_state->codec;
  daemon::WorldHistory local(codec.binds, 1);
  local.Record(probe_tick, raw_models[probe_tick], raw_frames[probe_tick]);
  std::vector<std::array<float, 12>> expected;
  std::vector<daemon::WorldHistory::Bound> bounds;
  ASSERT_TRUE(local.Find(probe_tick, expected));
  ASSERT_TRUE(local.ErrorBound(probe_tick, bounds));
  EXPECT_EQ(world, expected);
  // The whole answer carries the tick's model matrix exactly as the frame did, and the newest
  // tick held when asked for it.
  protocol::PoseAnswer full;
  ASSERT_TRUE(raw.QueryPose(id, probe_tick, &full, &error)) << error;
  EXPECT_EQ(full.tick, probe_tick);
  EXPECT_EQ(full.joint_world, world);
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 3; ++r) EXPECT_EQ(full.model[c * 3 + r], raw_models[probe_tick][c][r]);
  }
  protocol::PoseAnswer newest;
  ASSERT_TRUE(raw.QueryPose(id, protocol::kNewestTick, &newest, &error)) << error;
  EXPECT_GE(newest.tick, probe_tick);
  EXPECT_LT(newest.tick, probe_tick + 600);
  EXPECT_EQ(newest.joint_world.size(), world.size());
  for (int j = 0; j < joints; ++j) {
    const glm::mat4 w = raw_models[probe_tick] * raw_frames[probe_tick][j] * codec.binds[j];
    const glm::vec3 t(world[j][9], world[j][10], world[j][11]);
    EXPECT_LE(glm::length(t - glm::vec3(w[3])), bounds[j].translation + 1e-6f) << j;
  }

  // Compact: skinned vertices within 1e-4 * H of raw for every common tick.
  std::vector<uint8_t> glb;
  ASSERT_TRUE(raw.FetchAsset(raw.entities()[0]->rig_state->hash, &glb, &error)) << error;
  protocol::testing::AssetRig asset;
  ASSERT_TRUE(asset.LoadMemory(glb, "default", &error)) << error;
  std::vector<glm::vec3> exact, decoded;
  int compared = 0;
  double worst = 0.0;
  for (const auto& [tick, palette] : compact_frames) {
    const auto it = raw_frames.find(tick);
    if (it == raw_frames.end()) continue;
    asset.Skin(it->second, exact);
    asset.Skin(palette, decoded);
    for (size_t v = 0; v < exact.size(); ++v)
      worst = std::max<double>(worst, glm::length(exact[v] - decoded[v]));
    ++compared;
  }
  EXPECT_GT(compared, 20);
  EXPECT_LE(worst, 1e-4 * asset.size_h()) << "H = " << asset.size_h();

  // A pose query outside the history is refused with a reason, not a crash.
  EXPECT_FALSE(raw.QueryPose(id, 1u << 30, &world, &error));
  EXPECT_NE(error.find("tick_unavailable"), std::string::npos) << error;
}

TEST(DaemonIntegration, ControllerChangesPoseViewersAreRefused) {
  const auto dir = TempDir("control");
  {
    std::ofstream config(dir / "twins.toml");
    config << "controller_token = \"secret\"\n"
              "[[entities]]\nid = \"a\"\n[[entities]]\nid = \"b\"\n";
  }
  DaemonProcess d(
      {"--listen", "127.0.0.1:0", "--config", (dir / "twins.toml").string(), "--for", "8s"});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  EXPECT_EQ(d.Token(), "secret");
  client::Client viewer(Options(port, protocol::Encoding::kRaw));
  std::string error;
  ASSERT_TRUE(viewer.Connect(&error)) << error;
  const uint32_t a = viewer.FindEntityByName("a")->id;
  const uint32_t b = viewer.FindEntityByName("b")->id;
  std::map<uint32_t, std::map<uint32_t, std::vector<glm::mat4>>> frames;  // entity -> tick
  uint32_t newest = 0;
  viewer.on_frame = [&](const client::FrameInfo& info) {
    const client::JitterBuffer::Frame* f =
        viewer.FindEntity(info.entity_id)->frames.Find(info.tick);
    if (f != nullptr) frames[info.entity_id][info.tick] = f->palette;
    newest = std::max(newest, info.tick);
  };
  PollFor({&viewer}, 300);

  // Viewers and wrong tokens cannot control.
  protocol::ParamValue speed;
  speed.type = protocol::ParamType::kFloat;
  speed.f[0] = 4.0f;
  EXPECT_FALSE(viewer.SetParameter(a, "speed", speed, &error));
  EXPECT_NE(error.find("not_authorized"), std::string::npos) << error;
  client::ClientOptions bad = Options(port, protocol::Encoding::kRaw);
  bad.role = protocol::Role::kController;
  bad.token = "wrong";
  bad.subscribe = false;
  client::Client intruder(bad);
  EXPECT_FALSE(intruder.Connect(&error));
  EXPECT_NE(error.find("not_authorized"), std::string::npos) << error;

  client::ClientOptions good = bad;
  good.token = "secret";
  client::Client controller(good);
  ASSERT_TRUE(controller.Connect(&error)) << error;
  PollFor({&viewer}, 200);
  const uint32_t before = newest;
  ASSERT_TRUE(controller.SetParameter(a, "speed", speed, &error)) << error;
  PollFor({&viewer}, 500);
  const uint32_t after_set = static_cast<uint32_t>(controller.ServerTickNow());

  // Identical twins until the set; `a` diverges within a couple of ticks after it.
  int64_t first_diff = -1;
  for (const auto& [tick, pa] : frames[a]) {
    const auto it = frames[b].find(tick);
    if (it == frames[b].end()) continue;
    if (pa != it->second) {
      first_diff = tick;
      break;
    }
  }
  ASSERT_GE(first_diff, 0) << "the set never changed the pose";
  EXPECT_GT(first_diff, static_cast<int64_t>(before));
  EXPECT_LE(first_diff, static_cast<int64_t>(after_set));
  // Unknown names and bad values are refused with their reason.
  EXPECT_FALSE(controller.SetParameter(a, "sped", speed, &error));
  EXPECT_NE(error.find("unknown_parameter"), std::string::npos) << error;
  protocol::ParamValue flag;
  flag.type = protocol::ParamType::kBool;
  EXPECT_FALSE(controller.SetParameter(a, "speed", flag, &error));
  EXPECT_NE(error.find("bad_value"), std::string::npos) << error;
  EXPECT_TRUE(controller.FireTrigger(b, "wave", &error)) << error;
  EXPECT_FALSE(controller.FireTrigger(b, "speed", &error));
}

TEST(DaemonIntegration, HostilePeersAreDroppedOthersKeepStreaming) {
  const auto dir = TempDir("hostile");
  {
    std::ofstream config(dir / "limits.toml");
    config << "[limits]\nhandshake_timeout = \"1s\"\nmax_message_bytes = 4096\n";
  }
  DaemonProcess d({"--listen", "127.0.0.1:0", "--metrics", "127.0.0.1:0", "--config",
                   (dir / "limits.toml").string(), "--for", "10s"});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  const std::string metrics_at = d.WaitFor("metrics on http://127.0.0.1:");
  ASSERT_FALSE(metrics_at.empty());
  const uint16_t metrics_port = static_cast<uint16_t>(std::stoi(metrics_at));

  client::Client good(Options(port, protocol::Encoding::kCompact));
  std::string error;
  ASSERT_TRUE(good.Connect(&error)) << error;
  std::vector<uint32_t> ticks;
  good.on_frame = [&](const client::FrameInfo& info) { ticks.push_back(info.tick); };

  std::vector<uint8_t> hello = protocol::EncodeMessage(protocol::Hello{});
  // 1. Garbage.
  const int garbage = RawConnect(port);
  SendAll(garbage, std::vector<uint8_t>(64, 0xAB));
  // 2. Huge length prefix.
  const int huge = RawConnect(port);
  SendAll(huge, {0xF0, 0xFF, 0xFF, 0xFF, 1});
  // 3. Oversized but well-formed frame header (above max_message_bytes).
  const int oversized = RawConnect(port);
  SendAll(oversized, {0x00, 0x20, 0x00, 0x00, 5});
  // 4. Truncated hello, then silence: handshake timeout.
  const int truncated = RawConnect(port);
  SendAll(truncated, std::vector<uint8_t>(hello.begin(), hello.begin() + 6));
  // 5. Out of order: subscribe before hello.
  const int early = RawConnect(port);
  SendAll(early, protocol::EncodeMessage(protocol::Subscribe{}));
  // 6. Never speaks.
  const int silent = RawConnect(port);
  // 7. Speaks, subscribes raw, never reads.
  const int deaf = RawConnect(port);
  int small = 4096;
  ::setsockopt(deaf, SOL_SOCKET, SO_RCVBUF, &small, sizeof(small));
  SendAll(deaf, hello);
  protocol::Subscribe sub;
  sub.encoding = 0;
  SendAll(deaf, protocol::EncodeMessage(sub));
  // 8. Malformed payload of a known type after a valid hello.
  const int malformed = RawConnect(port);
  SendAll(malformed, hello);
  SendAll(malformed, {2, 0, 0, 0, static_cast<uint8_t>(protocol::MessageType::kPing), 7});

  PollFor({&good}, 2000);
  for (int fd : {garbage, huge, oversized, truncated, early, silent, malformed}) {
    EXPECT_TRUE(ClosedByPeer(fd, 1500)) << "fd " << fd << "\n" << d.Log();
  }
  // One clean second with the deaf peer still attached: the good client misses no tick the
  // daemon ran (ticks skipped by overruns on a loaded machine are not the hostile peers' doing,
  // so they are read from the daemon's own counter rather than assumed to be zero).
  const double skipped_before =
      MetricValue(HttpGet(metrics_port, "/metrics"), "posecast_ticks_skipped_total");
  ticks.clear();
  PollFor({&good}, 1000);
  const std::string text = HttpGet(metrics_port, "/metrics");
  const double skipped = MetricValue(text, "posecast_ticks_skipped_total") - skipped_before;
  ASSERT_GE(skipped_before, 0.0);
  ASSERT_FALSE(ticks.empty());
  std::sort(ticks.begin(), ticks.end());
  const int64_t span = static_cast<int64_t>(ticks.back()) - ticks.front() + 1;
  EXPECT_GE(ticks.size(), 20u);
  EXPECT_LE(span - static_cast<int64_t>(ticks.size()), static_cast<int64_t>(skipped) + 1);
  EXPECT_TRUE(good.connected());

  EXPECT_NE(text.find("HTTP/1.0 200 OK"), std::string::npos);
  EXPECT_NE(text.find("posecast_ticks_total "), std::string::npos);
  // The good client's frames went out: tick start to socket is measured in the daemon.
  EXPECT_GT(MetricValue(text, "posecast_tick_to_wire_seconds_count"), 20.0) << text;
  const double wire_p99 = MetricValue(text, "posecast_tick_to_wire_seconds{quantile=\"0.99\"}");
  EXPECT_GT(wire_p99, 0.0);
  // About 0.5 ms on a quiet machine (README); the bound allows for a loaded, shared one (and
  // more under the sanitizers) while still failing a frame that waits ticks for its socket.
  constexpr double kLoadedMachineTickToWireSeconds = testing::GenerousMs(250) / 1000.0;
  EXPECT_LT(wire_p99, kLoadedMachineTickToWireSeconds) << text;
  for (const char* reason :
       {"malformed_message", "oversized_message", "out_of_order", "handshake_timeout"}) {
    EXPECT_NE(text.find(std::string("posecast_disconnects_total{reason=\"") + reason + "\"}"),
              std::string::npos)
        << reason << "\n"
        << text;
  }
  EXPECT_NE(HttpGet(metrics_port, "/other").find("404"), std::string::npos);
  for (int fd : {garbage, huge, oversized, truncated, early, silent, deaf, malformed}) ::close(fd);
}

TEST(DaemonIntegration, RestartWithStateDirRestoresEntitiesAndClientsReconnect) {
  const auto dir = TempDir("restart");
  const std::string state = (dir / "state").string();
  auto first = std::make_unique<DaemonProcess>(
      std::vector<std::string>{"--listen", "127.0.0.1:0", "--state-dir", state});
  const uint16_t port = first->Port();
  ASSERT_NE(port, 0) << first->Log();
  const std::string token = first->Token();

  client::ClientOptions viewer_options = Options(port, protocol::Encoding::kCompact);
  viewer_options.reconnect = true;
  client::Client viewer(viewer_options);
  std::string error;
  ASSERT_TRUE(viewer.Connect(&error)) << error;
  const uint32_t demo_id = viewer.FindEntityByName("demo")->id;

  client::ClientOptions control = Options(port, protocol::Encoding::kRaw);
  control.role = protocol::Role::kController;
  control.token = token;
  control.subscribe = false;
  {
    client::Client controller(control);
    ASSERT_TRUE(controller.Connect(&error)) << error;
    protocol::ParamValue speed;
    speed.f[0] = 5.5f;
    ASSERT_TRUE(controller.SetParameter(demo_id, "speed", speed, &error)) << error;
  }
  PollFor({&viewer}, 300);
  first->Signal(SIGTERM);
  EXPECT_EQ(first->Wait(), 0);
  EXPECT_TRUE(first->HasLine("state_written")) << first->Log();
  first.reset();
  PollFor({&viewer}, 200);
  EXPECT_FALSE(viewer.connected());

  DaemonProcess second({"--listen", "127.0.0.1:" + std::to_string(port), "--state-dir", state});
  ASSERT_EQ(second.Port(), port) << second.Log();
  EXPECT_EQ(second.WaitFor("entity_restored id=" + std::to_string(demo_id) + " name="),
            "demo graph=default graph_state=restored")
      << second.Log();
  uint64_t frames_after = 0;
  viewer.on_frame = [&](const client::FrameInfo&) { ++frames_after; };
  PollUntil({&viewer}, 8000, [&] { return frames_after > 20; });
  EXPECT_TRUE(viewer.connected()) << viewer.last_error();
  EXPECT_GE(viewer.reconnects(), 1);
  EXPECT_GT(frames_after, 20u);
  ASSERT_NE(viewer.FindEntityByName("demo"), nullptr);
  EXPECT_EQ(viewer.FindEntityByName("demo")->id, demo_id);
  second.Signal(SIGTERM);
  EXPECT_EQ(second.Wait(), 0);
  // The controller's value (and the end of the wander it caused) survived both restarts.
  std::ifstream in(dir / "state" / "state.json");
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find("\"speed\": 5.5"), std::string::npos) << text.str();
  EXPECT_NE(text.str().find("\"wander\": false"), std::string::npos) << text.str();
}

TEST(DaemonIntegration, ForPrintsTickStatisticsAndExitsZero) {
  DaemonProcess d({"--listen", "127.0.0.1:0", "--for", "500ms"});
  EXPECT_EQ(d.Wait(), 0);
  EXPECT_TRUE(d.HasLine("tick statistics: ticks=")) << d.Log();
  EXPECT_TRUE(d.HasLine("controller token: "));
}

}  // namespace
}  // namespace posecast

namespace posecast {
namespace {

TEST(DaemonIntegration, EntityCreateDestroyOverridesIkTargetsAndEvents) {
  const auto dir = TempDir("entities");
  {
    std::ofstream config(dir / "world.toml");
    config << "controller_token = \"secret\"\n[limits]\nmax_entities = 5\n"
              "[[entities]]\nid = \"a\"\n[[entities]]\nid = \"b\"\n"
              "[[entities]]\nid = \"walker\"\nparams = { speed = 2.0 }\n";
  }
  DaemonProcess d(
      {"--listen", "127.0.0.1:0", "--config", (dir / "world.toml").string(), "--for", "20s"});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  RawPeer controller(port, protocol::Role::kController, "secret");
  RawPeer viewer(port, protocol::Role::kViewer, "");
  ASSERT_TRUE(controller.ok());
  ASSERT_TRUE(viewer.ok());
  std::string error;
  protocol::Subscribe sub;
  sub.encoding = 0;  // raw
  ASSERT_EQ(viewer.Request(sub, &error), protocol::MessageType::kOk) << error;
  viewer.Pump(300);

  // Create: validated, then streamed to the every-entity subscription.
  protocol::EntityCreate create;
  create.name = "extra";
  create.rig = "default";
  create.graph = "default";
  create.placement.translation[0] = 2.0f;
  uint32_t extra = 0;
  ASSERT_EQ(controller.Request(create, &error, &extra), protocol::MessageType::kEntityCreated)
      << error;
  EXPECT_NE(extra, 0u);
  EXPECT_EQ(controller.Request(create, &error), protocol::MessageType::kError);
  EXPECT_NE(error.find("duplicate_name"), std::string::npos) << error;
  protocol::EntityCreate bad = create;
  bad.name = "other";
  bad.graph = "nope";
  EXPECT_EQ(controller.Request(bad, &error), protocol::MessageType::kError);
  EXPECT_NE(error.find("unknown_graph"), std::string::npos) << error;
  bad.graph = "default";
  bad.rig = "nope";
  EXPECT_EQ(controller.Request(bad, &error), protocol::MessageType::kError);
  EXPECT_NE(error.find("unknown_rig"), std::string::npos) << error;
  bad.rig = "default";
  uint32_t fifth = 0;
  ASSERT_EQ(controller.Request(bad, &error, &fifth), protocol::MessageType::kEntityCreated)
      << error;
  bad.name = "sixth";
  EXPECT_EQ(controller.Request(bad, &error), protocol::MessageType::kError);
  EXPECT_NE(error.find("limit_exceeded"), std::string::npos) << error;
  protocol::EntityListRequest list;
  ASSERT_EQ(controller.Request(list, &error), protocol::MessageType::kEntityList);
  {
    protocol::EntityList l;
    protocol::MessageView view{protocol::MessageType::kEntityList, controller.last_answer_};
    ASSERT_EQ(protocol::DecodeMessage(view, l), protocol::WireError::kNone);
    EXPECT_EQ(l.entities.size(), 5u);
  }
  viewer.Pump(500);
  EXPECT_TRUE(viewer.FramesHold(0, extra))
      << "the every-entity subscription never got the new entity";

  // Viewers are refused every control message; the session stays usable.
  EXPECT_EQ(viewer.Request(create, &error), protocol::MessageType::kError);
  EXPECT_NE(error.find("not_authorized"), std::string::npos) << error;
  protocol::EntityDestroy destroy;
  destroy.entity_id = extra;
  EXPECT_EQ(viewer.Request(destroy, &error), protocol::MessageType::kError);
  EXPECT_NE(error.find("not_authorized"), std::string::npos) << error;
  protocol::SetJointOverride over;
  over.entity_id = 1;
  over.joint = "head";
  const float s = std::sqrt(0.5f);
  over.rotation[1] = s;
  over.rotation[3] = s;
  EXPECT_EQ(viewer.Request(over, &error), protocol::MessageType::kError);
  EXPECT_NE(error.find("not_authorized"), std::string::npos) << error;
  protocol::SetIkTarget ik;
  ik.entity_id = 1;
  ik.chain = "look";
  EXPECT_EQ(viewer.Request(ik, &error), protocol::MessageType::kError);
  EXPECT_NE(error.find("not_authorized"), std::string::npos) << error;

  // Destroy: answered Ok, gone from frames and lists; a second destroy is refused.
  ASSERT_EQ(controller.Request(destroy, &error), protocol::MessageType::kOk) << error;
  viewer.Pump(200);
  const uint32_t after_destroy =
      viewer.frame_entities.empty() ? 0 : viewer.frame_entities.rbegin()->first + 1;
  viewer.Pump(400);
  EXPECT_FALSE(viewer.FramesHold(after_destroy, extra));
  EXPECT_TRUE(viewer.FramesHold(after_destroy, fifth));
  EXPECT_EQ(controller.Request(destroy, &error), protocol::MessageType::kError);
  EXPECT_NE(error.find("unknown_entity"), std::string::npos) << error;

  // Twins a and b pose identically until a's head is overridden, then differ.
  const uint32_t a = 1, b = 2;
  ASSERT_FALSE(viewer.frame_entities.empty());
  uint32_t tick = viewer.frame_entities.rbegin()->first;
  EXPECT_EQ(controller.Pose(a, tick), controller.Pose(b, tick));
  over.joint = "no_such_joint";
  EXPECT_EQ(controller.Request(over, &error), protocol::MessageType::kError);
  EXPECT_NE(error.find("unknown_joint"), std::string::npos) << error;
  over.joint = "head";
  ASSERT_EQ(controller.Request(over, &error), protocol::MessageType::kOk) << error;
  viewer.Pump(300);
  tick = viewer.frame_entities.rbegin()->first;
  const auto pa = controller.Pose(a, tick), pb = controller.Pose(b, tick);
  ASSERT_FALSE(pa.empty());
  EXPECT_NE(pa, pb);
  // Clearing the override: a follows b again.
  over.enabled = false;
  ASSERT_EQ(controller.Request(over, &error), protocol::MessageType::kOk) << error;
  viewer.Pump(300);
  tick = viewer.frame_entities.rbegin()->first;
  EXPECT_EQ(controller.Pose(a, tick), controller.Pose(b, tick));

  // IK: the look target (world space) turns b's head away from a's; unknown chains are refused.
  ik.chain = "nope";
  ik.entity_id = b;
  EXPECT_EQ(controller.Request(ik, &error), protocol::MessageType::kError);
  EXPECT_NE(error.find("unknown_joint"), std::string::npos) << error;
  ik.chain = "look";
  ik.target[0] = 1.5f;
  ik.target[1] = 1.6f;
  ik.target[2] = 0.3f;
  ASSERT_EQ(controller.Request(ik, &error), protocol::MessageType::kOk) << error;
  viewer.Pump(300);
  tick = viewer.frame_entities.rbegin()->first;
  EXPECT_NE(controller.Pose(a, tick), controller.Pose(b, tick));

  // Events: the walker's footsteps reach the subscribed viewer as Events messages.
  viewer.Pump(1500);
  int footsteps = 0;
  for (const protocol::Event& e : viewer.events) {
    if (e.entity_id == 3 && e.kind == protocol::EventKind::kMarker &&
        e.name.rfind("footstep_", 0) == 0)
      ++footsteps;
  }
  EXPECT_GE(footsteps, 2) << viewer.events.size() << " events";
  d.Signal(SIGTERM);
  EXPECT_EQ(d.Wait(), 0);
}

TEST(DaemonIntegration, CreatedEntitiesAndGraphStateSurviveARestart) {
  const auto dir = TempDir("restart_graph");
  const std::string state = (dir / "state").string();
  uint32_t extra = 0;
  {
    DaemonProcess first({"--listen", "127.0.0.1:0", "--state-dir", state});
    const uint16_t port = first.Port();
    ASSERT_NE(port, 0) << first.Log();
    RawPeer controller(port, protocol::Role::kController, first.Token());
    ASSERT_TRUE(controller.ok());
    protocol::EntityCreate create;
    create.name = "extra";
    create.graph = "default";  // rig left empty: the graph's
    create.placement.translation[2] = -3.0f;
    std::string error;
    ASSERT_EQ(controller.Request(create, &error, &extra), protocol::MessageType::kEntityCreated)
        << error;
    controller.Pump(300);
    first.Signal(SIGTERM);
    EXPECT_EQ(first.Wait(), 0);
  }
  std::string text;
  {
    std::ifstream in(dir / "state" / "state.json");
    std::stringstream buffer;
    buffer << in.rdbuf();
    text = buffer.str();
  }
  EXPECT_NE(text.find("\"name\": \"extra\""), std::string::npos) << text;
  EXPECT_NE(text.find("\"graph_state\": \"50434753"), std::string::npos) << text;  // "PCGS"
  {
    DaemonProcess second({"--listen", "127.0.0.1:0", "--state-dir", state, "--for", "2s"});
    EXPECT_EQ(second.WaitFor("entity_restored id=" + std::to_string(extra) + " name="),
              "extra graph=default graph_state=restored")
        << second.Log();
    EXPECT_EQ(second.Wait(), 0);
  }
  // A damaged graph state is logged and the entity starts fresh (the daemon still serves it).
  {
    std::ifstream in(dir / "state" / "state.json");
    std::stringstream buffer;
    buffer << in.rdbuf();
    text = buffer.str();
  }
  const size_t at = text.find("\"graph_state\": \"50434753");
  ASSERT_NE(at, std::string::npos);
  text.replace(at + 16, 8, "deadbeef");  // the magic
  {
    std::ofstream out(dir / "state" / "state.json", std::ios::trunc);
    out << text;
  }
  DaemonProcess third({"--listen", "127.0.0.1:0", "--state-dir", state, "--for", "2s"});
  EXPECT_NE(third.WaitFor("graph_state_refused id="), "") << third.Log();
  EXPECT_EQ(third.Wait(), 0);
  EXPECT_TRUE(third.HasLine("graph_state=fresh")) << third.Log();
}

TEST(DaemonIntegration, EntityListsPageSubscribesRefuseUnknownIdsAndClosingIsNotAnError) {
  // More entities than one EntityList holds (4096): the list comes in pages, in id order.
  const auto dir = TempDir("paging");
  const auto config = dir / "many.toml";
  {
    std::ofstream out(config);
    out << "[limits]\nmax_entities = 5000\nhistory_ticks = 2\n";
    for (int i = 0; i < 4200; ++i) out << "[[entities]]\nid = \"e" << i << "\"\n";
  }
  DaemonProcess d({"--listen", "127.0.0.1:0", "--config", config.string(), "--for", "60s"});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  ASSERT_NE(d.WaitFor("info config", 60000), "") << d.Log();  // every entity created
  RawPeer peer(port, protocol::Role::kViewer, "");
  ASSERT_TRUE(peer.ok()) << d.Log();
  std::string error;
  std::vector<uint32_t> ids;
  bool complete = false;
  int pages = 0;
  while (!complete && pages < 10) {
    protocol::EntityListRequest list;
    list.after_id = ids.empty() ? 0 : ids.back();
    ASSERT_EQ(peer.Request(list, &error), protocol::MessageType::kEntityList) << error;
    protocol::EntityList l;
    protocol::MessageView view{protocol::MessageType::kEntityList, peer.last_answer_};
    ASSERT_EQ(protocol::DecodeMessage(view, l), protocol::WireError::kNone);
    for (const auto& e : l.entities) ids.push_back(e.entity_id);
    complete = l.complete;
    ++pages;
  }
  EXPECT_EQ(pages, 2);
  EXPECT_EQ(ids.size(), 4200u);
  EXPECT_TRUE(std::is_sorted(ids.begin(), ids.end()));
  EXPECT_EQ(std::adjacent_find(ids.begin(), ids.end()), ids.end());
  // The client library pages too.
  client::ClientOptions o = Options(port, protocol::Encoding::kCompact);
  o.subscribe = false;
  client::Client c(o);
  ASSERT_TRUE(c.Connect(&error)) << error;
  EXPECT_EQ(c.entities().size(), 4200u);

  // A Subscribe naming an id that is no entity is refused whole: nothing streams.
  protocol::Subscribe sub;
  sub.entity_ids = {ids.front(), 999999};
  ASSERT_EQ(peer.Request(sub, &error), protocol::MessageType::kError);
  EXPECT_NE(error.find("unknown_entity"), std::string::npos) << error;
  peer.Pump(300);
  EXPECT_TRUE(peer.frame_entities.empty());
  sub.entity_ids = {ids.front()};
  ASSERT_EQ(peer.Request(sub, &error), protocol::MessageType::kOk) << error;
  protocol::Unsubscribe unsub;
  unsub.entity_ids = {999999};  // not streamed: nothing to remove, still Ok
  EXPECT_EQ(peer.Request(unsub, &error), protocol::MessageType::kOk) << error;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  while (!peer.FramesHold(0, ids.front()) && std::chrono::steady_clock::now() < until) {
    peer.Pump(100);
  }
  EXPECT_TRUE(peer.FramesHold(0, ids.front()));

  // A client that hangs up normally is logged as such, not as a read error.
  c.Disconnect();
  EXPECT_EQ(d.WaitFor("reason=peer"), "_closed") << d.Log();
  EXPECT_FALSE(d.HasLine("reason=read_error")) << d.Log();
  std::filesystem::remove_all(dir);
}

TEST(DaemonIntegration, MetricsCountBytesPerTransportAndTimeEachStage) {
  DaemonProcess d({"--listen", "127.0.0.1:0", "--metrics", "127.0.0.1:0", "--for", "20s"});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  const std::string metrics_at = d.WaitFor("metrics on http://127.0.0.1:");
  ASSERT_FALSE(metrics_at.empty()) << d.Log();
  const uint16_t metrics_port = static_cast<uint16_t>(std::stoi(metrics_at));
  client::ClientOptions o = Options(port, protocol::Encoding::kCompact);
  o.transport = protocol::Transport::kUdp;
  client::Client c(o);
  std::string error;
  ASSERT_TRUE(c.Connect(&error)) << error;
  PollUntil({&c}, 10000, [&] { return c.frames_decoded() > 30; });
  const std::string text = HttpGet(metrics_port, "/metrics");
  for (const char* line : {"posecast_frame_bytes_total{transport=\"udp\"} ",
                           "posecast_tick_stage_seconds{stage=\"evaluate\",quantile=\"0.5\"} ",
                           "posecast_tick_stage_seconds{stage=\"quantise\",quantile=\"0.5\"} ",
                           "posecast_tick_stage_seconds{stage=\"encode\",quantile=\"0.99\"} "}) {
    EXPECT_NE(text.find(line), std::string::npos) << line << "\n" << text;
  }
  const size_t at = text.find("posecast_frame_bytes_total{transport=\"udp\"} ");
  ASSERT_NE(at, std::string::npos);
  EXPECT_GT(std::stod(text.substr(at + 44)), 0.0);
  EXPECT_GT(MetricValue(text, "posecast_poses_quantised_total"), 30.0);
  EXPECT_GE(MetricValue(text, "posecast_decode_errors_total"), 0.0);
  EXPECT_GE(MetricValue(text, "posecast_frames_dropped_total"), 0.0);
}

// `posecast pose`: one JSON object with the tick, the model matrix and the joints' world
// matrices (4x4 column-major) as the daemon's pose query answers them; a tick outside the window
// and an unknown entity or joint exit 1 with the reason.
TEST(DaemonIntegration, PoseCommandPrintsTheDaemonsAnswerAsJson) {
  DaemonProcess d({"--listen", "127.0.0.1:0", "--for", "20s"});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  const std::string address = "127.0.0.1:" + std::to_string(port);
  client::Client c(Options(port, protocol::Encoding::kRaw));
  std::string error;
  ASSERT_TRUE(c.Connect(&error)) << error;
  const client::EntityState& e = *c.entities()[0];
  const std::vector<std::string>& names = e.rig_state->joint_names;
  // Past the history window of 120 ticks, so tick 1 is gone.
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));

  const testing::ProgramResult newest =
      testing::RunProgram(testing::PosecastBinary(), {"pose", address, "demo"});
  ASSERT_EQ(newest.status, 0) << newest.err;
  const nlohmann::json j = nlohmann::json::parse(newest.out);
  EXPECT_EQ(j["entity"], "demo");
  const uint32_t tick = j["tick"].get<uint32_t>();
  EXPECT_GT(tick, 120u);
  ASSERT_EQ(j["model"].size(), 16u);
  ASSERT_EQ(j["joints"].size(), names.size());

  protocol::PoseAnswer answer;
  ASSERT_TRUE(c.QueryPose(e.id, tick, &answer, &error)) << error;
  auto expect_matrix = [](const nlohmann::json& m, const std::array<float, 12>& a) {
    ASSERT_EQ(m.size(), 16u);
    for (int col = 0; col < 4; ++col) {
      for (int r = 0; r < 3; ++r) EXPECT_EQ(m[col * 4 + r].get<float>(), a[col * 3 + r]);
      EXPECT_EQ(m[col * 4 + 3].get<float>(), col == 3 ? 1.0f : 0.0f);
    }
  };
  expect_matrix(j["model"], answer.model);
  for (size_t k = 0; k < names.size(); ++k) {
    EXPECT_EQ(j["joints"][k]["name"], names[k]);
    expect_matrix(j["joints"][k]["world"], answer.joint_world[k]);
  }
  // A subset at a given tick, in the order asked.
  const std::string hips = names[0], last = names.back();
  const testing::ProgramResult some = testing::RunProgram(
      testing::PosecastBinary(),
      {"pose", address, "demo", "--tick", std::to_string(tick), "--joints", last + "," + hips});
  ASSERT_EQ(some.status, 0) << some.err;
  const nlohmann::json s = nlohmann::json::parse(some.out);
  EXPECT_EQ(s["tick"].get<uint32_t>(), tick);
  ASSERT_EQ(s["joints"].size(), 2u);
  EXPECT_EQ(s["joints"][0]["name"], last);
  EXPECT_EQ(s["joints"][1]["name"], hips);
  expect_matrix(s["joints"][0]["world"], answer.joint_world.back());
  expect_matrix(s["joints"][1]["world"], answer.joint_world[0]);

  const testing::ProgramResult old =
      testing::RunProgram(testing::PosecastBinary(), {"pose", address, "demo", "--tick", "1"});
  EXPECT_EQ(old.status, 1);
  EXPECT_NE(old.err.find("history holds"), std::string::npos) << old.err;
  EXPECT_TRUE(old.out.empty()) << old.out;
  const testing::ProgramResult unknown =
      testing::RunProgram(testing::PosecastBinary(), {"pose", address, "nobody"});
  EXPECT_EQ(unknown.status, 1);
  EXPECT_NE(unknown.err.find("nobody"), std::string::npos) << unknown.err;
  const testing::ProgramResult joint = testing::RunProgram(
      testing::PosecastBinary(), {"pose", address, "demo", "--joints", "no_such_joint"});
  EXPECT_EQ(joint.status, 1);
  EXPECT_NE(joint.err.find("no_such_joint"), std::string::npos) << joint.err;
}

}  // namespace
}  // namespace posecast
