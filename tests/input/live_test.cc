// Live puppeteering end to end over loopback, with the real posecastd on 127.0.0.1 (ephemeral
// port) fed by `--hid-replay` with a recording from ../shared/hid:
//  - a button bound to the demo entity's `speed` changes the streamed pose on the tick after
//    the report's time (compared with an unbound twin entity, which must stay identical before);
//  - a take recorded meanwhile survives kill -9 (at most 1 s lost), replays bit for bit from its
//    snapshot (`posecast take replay`), and exports as a glTF clip the Khronos validator accepts.
#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "client/lib/client.h"
#include "server/input/device_source.h"
#include "server/input/replay_track.h"
#include "support/process.h"
#include "test_support.h"

namespace posecast {
namespace {

namespace fs = std::filesystem;
using testing::DaemonProcess;

fs::path TempDir(const std::string& name) {
  return posecast::testing::FreshTempDir("live_" + name);
}

fs::path Recording() { return testing::SharedDir() / "hid" / "xbox_series_bt_0b13.hidrecord"; }

// Seconds after the first report at which HID button `button` is first pressed.
double FirstPress(const fs::path& file, uint32_t button) {
  input::ReplayTrack track;
  std::string error;
  EXPECT_TRUE(input::LoadReplayTrack(file.string(), "", "", track, error)) << error;
  auto decoder = input::MakeDecoder(track.device, track.descriptor, error);
  EXPECT_NE(decoder, nullptr) << error;
  if (decoder == nullptr) return -1;
  input::DecodedReport report;
  decoder->Reserve(report);
  for (const input::ReplayMessage& m : track.messages) {
    if (decoder->Decode(m.bytes, report) != input::DecodeStatus::kOk) continue;
    for (uint32_t b : report.buttons) {
      if (b == button) return *m.time - *track.messages.front().time;
    }
  }
  return -1;
}

int64_t Field(const std::string& rest, const std::string& key) {
  const size_t at = rest.find(key + "=");
  return at == std::string::npos ? -1 : std::stoll(rest.substr(at + key.size() + 1));
}

std::string Write(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
  return path.string();
}

int Shell(const std::string& command, std::string* out) {
  out->clear();
  std::FILE* p = ::popen(command.c_str(), "r");
  if (p == nullptr) return -1;
  char buffer[4096];
  size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, p)) > 0) out->append(buffer, n);
  const int status = ::pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string Posecast() { return (testing::BinaryDir() / "server" / "posecast").string(); }

constexpr const char* kBoundEntity = R"(
[[entities]]
id = "demo"
wander = false
%s
[[entities.bindings]]
button = "button.11"
param = "speed"
pressed = 6.0
)";

std::string Config(bool record) {
  char text[512];
  std::snprintf(text, sizeof text, kBoundEntity, record ? "record = true" : "");
  return std::string(text) + "\n[[entities]]\nid = \"twin\"\nwander = false\n";
}

client::ClientOptions RawOptions(uint16_t port) {
  client::ClientOptions o;
  o.port = port;
  o.encoding = protocol::Encoding::kRaw;
  o.reconnect = false;
  return o;
}

