// The `vmc` table of an [[entities]] entry and the command line's link: syntax problems with
// their line and key, names checked once rigs are loaded, and VMC input applied by the engine's
// tick through the daemon's glue (overrides on the instance, recorded for takes).
#include <gtest/gtest.h>
#include <lo/lo.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "server/daemon/config.h"
#include "server/daemon/engine.h"
#include "server/daemon/live_input.h"
#include "server/daemon/vmc_live.h"
#include "server/vmc/vmc_link.h"
#include "support/alloc_counter.h"
#include "test_support.h"

namespace posecast::daemon {
namespace {

ConfigResult Parse(const std::string& text) { return ParseConfig(text, "cfg.toml", "."); }

std::string Problems(const ConfigResult& r) {
  std::string all;
  for (const std::string& p : r.problems) all += p + "\n";
  return all;
}

TEST(VmcConfig, InlineAndTableFormsWithEveryOption) {
  const ConfigResult r = Parse(R"(
[[entities]]
id = "performer"
vmc = { out = "127.0.0.1:39539" }

[[entities]]
id = "puppet"
[entities.vmc]
in = "39540"
sources = ["192.168.1.20", "::1"]
weight = 0.75
mask = ["LeftShoulder/*", "Neck"]
hold = "1s"
fade = "250ms"
[entities.vmc.bones]
Hips = "pelvis"
Head = "head"
[entities.vmc.blendshapes]
A = "breathe"
)");
  ASSERT_TRUE(r.config) << Problems(r);
  const VmcEntityConfig& out = r.config->entities[0].vmc;
  ASSERT_TRUE(out.out);
  EXPECT_EQ(out.out->ToString(), "127.0.0.1:39539");
  EXPECT_FALSE(out.in);
  const VmcEntityConfig& in = r.config->entities[1].vmc;
  ASSERT_TRUE(in.in);
  EXPECT_EQ(in.in->ToString(), "127.0.0.1:39540");  // a bare port binds loopback
  EXPECT_EQ(in.sources, (std::vector<std::string>{"192.168.1.20", "::1"}));
  EXPECT_EQ(in.weight, 0.75f);
  EXPECT_EQ(in.mask, (std::vector<std::string>{"LeftShoulder/*", "Neck"}));
  EXPECT_EQ(in.hold_ns, 1'000'000'000);
  EXPECT_EQ(in.fade_ns, 250'000'000);
  ASSERT_EQ(in.bones.size(), 2u);
  EXPECT_EQ(in.bones[0],
            (std::pair<std::string, std::string>{"Head", "head"}));  // toml++ sorts keys
  EXPECT_EQ(in.blendshapes.front(), (std::pair<std::string, std::string>{"A", "breathe"}));
  EXPECT_NE(in.where.find("entities[1].vmc"), std::string::npos);
}

TEST(VmcConfig, ProblemsNameTheLineAndKey) {
  const ConfigResult r = Parse(R"(
[[entities]]
id = "a"
vmc = { out = "nowhere", in = "127.0.0.1:x" }
[[entities]]
id = "b"
vmc = { out = "127.0.0.1:0" }
[[entities]]
id = "c"
vmc = { in = "39539", weight = 2, mask = ["Tail"], sources = ["host.example"], hold = "2", color = 1 }
[[entities]]
id = "d"
vmc = {}
[[entities]]
id = "e"
vmc = { in = "39539", bones = { Hipz = "pelvis" } }
)");
  ASSERT_FALSE(r.config);
  const std::string all = Problems(r);
  for (const char* expected : {
           "cfg.toml: line 4: entities[0].vmc.out: expected HOST:PORT",
           "cfg.toml: line 4: entities[0].vmc.in: expected HOST:PORT",
           "cfg.toml: line 7: entities[1].vmc.out: needs a port",
           "cfg.toml: line 10: entities[2].vmc.weight: expected a number in [0, 1]",
           "cfg.toml: line 10: entities[2].vmc.mask: 'Tail' is not a HumanBodyBones name",
           "cfg.toml: line 10: entities[2].vmc.sources: 'host.example' is not an IP address",
           "cfg.toml: line 10: entities[2].vmc.hold: expected a duration",
           "cfg.toml: line 10: entities[2].vmc.color: unknown key",
           "cfg.toml: line 13: entities[3].vmc: needs `in` or `out`",
           "cfg.toml: line 16: entities[4].vmc.bones.Hipz: not a HumanBodyBones name",
       }) {
    EXPECT_NE(all.find(expected), std::string::npos) << expected << "\nin:\n" << all;
  }
}

TEST(VmcConfig, CommandLineLinkGoesToTheNamedOrTheOnlyEntity) {
  DaemonConfig config;
  config.entities = {DemoEntity()};
  std::string error;
  ASSERT_TRUE(ApplyVmcFlags({"", "127.0.0.1:39539", ""}, &config, &error)) << error;
  ASSERT_TRUE(config.entities[0].vmc.out);
  EXPECT_EQ(config.entities[0].vmc.out->port, 39539);
  config.entities.push_back(DemoEntity());
  config.entities[1].id = "other";
  EXPECT_FALSE(ApplyVmcFlags({"127.0.0.1:39540", "", ""}, &config, &error));
  EXPECT_NE(error.find("need --vmc-entity ID"), std::string::npos) << error;
  ASSERT_TRUE(ApplyVmcFlags({"127.0.0.1:39540", "", "other"}, &config, &error)) << error;
  EXPECT_EQ(config.entities[1].vmc.in->port, 39540);
  EXPECT_FALSE(ApplyVmcFlags({"", "127.0.0.1:1", "ghost"}, &config, &error));
  EXPECT_EQ(error, "--vmc-entity: no entity 'ghost' in the config");
  EXPECT_FALSE(ApplyVmcFlags({"", "127.0.0.1:0", "other"}, &config, &error));
  EXPECT_EQ(error, "--vmc-out: expected HOST:PORT, got '127.0.0.1:0'");
}

// An engine with the default rig and graph and the config's entities (on the steady clock, as
// in the daemon).
struct EngineFixture {
  SteadyClock clock;
  LogRing log{stderr};
  Engine engine{clock, EngineOptions{}, &log};
  explicit EngineFixture(const DaemonConfig& config) {
    std::string error;
    std::vector<std::string> problems;
    EXPECT_TRUE(engine.AddRig({"default", "default"}, &error)) << error;
    EXPECT_TRUE(engine.AddGraph({"default", "default", "default"}, &problems));
    for (const EntityConfig& e : config.entities) {
      EXPECT_NE(engine.CreateEntity(e, 0, &error), 0u) << error;
    }
    engine.RunTick(0, 1);  // applies the creations
  }
};

TEST(VmcConfig, NamesAreCheckedAgainstTheRigAtLoad) {
  const ConfigResult r = Parse(R"(
[[entities]]
id = "a"
vmc = { in = "127.0.0.1:0", bones = { Hips = "pelvis", Head = "skull" } }
[[entities]]
id = "b"
vmc = { out = "127.0.0.1:39539", blendshapes = { A = "mouth" } }
)");
  ASSERT_TRUE(r.config) << Problems(r);
  EngineFixture f(*r.config);
  std::vector<std::string> problems;
  EXPECT_EQ(VmcLive::Open(*r.config, "cfg.toml", f.engine, nullptr, f.log, &problems), nullptr);
  ASSERT_EQ(problems.size(), 2u) << ::testing::PrintToString(problems);
  EXPECT_EQ(problems[0],
            "cfg.toml: line 4: entities[0].vmc: bones.Head: no joint 'skull' in the rig's skin");
  EXPECT_EQ(problems[1],
            "cfg.toml: line 7: entities[1].vmc: blendshapes.A: no morph target 'mouth' in the rig");
}

TEST(VmcConfig, TwoInputsOnOnePortIsALoadError) {
  std::string error;
  auto taken = vmc::UdpSocket::Bind("127.0.0.1", 0, &error);
  ASSERT_NE(taken, nullptr) << error;
  const ConfigResult r = Parse("[[entities]]\nid = \"a\"\nvmc = { in = \"127.0.0.1:" +
                               std::to_string(taken->local_port()) + "\" }\n");
  ASSERT_TRUE(r.config) << Problems(r);
  EngineFixture f(*r.config);
  std::vector<std::string> problems;
  EXPECT_EQ(VmcLive::Open(*r.config, "cfg.toml", f.engine, nullptr, f.log, &problems), nullptr);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].find("entities[0].vmc: in: 127.0.0.1:"), std::string::npos) << problems[0];
  EXPECT_NE(problems[0].find("bind: Address already in use"), std::string::npos) << problems[0];
}

std::vector<uint8_t> Serialise(lo_message m, const char* path) {
  size_t size = 0;
  void* bytes = lo_message_serialise(m, path, nullptr, &size);
  std::vector<uint8_t> d(static_cast<uint8_t*>(bytes), static_cast<uint8_t*>(bytes) + size);
  free(bytes);
  lo_message_free(m);
  return d;
}

std::vector<uint8_t> BlendBundle(std::initializer_list<std::pair<const char*, float>> values) {
  lo_bundle b = lo_bundle_new(LO_TT_IMMEDIATE);
  for (const auto& [name, v] : values) {
    lo_message m = lo_message_new();
    lo_message_add(m, "sf", name, v);
    lo_bundle_add_message(b, "/VMC/Ext/Blend/Val", m);
  }
  lo_bundle_add_message(b, "/VMC/Ext/Blend/Apply", lo_message_new());
  size_t size = 0;
  void* bytes = lo_bundle_serialise(b, nullptr, &size);
  std::vector<uint8_t> d(static_cast<uint8_t*>(bytes), static_cast<uint8_t*>(bytes) + size);
  free(bytes);
  lo_bundle_free_recursive(b);
  return d;
}

// Sends `datagram` to 127.0.0.1:port, then ticks (the live hooks as the daemon sets them, or
// `tick` itself) until `done`, at most ~3 s. Returns the tick reached.
template <class Tick, class Done>
int64_t SendAndTick(uint16_t port, const std::vector<uint8_t>& datagram, int64_t first, Tick tick,
                    Done done) {
  std::string error;
  auto sender = vmc::UdpSocket::Connect("127.0.0.1", port, &error);
  EXPECT_NE(sender, nullptr) << error;
  if (sender == nullptr || !sender->Send(datagram)) return first;
  int64_t t = first;
  for (; t < first + 600 && !done(); ++t) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    tick(t);
  }
  return t;
}

