// The `vmc` table of an [[entities]] entry and the command line's link: syntax problems with
// their line and key, names checked once rigs are loaded, and VMC input applied by the engine's
// tick through the daemon's glue (overrides on the instance, recorded for takes).
#include <gtest/gtest.h>
#include <lo/lo.h>

#include <chrono>
#include <thread>

#include "server/daemon/config.h"
#include "server/daemon/engine.h"
#include "server/daemon/vmc_live.h"
#include "server/vmc/vmc_link.h"
#include "support/alloc_counter.h"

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
vmc = { in = "127.0.0.1:0", out = "127.0.0.1:)" + std::to_string(avatar_app->local_port()) + R"(" }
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
