// Limits of the real posecastd: at `max_clients` sessions a new connection is refused with
// server_full (and counted), the sessions already in keep streaming, and a place that frees up is
// given to the next client.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>

#include "client/lib/client.h"
#include "support/process.h"
#include "support/raw_peer.h"

namespace posecast {
namespace {

namespace fs = std::filesystem;
using testing::DaemonProcess;

client::ClientOptions Viewer(uint16_t port) {
  client::ClientOptions o;
  o.port = port;
  o.reconnect = false;
  return o;
}

bool Streams(client::Client& c, int timeout_ms) {
  const uint64_t before = c.frames_decoded();
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (std::chrono::steady_clock::now() < end) {
    if (!c.Poll(5)) return false;
    if (c.frames_decoded() > before + 5) return true;
  }
  return false;
}

TEST(DaemonLimits, MaxClientsRefusesTheNextClientWithServerFullAndFreesPlacesOnDisconnect) {
  const fs::path dir =
      fs::temp_directory_path() / ("posecast_limits_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  { std::ofstream(dir / "c.toml") << "[limits]\nmax_clients = 2\n"; }
  DaemonProcess d({"--listen", "127.0.0.1:0", "--metrics", "127.0.0.1:0", "--config",
                   (dir / "c.toml").string()});
  const uint16_t port = d.Port();
  const uint16_t metrics = d.MetricsPort();
  ASSERT_TRUE(port != 0 && metrics != 0) << d.Log();
  std::string error;
  auto first = std::make_unique<client::Client>(Viewer(port));
  client::Client second(Viewer(port));
  ASSERT_TRUE(first->Connect(&error)) << error;
  ASSERT_TRUE(second.Connect(&error)) << error;

  client::Client third(Viewer(port));
  EXPECT_FALSE(third.Connect(&error));
  EXPECT_NE(error.find("server_full"), std::string::npos) << error;
  // A raw peer at the limit gets the refusal and a closed connection, whatever it sends.
  const int raw = testing::RawConnect(port);
  ASSERT_GE(raw, 0);
  EXPECT_TRUE(testing::ClosedByPeer(raw, testing::GenerousMs(3000)));
  ::close(raw);
  EXPECT_TRUE(Streams(*first, testing::GenerousMs(5000))) << "a session in the limit stopped";
  EXPECT_TRUE(Streams(second, testing::GenerousMs(5000)));
  const std::string text = testing::HttpGet(metrics, "/metrics");
  EXPECT_EQ(testing::MetricValue(text, "posecast_connections_refused_full_total"), 2.0) << text;
  EXPECT_EQ(testing::MetricValue(text, "posecast_clients"), 2.0) << text;

  // One leaves: the next client gets its place.
  first.reset();
  const auto end =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(testing::GenerousMs(5000));
  bool admitted = false;
  while (!admitted && std::chrono::steady_clock::now() < end) {
    client::Client next(Viewer(port));
    admitted = next.Connect(&error) && Streams(next, testing::GenerousMs(5000));
    if (!admitted) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(admitted) << error;
  EXPECT_EQ(d.Stop(), 0) << d.Log();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace posecast