// Morph weights by name: a target is reached by its own name (ignoring case) unless the
// blendshapes table gives it a VMC name, which then replaces it. Bundles and plain messages.
TEST(VmcConfig, BlendshapesReachMorphTargetsByNameOrThroughTheTable) {
  const ConfigResult r = Parse(R"(
[[entities]]
id = "plain"
vmc = { in = "127.0.0.1:0" }
[[entities]]
id = "mapped"
vmc = { in = "127.0.0.1:0", blendshapes = { Joy = "breathe" } }
)");
  ASSERT_TRUE(r.config) << Problems(r);
  EngineFixture f(*r.config);
  std::vector<std::string> problems;
  auto live = VmcLive::Open(*r.config, "cfg.toml", f.engine, nullptr, f.log, &problems);
  ASSERT_NE(live, nullptr) << ::testing::PrintToString(problems);
  live->Start();
  const std::vector<uint16_t> ports = live->input_ports();
  ASSERT_EQ(ports.size(), 2u);
  const uint32_t plain = f.engine.FindEntityByName("plain");
  const uint32_t mapped = f.engine.FindEntityByName("mapped");
  ASSERT_EQ(f.engine.mutable_morphs(plain).size(), 1u);
  const float rest = f.engine.mutable_morphs(plain)[0];
  auto tick = [&](int64_t t) { live->OnInput(t, 1); };
  // One bundle with both names, to each entity: each takes the name it knows.
  const std::vector<uint8_t> both = BlendBundle({{"Breathe", 0.25f}, {"Joy", 0.75f}});
  int64_t t = SendAndTick(ports[0], both, 1, tick,
                          [&] { return f.engine.mutable_morphs(plain)[0] != rest; });
  EXPECT_EQ(f.engine.mutable_morphs(plain)[0], 0.25f);
  t = SendAndTick(ports[1], both, t, tick,
                  [&] { return f.engine.mutable_morphs(mapped)[0] != rest; });
  EXPECT_EQ(f.engine.mutable_morphs(mapped)[0], 0.75f);
  // Plain messages: a value waits for Blend/Apply; the target's own name no longer reaches a
  // renamed target.
  lo_message joy = lo_message_new();
  lo_message_add(joy, "sf", "joy", 0.5f);
  lo_message breathe = lo_message_new();
  lo_message_add(breathe, "sf", "breathe", 1.0f);
  std::string error;
  auto sender = vmc::UdpSocket::Connect("127.0.0.1", ports[1], &error);
  ASSERT_NE(sender, nullptr) << error;
  ASSERT_TRUE(sender->Send(Serialise(breathe, "/VMC/Ext/Blend/Val")));
  ASSERT_TRUE(sender->Send(Serialise(joy, "/VMC/Ext/Blend/Val")));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  tick(t++);
  EXPECT_EQ(f.engine.mutable_morphs(mapped)[0], 0.75f) << "applied before Blend/Apply";
  SendAndTick(ports[1], Serialise(lo_message_new(), "/VMC/Ext/Blend/Apply"), t, tick,
              [&] { return f.engine.mutable_morphs(mapped)[0] != 0.75f; });
  EXPECT_EQ(f.engine.mutable_morphs(mapped)[0], 0.5f);
  live->Stop();
}

