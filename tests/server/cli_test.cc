// The command-line programs as an operator runs them, against documented behaviour (flag names,
// outputs, exit codes; not the help text's layout): `posecastd --help` names every flag,
// `posecast inspect` describes an asset, and `posecast set` / `posecast fire` change a running
// daemon's entity (seen by a subscribed viewer as state-machine events) or are refused with
// exit 1 and the daemon's reason, usage errors exiting 2.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "support/process.h"
#include "support/raw_peer.h"

namespace posecast {
namespace {

namespace fs = std::filesystem;
using testing::DaemonProcess;
using testing::PosecastBinary;
using testing::RawPeer;
using testing::RunProgram;

TEST(PosecastdCli, HelpNamesEveryFlagAndUnknownFlagsAreUsageErrors) {
  const testing::ProgramResult help = RunProgram(testing::PosecastdBinary(), {"--help"});
  ASSERT_EQ(help.status, 0) << help.err;
  for (const char* flag : {"--listen", "--metrics", "--state-dir", "--config", "--for", "--http",
                           "--hid-replay", "--hid-descriptor", "--take-dir", "--help"}) {
    EXPECT_NE(help.out.find(flag), std::string::npos) << flag << " missing from\n" << help.out;
  }
  const testing::ProgramResult bad = RunProgram(testing::PosecastdBinary(), {"--no-such-flag"});
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("--no-such-flag"), std::string::npos) << bad.err;
  const testing::ProgramResult missing = RunProgram(testing::PosecastdBinary(), {"--listen"});
  EXPECT_EQ(missing.status, 2) << missing.err;
  const testing::ProgramResult address =
      RunProgram(testing::PosecastdBinary(), {"--listen", "not-an-address"});
  EXPECT_EQ(address.status, 2) << address.err;
  EXPECT_NE(address.err.find("not-an-address"), std::string::npos) << address.err;
}

TEST(PosecastCli, InspectDescribesSkinsClipsAndMeshes) {
  const testing::ProgramResult r = RunProgram(PosecastBinary(), {"inspect", "default"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("1 skins"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("skin 0: 23 joints"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("animations:"), std::string::npos) << r.out;
  for (const char* clip : {"idle", "walk", "run", "wave"}) {
    EXPECT_NE(r.out.find(std::string(": ") + clip + "  "), std::string::npos) << clip << "\n"
                                                                              << r.out;
  }
  EXPECT_NE(r.out.find("meshes:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("joint sets"), std::string::npos) << r.out;

  const fs::path missing = fs::temp_directory_path() / "posecast_no_such_file.glb";
  const testing::ProgramResult bad = RunProgram(PosecastBinary(), {"inspect", missing.string()});
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.err.find("posecast inspect: "), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("posecast_no_such_file.glb"), std::string::npos) << bad.err;
  EXPECT_NE(RunProgram(PosecastBinary(), {"inspect"}).status, 0);
}

TEST(PosecastCli, InspectReadsAKhronosSample) {
  POSECAST_REQUIRE_SHARED("assets");
  const testing::ProgramResult r = RunProgram(
      PosecastBinary(), {"inspect", (testing::SharedDir() / "assets" / "Fox.glb").string()});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("skin 0: 24 joints"), std::string::npos) << r.out;
  for (const char* clip : {"Survey", "Walk", "Run"}) {
    EXPECT_NE(r.out.find(clip), std::string::npos) << clip;
  }
}

int StateEnters(const RawPeer& peer, uint32_t entity, const std::string& name) {
  int n = 0;
  for (const protocol::Event& e : peer.events) {
    n += e.entity_id == entity && e.kind == protocol::EventKind::kStateEnter &&
         e.name.find(name) != std::string::npos;
  }
  return n;
}

TEST(PosecastCli, SetAndFireChangeARunningEntityOrAreRefusedWithTheReason) {
  const fs::path dir = fs::temp_directory_path() / ("posecast_cli_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  {
    std::ofstream(dir / "c.toml") << "controller_token = \"secret\"\n[[entities]]\nid = \"calm\"\n";
  }
  DaemonProcess d({"--listen", "127.0.0.1:0", "--config", (dir / "c.toml").string()});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  const std::string address = "127.0.0.1:" + std::to_string(port);
  RawPeer viewer(port, protocol::Role::kViewer, "");
  ASSERT_TRUE(viewer.ok());
  std::string error;
  ASSERT_EQ(viewer.Request(protocol::Subscribe{}, &error), protocol::MessageType::kOk) << error;
  const std::vector<protocol::EntityEntry> list = viewer.List();
  ASSERT_EQ(list.size(), 1u);
  const uint32_t calm = list[0].entity_id;
  viewer.Pump(300);
  EXPECT_EQ(StateEnters(viewer, calm, "wave"), 0);

  // fire: the trigger starts the wave (a state enter event for the entity).
  testing::ProgramResult r =
      RunProgram(PosecastBinary(), {"fire", address, "calm", "wave", "--token", "secret"});
  EXPECT_EQ(r.status, 0) << r.err;
  viewer.Pump(600);
  EXPECT_EQ(StateEnters(viewer, calm, "wave"), 1) << viewer.events.size() << " events";
  // set, by numeric id: speed 3 walks off from idle.
  const size_t events_before = viewer.events.size();
  r = RunProgram(PosecastBinary(),
                 {"set", address, std::to_string(calm), "speed", "3.0", "--token", "secret"});
  EXPECT_EQ(r.status, 0) << r.err;
  viewer.Pump(600);
  bool left_idle = false;
  for (size_t i = events_before; i < viewer.events.size(); ++i) {
    const protocol::Event& e = viewer.events[i];
    left_idle = left_idle || (e.entity_id == calm && e.kind == protocol::EventKind::kStateExit &&
                              e.name.find("idle") != std::string::npos);
  }
  EXPECT_TRUE(left_idle) << "speed 3 did not move the entity out of idle";

  // Refusals: exit 1 with the daemon's reason.
  struct Refusal {
    std::vector<std::string> args;
    const char* reason;
  };
  const Refusal refusals[] = {
      {{"set", address, "calm", "speed", "1.0"}, "not_authorized"},  // no token: a viewer
      {{"set", address, "calm", "speed", "1.0", "--token", "wrong"}, "not_authorized"},
      {{"set", address, "nobody", "speed", "1.0", "--token", "secret"}, "no entity 'nobody'"},
      {{"set", address, "calm", "sped", "1.0", "--token", "secret"}, "unknown_parameter"},
      {{"set", address, "calm", "speed", "true", "--token", "secret"}, "bad_value"},
      {{"fire", address, "calm", "speed", "--token", "secret"}, "refused"},
      {{"fire", address, "calm", "nope", "--token", "secret"}, "unknown_trigger"},
  };
  for (const Refusal& refusal : refusals) {
    r = RunProgram(PosecastBinary(), refusal.args);
    EXPECT_EQ(r.status, 1) << refusal.args[0] << " " << refusal.args[2] << " " << refusal.args[3];
    EXPECT_NE(r.err.find(refusal.reason), std::string::npos) << r.err;
  }
  // Usage errors: exit 2.
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"set", address, "calm", "speed"},
           {"set", address, "calm", "speed", "1,2,3,4", "--token", "secret"},
           {"set", "no-port", "calm", "speed", "1", "--token", "secret"},
           {"fire", address, "calm"},
           {"fire", address, "calm", "wave", "--token"}}) {
    r = RunProgram(PosecastBinary(), args);
    EXPECT_EQ(r.status, 2) << args[0] << " " << args.size() << " args: " << r.err;
  }
  // A daemon that is not there: refused (exit 1), not a hang.
  const int unused = testing::RawConnect(1);  // port 1: nothing listens
  EXPECT_LT(unused, 0);
  r = RunProgram(PosecastBinary(), {"set", "127.0.0.1:1", "calm", "speed", "1", "--token", "x"});
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_EQ(d.Stop(), 0) << d.Log();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace posecast