TEST(LiveInput, ReplayedButtonChangesThePoseOnTheTickAfterTheReport) {
  POSECAST_REQUIRE_SHARED("hid");
  const double press = FirstPress(Recording(), 11);  // "back" on the Xbox Series pad
  ASSERT_GT(press, 1.0);
  const fs::path dir = TempDir("e2e");
  DaemonProcess d({"--config", Write(dir / "live.toml", Config(false)), "--listen", "127.0.0.1:0",
                   "--hid-replay", Recording().string(), "--for", "12s"});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  client::Client c(RawOptions(port));
  std::string error;
  ASSERT_TRUE(c.Connect(&error)) << error;
  const client::EntityState* demo = c.FindEntityByName("demo");
  const client::EntityState* twin = c.FindEntityByName("twin");
  ASSERT_TRUE(demo != nullptr && twin != nullptr);
  const uint32_t demo_id = demo->id, twin_id = twin->id;
  std::map<uint32_t, std::array<std::vector<glm::mat4>, 2>> frames;
  c.on_frame = [&](const client::FrameInfo& info) {
    const client::EntityState* e = c.FindEntity(info.entity_id);
    const client::JitterBuffer::Frame* f = e == nullptr ? nullptr : e->frames.Find(info.tick);
    if (f == nullptr) return;
    frames[info.tick][info.entity_id == demo_id ? 0 : 1] = f->palette;
  };
  const int64_t t0 = Field(d.WaitFor("hid_replay "), "t0_ns");
  const std::string clock = d.WaitFor("tick_clock ");
  const int64_t tick0 = Field(clock, "tick0_ns"), period = Field(clock, "period_ns");
  ASSERT_TRUE(t0 > 0 && tick0 > 0 && period > 0) << d.Log();
  // The tick that first reads the report: the first whose nominal start is at or after it.
  const int64_t due = t0 + static_cast<int64_t>(press * 1e9);
  const int64_t expected = (due - tick0 + period - 1) / period;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < end &&
         (frames.empty() || frames.rbegin()->first < expected + 20)) {
    ASSERT_TRUE(c.Poll(5)) << d.Log();
  }
  ASSERT_FALSE(frames.empty());
  ASSERT_GE(frames.rbegin()->first, expected + 20) << d.Log();
  int64_t changed = -1, same_before = 0;
  for (const auto& [tick, pair] : frames) {
    if (pair[0].empty() || pair[1].empty()) continue;
    if (pair[0] != pair[1]) {
      changed = tick;
      break;
    }
    ++same_before;
  }
  (void)twin_id;
  std::printf(
      "report due at tick %.2f (expected effect tick %lld), first changed tick %lld, "
      "%lld identical ticks before\n",
      static_cast<double>(due - tick0) / static_cast<double>(period),
      static_cast<long long>(expected), static_cast<long long>(changed),
      static_cast<long long>(same_before));
  ASSERT_GE(changed, 0) << "the binding never changed the pose\n" << d.Log();
  EXPECT_GT(same_before, 60);  // unbound twin and bound entity agree until the press
  // The tick after the report's time. The exact tick is asserted on simulated time (bindings_test:
  // AReportReadBeforeATickChangesThePoseOnThatTick); here the wall clock decides when the replay
  // reader and the tick thread run (a tick that starts late reads the report early, a reader that
  // wakes late makes it late), so the bound allows a few ticks either way on a loaded machine.
  const int64_t kLoadedMachineSlackTicks = testing::kSanitized ? 12 : 4;
  EXPECT_LE(changed, expected + kLoadedMachineSlackTicks);
  if (changed < expected - kLoadedMachineSlackTicks) {
    // Earlier only when the tick thread was preempted between its start and its input read:
    // it then read the report at a later wall time and the loop skipped the ticks it lost.
    // Allow exactly as many ticks as the daemon says it skipped.
    EXPECT_EQ(d.Wait(), 0);
    const int64_t skipped = Field(d.WaitFor("tick statistics: "), "skipped");
    EXPECT_GE(changed + skipped, expected - kLoadedMachineSlackTicks) << d.Log();
  }
}

TEST(LiveInput, TakeSurvivesKillReplaysBitForBitAndExportsAValidClip) {
  POSECAST_REQUIRE_SHARED("hid");
  const fs::path dir = TempDir("take");
  DaemonProcess d({"--config", Write(dir / "live.toml", Config(true)), "--listen", "127.0.0.1:0",
                   "--hid-replay", Recording().string(), "--take-dir", (dir / "takes").string(),
                   "--for", "30s"});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  const fs::path take = d.WaitFor("take file=");
  ASSERT_FALSE(take.empty()) << d.Log();
  client::Client c(RawOptions(port));
  std::string error;
  ASSERT_TRUE(c.Connect(&error)) << error;
  uint32_t latest = 0;
  c.on_frame = [&](const client::FrameInfo& info) { latest = std::max(latest, info.tick); };
  // Past the recorded press (~tick 240), then kill -9 without any warning.
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (latest < 300 && std::chrono::steady_clock::now() < end) c.Poll(5);
  ASSERT_GE(latest, 300u) << d.Log();
  d.Signal(SIGKILL);
  d.Wait();

  std::ifstream in(take);
  std::string line;
  int64_t last_pose = -1, sets = 0;
  while (std::getline(in, line)) {
    if (line.find("\"pose\":") != std::string::npos && line.back() == '}') {
      last_pose = std::stoll(line.substr(5));
    }
    if (line.find("\"set\":0,\"v\":[6,") != std::string::npos) ++sets;
  }
  std::printf("client saw tick %u, the killed take ends at tick %lld\n", latest,
              static_cast<long long>(last_pose));
  EXPECT_GE(last_pose, static_cast<int64_t>(latest) - 60) << "more than 1 s lost";
  EXPECT_EQ(sets, 1) << "the press was not recorded as a parameter write";

  std::string out;
  EXPECT_EQ(Shell(Posecast() + " take replay " + take.string() + " 2>&1", &out), 0) << out;
  EXPECT_NE(out.find(" mismatches 0"), std::string::npos) << out;
  std::printf("%s", out.c_str());

  const fs::path glb = dir / "clip.glb";
  ASSERT_EQ(Shell(Posecast() + " take export " + take.string() + " --out " + glb.string() + " 2>&1",
                  &out),
            0)
      << out;
  ASSERT_TRUE(fs::file_size(glb) > 1000);
  const fs::path script = testing::SourceDir() / "tests" / "validate_gltf.mjs";
  const fs::path package = testing::SourceDir() / "tests" / "node_modules" / "gltf-validator";
  std::string ignored;
  const bool have_node = Shell("node --version >/dev/null 2>&1", &ignored) == 0;
  if (!have_node || !fs::is_directory(package)) {
    const std::string why =
        !have_node ? "node is not installed" : "gltf-validator missing (npm ci --prefix tests)";
    if (testing::RunningInCi()) FAIL() << why << " under CI";
    GTEST_SKIP() << why;
  }
  std::string report;
  EXPECT_EQ(Shell("node " + script.string() + " " + glb.string() + " 2>&1", &report), 0) << report;
  EXPECT_NE(report.find(": 0 errors,"), std::string::npos) << report;
}

