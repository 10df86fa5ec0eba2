// Real sockets on 127.0.0.1 (short runs): posecastd's UDP stream through the netsim proxy to the
// client library, and `posecast watch --json` over UDP. Timing assertions are loose (wall clock
// on a shared machine); the exact bounds are asserted on simulated time in udp_sim_test.cc.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <thread>

#include "client/lib/client.h"
#include "netsim/proxy.h"
#include "support/process.h"

namespace posecast {
namespace {

using Clock = std::chrono::steady_clock;

void PollFor(client::Client& c, double seconds) {
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) c.Poll(20);
}

TEST(UdpLoopback, StreamsThroughALossyProxyAndRecoversAfterAnOutage) {
  testing::DaemonProcess d({"--listen", "127.0.0.1:0", "--for", "15s"});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  netsim::LinkConfig up, down;
  up.loss = down.loss = 0.10;
  up.delay_ms = down.delay_ms = 20;
  up.jitter_ms = down.jitter_ms = 10;
  up.seed = 1;
  down.seed = 2;
  netsim::UdpProxy proxy(port, up, down);
  std::string error;
  ASSERT_TRUE(proxy.Start(&error)) << error;

  client::ClientOptions options;
  options.port = port;
  options.transport = protocol::Transport::kUdp;
  options.udp_port = proxy.front_port();
  options.udp_fallback_to_tcp = false;
  options.bind_timeout_ms = 3000;
  client::Client c(options);
  ASSERT_TRUE(c.Connect(&error)) << error << "\n" << d.Log();
  ASSERT_EQ(c.transport(), protocol::Transport::kUdp);
  // About 108 frames in 2 s at 60 Hz with 10% loss on a quiet machine; the rate itself is
  // asserted on simulated time (udp_sim_test.cc). Here: the stream flows, within a bound that
  // allows for a loaded, shared machine.
  const auto flowing_by = Clock::now() + std::chrono::milliseconds(testing::GenerousMs(10000));
  while (c.frames_decoded() <= 60 && Clock::now() < flowing_by) c.Poll(20);
  const uint64_t decoded = c.frames_decoded();
  EXPECT_GT(decoded, 60u);
  EXPECT_EQ(c.decode_failures(), 0u) << c.last_error();
  EXPECT_GT(proxy.down_stats().lost, 0u);

  // A 1 s outage: frames stop, then come back (keyframes: nothing acknowledged in the window).
  proxy.StartOutage(1'000'000'000);
  PollFor(c, 0.9);
  const uint64_t during = c.frames_decoded();
  EXPECT_LE(during - decoded, 15u);  // what was in flight
  PollFor(c, 0.1);
  const auto back = Clock::now();
  uint32_t newest_before = c.entities().front()->frames.newest_tick();
  // The exact bound (one round trip plus two ticks) is asserted on simulated time; this one
  // allows for a loaded machine.
  const double kLoadedMachineRecoveryMs = testing::GenerousMs(1000);
  while (c.entities().front()->frames.newest_tick() == newest_before &&
         Clock::now() - back < std::chrono::milliseconds(2 * testing::GenerousMs(1000))) {
    c.Poll(5);
  }
  const double recovery_ms = std::chrono::duration<double, std::milli>(Clock::now() - back).count();
  std::printf("[udp loopback] first frame %.1f ms after the outage (link RTT 40 ms)\n", recovery_ms);
  EXPECT_LT(recovery_ms, kLoadedMachineRecoveryMs);
  PollFor(c, 0.5);
  EXPECT_EQ(c.decode_failures(), 0u) << c.last_error();
  EXPECT_EQ(c.udp_stats().rejected, 0u);
}

TEST(UdpLoopback, WatchDefaultsToUdpAndKeepsItsJsonShape) {
  testing::DaemonProcess d({"--listen", "127.0.0.1:0", "--for", "10s"});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  for (const char* transport : {"", "tcp"}) {
    std::vector<std::string> args = {"watch", "127.0.0.1:" + std::to_string(port), "--seconds", "2",
                                     "--json"};
    if (*transport) args.insert(args.end(), {"--transport", transport});
    const testing::ProgramResult r = testing::RunProgram(testing::PosecastBinary(), args);
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string& out = r.out;
    const nlohmann::json j = nlohmann::json::parse(out);
    EXPECT_EQ(j["transport"], *transport ? "tcp" : "udp") << out;
    ASSERT_EQ(j["entities"].size(), 1u) << out;
    const auto& e = j["entities"][0];
    // About 120 in 2 s on a quiet machine; the rate is not what this test is about.
    constexpr int kLoadedMachineMinFrames = 10;
    EXPECT_GT(e["frames"].get<int>(), kLoadedMachineMinFrames);
    EXPECT_GT(e["bytes_per_joint_per_tick"].get<double>(), 0.0);
    for (const char* key : {"id", "rig", "joints", "frames", "frames_per_s", "gaps",
                            "bytes_per_joint_per_tick", "latency_ms"}) {
      EXPECT_TRUE(e.contains(key)) << key;
    }
    std::printf("[watch %s] %s\n", *transport ? transport : "udp", out.c_str());
  }
}

// Relied on outside the project: through a lossy link, watch over UDP keeps these.
#if defined(__SANITIZE_ADDRESS__)
constexpr double kMinTicksPerSecond = 30.0, kMaxLatencyP99Ms = 400.0;  // sanitizer build
#else
constexpr double kMinTicksPerSecond = 45.0, kMaxLatencyP99Ms = 200.0;
#endif

nlohmann::json Watch(const std::string& args) {
  const std::string cmd = (testing::BinaryDir() / "server" / "posecast").string() + " watch " + args;
  FILE* pipe = ::popen(cmd.c_str(), "r");
  EXPECT_NE(pipe, nullptr);
  if (pipe == nullptr) return {};
  std::string out;
  char buffer[4096];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0) out.append(buffer, n);
  EXPECT_EQ(::pclose(pipe), 0) << out;
  std::printf("[watch %s] %s\n", args.c_str(), out.c_str());
  return nlohmann::json::parse(out, nullptr, false);
}

TEST(UdpLoopback, WatchStreamsThroughAPortMapForwardingBothProtocolsOnOnePort) {
  testing::DaemonProcess d({"--listen", "127.0.0.1:0", "--for", "20s"});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  // 10% loss and 50 +- 30 ms one-way on UDP, TCP forwarded as is, both on one port (docker
  // -p P:P/tcp -p P:P/udp): the client must send its datagrams to the port it reached over TCP.
  netsim::LinkConfig up, down;
  up.loss = down.loss = 0.10;
  up.delay_ms = down.delay_ms = 50;
  up.jitter_ms = down.jitter_ms = 30;
  up.seed = 3;
  down.seed = 4;
  netsim::UdpProxy proxy(port, up, down, nullptr, /*forward_tcp=*/true);
  std::string error;
  ASSERT_TRUE(proxy.Start(&error)) << error;
  const nlohmann::json j =
      Watch("127.0.0.1:" + std::to_string(proxy.front_port()) + " --transport udp --seconds 6 --json");
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["transport"], "udp");
  ASSERT_EQ(j["entities"].size(), 1u);
  const auto& e = j["entities"][0];
  EXPECT_GE(e["frames_per_s"].get<double>(), kMinTicksPerSecond);
  EXPECT_LE(e["latency_ms"]["p99"].get<double>(), kMaxLatencyP99Ms);
  EXPECT_GT(proxy.up_stats().delivered, 0u);    // the acks went through the proxy
  EXPECT_GT(proxy.down_stats().delivered, 0u);  // and so did the frames
  EXPECT_GT(proxy.down_stats().lost, 0u);
}