// posecastd's wiring (LiveInput: the Puppet's takes, then the VMC input, on the engine's hooks)
// with --take-dir: the VMC input's overrides and morph weights are recorded and the take replays
// bit for bit with `posecast take replay`.
TEST(VmcConfig, TakesRecordTheInputAndReplayBitForBit) {
  const ConfigResult r = Parse(R"(
[[entities]]
id = "performer"
vmc = { in = "127.0.0.1:0" }
)");
  ASSERT_TRUE(r.config) << Problems(r);
  EngineFixture f(*r.config);
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("posecast_vmc_take_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  LiveInputFlags flags;
  flags.take_dir = dir;
  flags.config_label = "cfg.toml";
  std::vector<std::string> problems;
  std::unique_ptr<LiveInput> live = LiveInput::Start(flags, *r.config, f.engine, f.log, &problems);
  ASSERT_NE(live, nullptr) << ::testing::PrintToString(problems);
  ASSERT_NE(live->vmc(), nullptr);
  ASSERT_NE(live->puppet(), nullptr);
  ASSERT_EQ(live->puppet()->take_files().size(), 1u);
  const std::filesystem::path take = live->puppet()->take_files().front();
  const uint16_t port = live->vmc()->input_ports().at(0);
  auto tick = [&](int64_t t) { f.engine.RunTick(t, 1); };
  for (int64_t t = 1; t < 10; ++t) tick(t);  // the take starts with the graph's own ticks
  // Turns of the head, the left arm and the hips (with a position), and a morph weight.
  int64_t t = 10;
  for (int step = 1; step <= 4; ++step) {
    const float a = glm::radians(15.0f * static_cast<float>(step));
    const glm::quat q = glm::angleAxis(a, glm::normalize(glm::vec3(0.3f, 1.0f, 0.2f)));
    lo_bundle b = lo_bundle_new(LO_TT_IMMEDIATE);
    for (const char* bone : {"Head", "LeftUpperArm", "Hips"}) {
      lo_message m = lo_message_new();
      const float y =
          std::string_view(bone) == "Hips" ? 0.9f + 0.01f * static_cast<float>(step) : 0.0f;
      lo_message_add(m, "sfffffff", bone, 0.0f, y, 0.0f, q.x, q.y, q.z, q.w);
      lo_bundle_add_message(b, "/VMC/Ext/Bone/Pos", m);
    }
    lo_message blend = lo_message_new();
    lo_message_add(blend, "sf", "breathe", 0.2f * static_cast<float>(step));
    lo_bundle_add_message(b, "/VMC/Ext/Blend/Val", blend);
    lo_bundle_add_message(b, "/VMC/Ext/Blend/Apply", lo_message_new());
    size_t size = 0;
    void* bytes = lo_bundle_serialise(b, nullptr, &size);
    const std::vector<uint8_t> d(static_cast<uint8_t*>(bytes), static_cast<uint8_t*>(bytes) + size);
    free(bytes);
    lo_bundle_free_recursive(b);
    const uint64_t before = live->vmc()->last_applied().count;
    t = SendAndTick(port, d, t, tick, [&] { return live->vmc()->last_applied().count > before; });
    EXPECT_GT(live->vmc()->last_applied().count, before) << "step " << step;
    for (int i = 0; i < 5; ++i) tick(t++);
  }
  live->Stop();  // closes the take (flushed)
  std::ifstream in(take);
  std::string line;
  int joints = 0, morphs = 0;
  while (std::getline(in, line)) {
    joints += line.find("\"joint\":") != std::string::npos;
    morphs += line.find("\"morph\":0") != std::string::npos;
  }
  EXPECT_EQ(joints, 4 * 3);
  EXPECT_EQ(morphs, 4);
  const std::string posecast = (posecast::testing::BinaryDir() / "server" / "posecast").string();
  std::FILE* p = ::popen((posecast + " take replay " + take.string() + " 2>&1").c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buffer[512];
  size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, p)) > 0) out.append(buffer, n);
  const int status = ::pclose(p);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << out;
  EXPECT_NE(out.find(" mismatches 0"), std::string::npos) << out;
  std::filesystem::remove_all(dir);
}

