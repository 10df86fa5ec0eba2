// SIGHUP reloads of the real posecastd (127.0.0.1, ephemeral ports), watched by a connected
// viewer: an added entity appears in its frames, a removed one disappears, an entity whose graph
// changed (another graph, or its graph file edited) runs the new graph under the same id, live
// entities keep their ids and their graph state, a broken config is refused with its error
// logged while the old one keeps running, and controller bindings are re-read. The planning
// rules themselves are tested without a process in reload_plan_test.cc.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "anim/graph/default_graph.h"
#include "client/lib/client.h"
#include "server/input/device_source.h"
#include "server/input/replay_track.h"
#include "support/process.h"
#include "support/raw_peer.h"

namespace posecast {
namespace {

namespace fs = std::filesystem;
using testing::DaemonProcess;
using testing::RawPeer;

fs::path TempDir(const std::string& name) {
  return posecast::testing::FreshTempDir("reload_" + name);
}

void Write(const fs::path& path, const std::string& text) {
  // Write-then-rename, as an operator's editor does: the daemon never reads half a file.
  const fs::path tmp = path.string() + ".tmp";
  std::ofstream(tmp) << text;
  fs::rename(tmp, path);
}

// The default graph with its idle -> locomotion threshold raised out of reach: an entity at
// speed 2 stays idle on it.
std::string IdleGraph() {
  std::string text(graph::DefaultGraphToml());
  const std::string from = "when = \"speed > 0.1\"";
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "the default graph changed: update this test";
  if (at != std::string::npos) text.replace(at, from.size(), "when = \"speed > 100\"");
  return text;
}

std::string Entity(const std::string& id, const std::string& graph = "default") {
  return "[[entities]]\nid = \"" + id + "\"\ngraph = \"" + graph + "\"\nparams = { speed = 2.0 }\n";
}

constexpr const char* kHead =
    "controller_token = \"secret\"\n[graphs.g2]\npath = \"g2.toml\"\nrig = \"default\"\n";

std::map<std::string, uint32_t> Ids(RawPeer& peer) {
  std::map<std::string, uint32_t> ids;
  for (const protocol::EntityEntry& e : peer.List()) ids[e.name] = e.entity_id;
  return ids;
}

// State machine transitions (enter / exit) the viewer saw for an entity from `tick` on.
int Transitions(const RawPeer& peer, uint32_t entity, uint32_t tick = 0) {
  int n = 0;
  for (const protocol::Event& e : peer.events) {
    n += e.entity_id == entity && e.tick >= tick &&
         (e.kind == protocol::EventKind::kStateEnter || e.kind == protocol::EventKind::kStateExit);
  }
  return n;
}

TEST(DaemonReload, SighupAddsRemovesAndReplacesEntitiesWhileLiveOnesKeepIdsAndState) {
  const fs::path dir = TempDir("entities");
  Write(dir / "g2.toml", IdleGraph());
  const fs::path config = dir / "world.toml";
  Write(config, kHead + Entity("keep") + Entity("twin") + Entity("swap") + Entity("gone"));
  DaemonProcess d({"--listen", "127.0.0.1:0", "--config", config.string()});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  RawPeer viewer(port, protocol::Role::kViewer, "");
  RawPeer controller(port, protocol::Role::kController, "secret");
  ASSERT_TRUE(viewer.ok() && controller.ok()) << d.Log();
  std::string error;
  protocol::Subscribe subscribe;
  subscribe.encoding = 0;  // raw, every entity
  ASSERT_EQ(viewer.Request(subscribe, &error), protocol::MessageType::kOk) << error;
  viewer.Pump(500);
  const std::map<std::string, uint32_t> before = Ids(controller);
  ASSERT_EQ(before.size(), 4u);
  const uint32_t keep = before.at("keep"), twin = before.at("twin"), swap = before.at("swap");
  const uint32_t gone = before.at("gone");
  // Identical twins so far: same graph, same parameters, created on the same tick.
  const uint32_t t0 = viewer.newest_tick();
  ASSERT_GT(t0, 0u);
  EXPECT_EQ(controller.Pose(keep, t0), controller.Pose(swap, t0));
  EXPECT_EQ(controller.Pose(keep, t0), controller.Pose(twin, t0));

  // Reload 1: `gone` leaves, `added` arrives, `swap` moves to g2.
  Write(config, kHead + Entity("keep") + Entity("twin") + Entity("swap", "g2") + Entity("added"));
  d.Signal(SIGHUP);
  ASSERT_TRUE(d.WaitForCount("reload status=ok", 1)) << d.Log();
  EXPECT_TRUE(d.HasLine("entity_removed id=" + std::to_string(gone) + " name=gone")) << d.Log();
  EXPECT_TRUE(d.HasLine("entity_replaced id=" + std::to_string(swap) + " name=swap graph=g2"))
      << d.Log();
  const uint32_t reload1 = viewer.newest_tick();
  viewer.Pump(800);
  const std::map<std::string, uint32_t> after = Ids(controller);
  ASSERT_EQ(after.size(), 4u);
  EXPECT_EQ(after.at("keep"), keep);
  EXPECT_EQ(after.at("twin"), twin);
  EXPECT_EQ(after.at("swap"), swap) << "a replaced entity keeps its id";
  ASSERT_EQ(after.count("gone"), 0u);
  const uint32_t added = after.at("added");
  EXPECT_TRUE(viewer.FramesHold(reload1, added)) << "the connected viewer never got the new entity";
  const uint32_t settled = viewer.newest_tick() - 10;
  EXPECT_FALSE(viewer.FramesHold(settled, gone)) << "the removed entity is still streamed";
  // A fresh entity at speed 2 walks off from idle (state events), the kept ones continue where
  // they were (no transition); swap is fresh on g2 and stays idle, unlike its twin.
  EXPECT_GT(Transitions(viewer, added), 0) << viewer.events.size() << " events";
  // (From the reload on: the viewer may have seen the first ticks' walk-off.)
  EXPECT_EQ(Transitions(viewer, keep, reload1), 0) << "a kept entity's state machine restarted";
  EXPECT_EQ(Transitions(viewer, twin, reload1), 0);
  const uint32_t t1 = viewer.newest_tick() - 2;
  EXPECT_EQ(controller.Pose(keep, t1), controller.Pose(twin, t1));
  EXPECT_NE(controller.Pose(keep, t1), controller.Pose(swap, t1)) << "g2 did not take effect";

  // Reload 2: only g2.toml is edited (back to the default's threshold): swap is recreated on the
  // new definition and walks; nothing else changes.
  Write(dir / "g2.toml", std::string(graph::DefaultGraphToml()));
  const uint32_t reload2 = viewer.newest_tick();
  d.Signal(SIGHUP);
  ASSERT_TRUE(d.WaitForCount("reload status=ok", 2)) << d.Log();
  EXPECT_TRUE(d.HasLine("removed=0 replaced=1 created=0")) << d.Log();
  viewer.Pump(800);
  EXPECT_GT(Transitions(viewer, swap, reload2), 0) << "the edited graph did not take effect";
  EXPECT_EQ(Transitions(viewer, keep, reload1), 0);
  EXPECT_EQ(Ids(controller), after);

  // Broken configs are refused with their problem; the running config keeps streaming.
  Write(config, "bad = [\n");
  d.Signal(SIGHUP);
  ASSERT_TRUE(d.WaitFor("reload_refused problem=\"world.toml: line 1") != "") << d.Log();
  Write(dir / "broken.toml",
        "format = \"posecast-graph/1\"\nrig = \"default\"\n[clips.x]\nsource = \"nope\"\n");
  Write(config, std::string(kHead) +
                    "[graphs.broken]\npath = \"broken.toml\"\nrig = \"default\"\n" +
                    Entity("keep") + Entity("other", "broken"));
  d.Signal(SIGHUP);
  ASSERT_TRUE(d.WaitForCount("reload status=refused", 1)) << d.Log();
  EXPECT_TRUE(d.HasLine("unknown clip 'nope'")) << d.Log();
  const uint32_t refused = viewer.newest_tick();
  viewer.Pump(500);
  EXPECT_EQ(Ids(controller), after) << "a refused reload changed the entities";
  EXPECT_GT(viewer.newest_tick(), refused + 10) << "the stream stopped after a refused reload";
  EXPECT_TRUE(viewer.FramesHold(refused, twin));
  EXPECT_EQ(Transitions(viewer, keep, reload1), 0);
  EXPECT_EQ(d.Stop(), 0) << d.Log();
}

TEST(DaemonReload, EntitiesCreatedByControllersSurviveAReload) {
  const fs::path dir = TempDir("runtime");
  const fs::path config = dir / "world.toml";
  Write(config, "controller_token = \"secret\"\n" + Entity("a"));
  DaemonProcess d({"--listen", "127.0.0.1:0", "--config", config.string()});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  RawPeer controller(port, protocol::Role::kController, "secret");
  ASSERT_TRUE(controller.ok());
  protocol::EntityCreate create;
  create.name = "mine";
  create.graph = "default";
  std::string error;
  uint32_t mine = 0;
  ASSERT_EQ(controller.Request(create, &error, &mine), protocol::MessageType::kEntityCreated)
      << error;
  d.Signal(SIGHUP);
  ASSERT_TRUE(d.WaitForCount("reload status=ok", 1)) << d.Log();
  const std::map<std::string, uint32_t> ids = Ids(controller);
  ASSERT_EQ(ids.count("mine"), 1u) << "a reload destroyed an entity a controller created";
  EXPECT_EQ(ids.at("mine"), mine);
  EXPECT_EQ(d.Stop(), 0);
}

// Bindings are re-read on SIGHUP: the daemon starts with button 11 bound to a `speed` of 0 when
// pressed (no effect), the reload binds it to 6 before the recording's press, and the press then
// moves the bound entity away from its unbound twin. The hub (the replayed pad) is kept.
TEST(DaemonReload, ControllerBindingsAreReReadOnSighup) {
  POSECAST_REQUIRE_SHARED("hid");
  const fs::path recording = testing::SharedDir() / "hid" / "xbox_series_bt_0b13.hidrecord";
  input::ReplayTrack track;
  std::string error;
  ASSERT_TRUE(input::LoadReplayTrack(recording.string(), "", "", track, error)) << error;
  const fs::path dir = TempDir("bindings");
  const fs::path config = dir / "live.toml";
  auto bound = [](const char* pressed) {
    return std::string(
               "[[entities]]\nid = \"demo\"\n[[entities.bindings]]\nbutton = \"button.11\"\n"
               "param = \"speed\"\npressed = ") +
           pressed + "\n[[entities]]\nid = \"twin\"\n";
  };
  Write(config, bound("0.0"));
  DaemonProcess d({"--config", config.string(), "--listen", "127.0.0.1:0", "--hid-replay",
                   recording.string(), "--for", "30s"});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  client::ClientOptions options;
  options.port = port;
  options.encoding = protocol::Encoding::kRaw;
  options.reconnect = false;
  client::Client c(options);
  ASSERT_TRUE(c.Connect(&error)) << error;
  const uint32_t demo = c.FindEntityByName("demo")->id;
  std::map<uint32_t, std::array<std::vector<glm::mat4>, 2>> frames;
  c.on_frame = [&](const client::FrameInfo& info) {
    const client::EntityState* e = c.FindEntity(info.entity_id);
    const client::JitterBuffer::Frame* f = e == nullptr ? nullptr : e->frames.Find(info.tick);
    if (f != nullptr) frames[info.tick][info.entity_id == demo ? 0 : 1] = f->palette;
  };
  const std::string started = d.WaitFor("hid_replay ");
  ASSERT_FALSE(started.empty()) << d.Log();
  // Bad bindings first: refused with the problem as at startup, the running ones stay.
  Write(config, bound("0.0") + "[[entities.bindings]]\naxis = \"lefty\"\nparam = \"sprint\"\n");
  d.Signal(SIGHUP);
  ASSERT_FALSE(
      d.WaitFor("reload_refused problem=\"live.toml: line 9: entities[1].bindings[0].param: "
                "unknown parameter 'sprint'")
          .empty())
      << d.Log();
  Write(config, bound("6.0"));
  d.Signal(SIGHUP);
  ASSERT_TRUE(d.WaitForCount("reload_bindings entities=1 controllers=1 hub=kept", 1)) << d.Log();
  const auto reloaded = std::chrono::steady_clock::now();
  const size_t t0_at = started.find("t0_ns=");
  ASSERT_NE(t0_at, std::string::npos);
  const int64_t t0 = std::stoll(started.substr(t0_at + 6));
  // The press (button 11) in the recording, on the same monotonic clock as t0_ns.
  auto decoder = input::MakeDecoder(track.device, track.descriptor, error);
  ASSERT_NE(decoder, nullptr) << error;
  input::DecodedReport report;
  decoder->Reserve(report);
  double press = -1;
  for (const input::ReplayMessage& m : track.messages) {
    if (decoder->Decode(m.bytes, report) != input::DecodeStatus::kOk) continue;
    if (std::find(report.buttons.begin(), report.buttons.end(), 11u) != report.buttons.end()) {
      press = *m.time - *track.messages.front().time;
      break;
    }
  }
  ASSERT_GT(press, 1.0);
  const int64_t due = t0 + static_cast<int64_t>(press * 1e9);
  const int64_t reloaded_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(reloaded.time_since_epoch()).count();
  ASSERT_LT(reloaded_ns, due) << "the machine was too slow: the reload came after the press";
  const auto end = std::chrono::steady_clock::now() +
                   std::chrono::milliseconds(testing::GenerousMs(5000)) +
                   std::chrono::nanoseconds(due - reloaded_ns);
  bool diverged = false;
  while (!diverged && std::chrono::steady_clock::now() < end) {
    ASSERT_TRUE(c.Poll(5)) << d.Log();
    for (const auto& [tick, pair] : frames) {
      diverged = diverged || (!pair[0].empty() && !pair[1].empty() && pair[0] != pair[1]);
    }
  }
  EXPECT_TRUE(diverged) << "the reloaded binding never moved the entity\n" << d.Log();
  EXPECT_EQ(d.Stop(), 0) << d.Log();
}

}  // namespace
}  // namespace posecast