TEST(UdpLoopback, AnAdvertisedEndpointTakesTheDatagramsWhileTcpGoesDirect) {
  netsim::UdpProxy proxy(0, {}, {});
  std::string error;
  ASSERT_TRUE(proxy.Start(&error)) << error;
  std::string pattern = (std::filesystem::temp_directory_path() / "posecast_advertise_XXXXXX").string();
  ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
  const std::filesystem::path dir = pattern;
  const std::filesystem::path config = dir / "daemon.toml";
  {
    std::FILE* f = std::fopen(config.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fprintf(f, "advertise_udp = \"127.0.0.1:%u\"\n", proxy.front_port());
    std::fclose(f);
  }
  testing::DaemonProcess d({"--listen", "127.0.0.1:0", "--config", config.string(), "--for", "20s"});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  ASSERT_TRUE(proxy.Retarget(port, &error)) << error;
  client::ClientOptions options;
  options.port = port;
  options.transport = protocol::Transport::kUdp;
  options.udp_fallback_to_tcp = false;
  options.bind_timeout_ms = 3000;
  client::Client c(options);
  ASSERT_TRUE(c.Connect(&error)) << error << "\n" << d.Log();
  ASSERT_EQ(c.transport(), protocol::Transport::kUdp);
  PollFor(c, 1.5);
  // 90 ticks in 1.5 s at 60 Hz; what is asserted is the path the datagrams took, so a loaded
  // machine's count is enough.
  constexpr uint64_t kLoadedMachineMinFrames = 10;
  EXPECT_GT(c.frames_decoded(), kLoadedMachineMinFrames);
  EXPECT_GT(proxy.up_stats().delivered, 0u);  // binds and acks went to the advertised endpoint
  EXPECT_GT(proxy.down_stats().delivered, kLoadedMachineMinFrames);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace posecast