// Through the daemon's glue: a datagram on the bound port becomes the head's override on the
// next tick; a mask without the head leaves it to the graph. The tick's side of it (reading the
// input, setting overrides, copying the pose for VMC out) never allocates.
TEST(VmcConfig, TheTickAppliesReceivedBonesToTheInstance) {
  std::string error;
  auto avatar_app = vmc::UdpSocket::Bind("127.0.0.1", 0, &error);
  ASSERT_NE(avatar_app, nullptr) << error;
  const ConfigResult r = Parse(R"(
[[entities]]
id = "all"
vmc = { in = "127.0.0.1:0", out = "127.0.0.1:)" +
                               std::to_string(avatar_app->local_port()) + R"(" }
[[entities]]
id = "arms"
vmc = { in = "127.0.0.1:0", mask = ["LeftShoulder/*", "RightShoulder/*"] }
)");
  ASSERT_TRUE(r.config) << Problems(r);
  EngineFixture f(*r.config);
  std::vector<std::string> problems;
  auto live = VmcLive::Open(*r.config, "cfg.toml", f.engine, nullptr, f.log, &problems);
  ASSERT_NE(live, nullptr) << ::testing::PrintToString(problems);
  live->Start();
  const std::vector<uint16_t> ports = live->input_ports();
  ASSERT_EQ(ports.size(), 2u);
  lo_message m = lo_message_new();
  lo_message_add(m, "sfffffff", "Head", 0.0f, 0.0f, 0.0f, 0.0f, 0.7071068f, 0.0f, 0.7071068f);
  size_t size = 0;
  void* bytes = lo_message_serialise(m, "/VMC/Ext/Bone/Pos", nullptr, &size);
  const std::vector<uint8_t> datagram(static_cast<uint8_t*>(bytes),
                                      static_cast<uint8_t*>(bytes) + size);
  free(bytes);
  lo_message_free(m);
  const uint32_t all = f.engine.FindEntityByName("all"), arms = f.engine.FindEntityByName("arms");
  const int head = [&] {
    const anim::Skeleton& s = f.engine.catalog()->FindEntity(all)->def->rig->skeleton;
    for (int i = 0; i < s.num_slots(); ++i) {
      if (s.names[static_cast<size_t>(i)] == "head") return i;
    }
    return -1;
  }();
  ASSERT_GE(head, 0);
  for (uint16_t port : ports) {
    auto sender = vmc::UdpSocket::Connect("127.0.0.1", port, &error);
    ASSERT_NE(sender, nullptr) << error;
    ASSERT_TRUE(sender->Send(datagram));
  }
  bool applied = false;
  for (int tick = 1; tick < 300 && !applied; ++tick) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    live->OnInput(tick, 1);
    applied = f.engine.instance(all)->has_joint_override(head);
  }
  EXPECT_TRUE(applied);
  EXPECT_FALSE(f.engine.instance(arms)->has_joint_override(head));
  EXPECT_GE(live->last_applied().count, 1u);
  live->OnEvaluated(1, 1);
  std::vector<uint8_t> buffer(65536);
  vmc::SourceAddress from;
  EXPECT_GT(avatar_app->Receive(buffer, &from, 2000), 0) << "VMC out sent nothing";
  // The tick alone (the threads, which format and parse, stopped): no allocation.
  live->Stop();
  VmcLive* lp = live.get();
  f.engine.set_input_hook([lp](int64_t tick, int advance) { lp->OnInput(tick, advance); });
  f.engine.set_evaluated_hook([lp](int64_t tick, int advance) { lp->OnEvaluated(tick, advance); });
  for (int tick = 300; tick < 305; ++tick) f.engine.RunTick(tick, 1);
  const long before = test::AllocationCount();
  for (int tick = 305; tick < 505; ++tick) f.engine.RunTick(tick, 1);
  EXPECT_EQ(test::AllocationCount(), before);
  f.engine.set_input_hook(nullptr);
  f.engine.set_evaluated_hook(nullptr);
}

}  // namespace
}  // namespace posecast::daemon