TEST(LiveInput, BadBindingIsALoadErrorWithItsLine) {
  const fs::path dir = TempDir("bad");
  DaemonProcess d({"--config",
                   Write(dir / "bad.toml",
                         "[[entities]]\nid = \"demo\"\n[[entities.bindings]]\naxis = \"lefty\"\n"
                         "param = \"sprint\"\n"),
                   "--listen", "127.0.0.1:0", "--for", "5s"});
  EXPECT_EQ(d.Wait(), 1);
  EXPECT_TRUE(
      d.HasLine("bad.toml: line 3: entities[0].bindings[0].param: unknown parameter 'sprint'"))
      << d.Log();
}

// The other recording formats go through the same path: a libusb trace (Xbox 360 protocol) and
// an .events file, which needs its descriptor.
TEST(LiveInput, UsbTraceAndEventsRecordingsReplay) {
  POSECAST_REQUIRE_SHARED("hid");
  const fs::path dir = TempDir("formats");
  const std::string config = Write(dir / "any.toml",
                                   "[[entities]]\nid = \"demo\"\n[[entities.bindings]]\n"
                                   "axis = \"leftx\"\nparam = \"speed\"\n");
  const fs::path hid = testing::SharedDir() / "hid";
  {
    DaemonProcess d({"--config", config, "--listen", "127.0.0.1:0", "--for", "1500ms",
                     "--hid-replay", (hid / "xbox360_wired_usb.usbtrace.txt").string()});
    EXPECT_EQ(d.Wait(), 0) << d.Log();
    EXPECT_TRUE(d.HasLine("input connected replay:xbox360_wired_usb.usbtrace.txt")) << d.Log();
    EXPECT_TRUE(d.HasLine("(xbox360)")) << d.Log();
  }
  {
    DaemonProcess d({"--config", config, "--listen", "127.0.0.1:0", "--for", "1500ms",
                     "--hid-replay", (hid / "dualshock4_clone_usb.events").string()});
    EXPECT_EQ(d.Wait(), 1) << d.Log();
    EXPECT_TRUE(d.HasLine("has no report descriptor: give one with --hid-descriptor")) << d.Log();
  }
  {
    DaemonProcess d({"--config", config, "--listen", "127.0.0.1:0", "--for", "1500ms",
                     "--hid-replay", (hid / "dualshock4_clone_usb.events").string(),
                     "--hid-descriptor", (hid / "dualshock4_usb.desc.hex").string()});
    EXPECT_EQ(d.Wait(), 0) << d.Log();
    EXPECT_TRUE(d.HasLine("hid_replay file=dualshock4_clone_usb.events reports=24")) << d.Log();
    EXPECT_TRUE(d.HasLine("input connected replay:dualshock4_clone_usb.events")) << d.Log();
  }
}

TEST(LiveInput, NoBindingsMeansNoInputAndTheHelpNamesTheFlags) {
  const testing::ProgramResult help = testing::RunProgram(testing::PosecastdBinary(), {"--help"});
  ASSERT_EQ(help.status, 0) << help.err;
  for (const char* flag : {"--hid-replay", "--hid-descriptor", "--take-dir"}) {
    EXPECT_NE(help.out.find(flag), std::string::npos) << flag;
  }
  DaemonProcess d({"--listen", "127.0.0.1:0", "--for", "1s"});
  EXPECT_EQ(d.Wait(), 0) << d.Log();
  EXPECT_FALSE(d.HasLine("posecastd: input ")) << d.Log();
  EXPECT_FALSE(d.HasLine("tick_clock")) << d.Log();
}

}  // namespace
}  // namespace posecast
