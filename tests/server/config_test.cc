#include <gtest/gtest.h>

#include "server/daemon/config.h"

namespace posecast::daemon {
namespace {

TEST(Config, DurationsAndAddresses) {
  int64_t ns = 0;
  EXPECT_TRUE(ParseDuration("10s", &ns));
  EXPECT_EQ(ns, 10'000'000'000);
  EXPECT_TRUE(ParseDuration("2m", &ns));
  EXPECT_EQ(ns, 120'000'000'000);
  EXPECT_TRUE(ParseDuration("250ms", &ns));
  EXPECT_EQ(ns, 250'000'000);
  EXPECT_TRUE(ParseDuration("1.5s", &ns));
  EXPECT_EQ(ns, 1'500'000'000);
  for (const char* bad : {"", "s", "10", "10x", "-1s", "0s", "1e400s"}) EXPECT_FALSE(ParseDuration(bad, &ns)) << bad;
  HostPort hp;
  EXPECT_TRUE(ParseHostPort("127.0.0.1:7430", &hp));
  EXPECT_EQ(hp.host, "127.0.0.1");
  EXPECT_EQ(hp.port, 7430);
  EXPECT_TRUE(ParseHostPort("[::1]:80", &hp));
  EXPECT_EQ(hp.host, "::1");
  for (const char* bad : {"", "host", ":80", "h:", "h:65536", "h:8x", "a:b:c"}) {
    EXPECT_FALSE(ParseHostPort(bad, &hp)) << bad;
  }
}

TEST(Config, FullFileParses) {
  const char* text = R"(
listen = "127.0.0.1:9000"
metrics = "127.0.0.1:9001"
tick_rate = 30
controller_tokens = ["a", "b"]
state_dir = "state"
state_interval = "2s"
[limits]
max_clients = 8
handshake_timeout = "1s"
send_queue_frames = 4
[rigs.fox]
path = "Fox.glb"
[graphs.fox]
path = "fox.graph.toml"
rig = "fox"
[[entities]]
id = "a"
position = [1, 2, 3]
params = { speed = 1.5 }
[[entities]]
id = "b"
graph = "fox"
wander = true
)";
  ConfigResult r = ParseConfig(text, "test.toml", "/base");
  ASSERT_TRUE(r.config) << (r.problems.empty() ? "" : r.problems[0]);
  const DaemonConfig& c = *r.config;
  EXPECT_EQ(c.listen.port, 9000);
  EXPECT_EQ(c.metrics->port, 9001);
  EXPECT_EQ(c.tick_rate_hz, 30);
  EXPECT_EQ(c.controller_tokens.size(), 2u);
  EXPECT_EQ(c.state_dir->string(), "/base/state");
  EXPECT_EQ(c.limits.max_clients, 8);
  EXPECT_EQ(c.limits.handshake_timeout_ns, 1'000'000'000);
  ASSERT_EQ(c.rigs.size(), 1u);
  EXPECT_EQ(c.rigs[0].path, "/base/Fox.glb");
  ASSERT_EQ(c.entities.size(), 2u);
  EXPECT_EQ(c.entities[0].position[2], 3.0f);
  EXPECT_EQ(c.entities[0].params[0].number, 1.5);
  EXPECT_TRUE(c.entities[1].wander);
  EXPECT_TRUE(c.entities_declared);
}

TEST(Config, EveryProblemIsReportedWithItsPlace) {
  const char* text = R"(
tick_rate = 1000
bogus = 1
[limits]
max_clients = 0
[[entities]]
id = "x"
graph = "nope"
[[entities]]
id = "x"
)";
  ConfigResult r = ParseConfig(text, "bad.toml", ".");
  EXPECT_FALSE(r.config);
  auto has = [&](const std::string& needle) {
    for (const std::string& p : r.problems) {
      if (p.find(needle) != std::string::npos) return true;
    }
    return false;
  };
  EXPECT_TRUE(has("bad.toml: tick_rate: must be in [10, 240]"));
  EXPECT_TRUE(has("bad.toml: bogus: unknown key"));
  EXPECT_TRUE(has("bad.toml: limits.max_clients"));
  EXPECT_TRUE(has("bad.toml: entities[0].graph: unknown graph 'nope'"));
  EXPECT_TRUE(has("bad.toml: entities[1].id: duplicate id 'x'"));
}

TEST(Config, SyntaxErrorsNameTheLine) {
  ConfigResult r = ParseConfig("listen = \n", "s.toml", ".");
  ASSERT_FALSE(r.config);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_NE(r.problems[0].find("s.toml: line 1"), std::string::npos) << r.problems[0];
}

}  // namespace
}  // namespace posecast::daemon
