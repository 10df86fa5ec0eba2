// The state directory through the real posecastd: the interval writer keeps state.json current
// while the daemon runs (no SIGTERM needed), every read of it while writes go on finds a
// complete file (write-then-rename), and crash recovery: kill -9 at random moments over many
// cycles, some of them during a write, and every restart comes up with the last complete state,
// never a torn one, and loses nothing older than the write interval. The restart's log line
// `entity_restored ... name=NAME ... graph_state=restored` is read by checks outside the
// project: its words are asserted here.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>

#include "client/lib/client.h"
#include "server/daemon/state_store.h"
#include "support/process.h"
#include "support/raw_peer.h"

namespace posecast {
namespace {

namespace fs = std::filesystem;
using testing::DaemonProcess;
using testing::RawPeer;

fs::path TempDir(const std::string& name) {
  return posecast::testing::FreshTempDir("statedir_" + name);
}

// The state file as the next start will read it (nullopt with *error when missing or damaged).
std::optional<daemon::EngineSnapshot> ReadState(const fs::path& dir, std::string* error) {
  return daemon::ReadStateFile(dir, error);
}

double SpeedOf(const daemon::EngineSnapshot& s, const std::string& name) {
  for (const auto& e : s.entities) {
    if (e.config.id != name) continue;
    for (const auto& p : e.config.params) {
      if (p.name == "speed") return p.number;
    }
  }
  return NAN;
}

bool SetSpeed(uint16_t port, const std::string& token, const std::string& entity, float value,
              std::string* error) {
  client::ClientOptions o;
  o.port = port;
  o.role = protocol::Role::kController;
  o.token = token;
  o.subscribe = false;
  o.reconnect = false;
  client::Client c(o);
  if (!c.Connect(error)) return false;
  const client::EntityState* e = c.FindEntityByName(entity);
  if (e == nullptr) {
    *error = "no entity " + entity;
    return false;
  }
  protocol::ParamValue v;
  v.type = protocol::ParamType::kFloat;
  v.f[0] = value;
  return c.SetParameter(e->id, "speed", v, error);
}

std::string Config(int entities, const char* interval) {
  std::string text = "controller_token = \"secret\"\nstate_interval = \"" + std::string(interval) +
                     "\"\n[limits]\nmax_entities = 4096\n";
  for (int i = 0; i < entities; ++i) {
    text += "[[entities]]\nid = \"e" + std::to_string(i) + "\"\nparams = { speed = 1.0 }\n";
  }
  return text;
}

TEST(StateDir, TheIntervalWriterKeepsTheFileCurrentAndAlwaysComplete) {
  const fs::path dir = TempDir("interval");
  { std::ofstream(dir / "c.toml") << Config(8, "100ms"); }
  const fs::path state = dir / "state";
  DaemonProcess d({"--listen", "127.0.0.1:0", "--config", (dir / "c.toml").string(), "--state-dir",
                   state.string()});
  const uint16_t port = d.Port();
  ASSERT_NE(port, 0) << d.Log();
  std::string error;
  for (float value : {5.5f, 6.5f}) {
    ASSERT_TRUE(SetSpeed(port, "secret", "e3", value, &error)) << error;
    // The value reaches the file within a few intervals, while the daemon runs; every read in
    // the meantime finds a complete file.
    bool seen = false;
    int reads = 0;
    const auto end =
        std::chrono::steady_clock::now() + std::chrono::milliseconds(testing::GenerousMs(5000));
    while (!seen && std::chrono::steady_clock::now() < end) {
      // Existence first: a file that appears between a read and the check is not torn (once
      // there, the rename only ever replaces it whole).
      if (fs::exists(state / "state.json")) {
        std::optional<daemon::EngineSnapshot> s = ReadState(state, &error);
        ++reads;
        ASSERT_TRUE(s.has_value()) << "a torn state file: " << error;
        EXPECT_EQ(s->entities.size(), 8u);
        seen = SpeedOf(*s, "e3") == value;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    EXPECT_TRUE(seen) << "speed " << value << " never reached the state file (" << reads
                      << " reads)";
  }
  EXPECT_FALSE(d.HasLine("state_write problem")) << d.Log();
  EXPECT_EQ(d.Stop(), 0);
}

// kill -9 over many cycles: half at a random moment, half as soon as a write is in progress
// (state.json.tmp exists). Between kills a controller sets a value; a value set longer than the
// interval (plus a generous slack) before the kill must be what the restart restores.
TEST(StateDir, KillNineAtRandomMomentsNeverLeavesATornStateAndLosesNothingOlderThanTheInterval) {
  const fs::path dir = TempDir("crash");
  constexpr int kEntities = 120;  // a file of about a megabyte: writes take a while
  { std::ofstream(dir / "c.toml") << Config(kEntities, "50ms"); }
  const fs::path state = dir / "state";
  const int cycles = testing::kSanitized ? 8 : 16;
  std::mt19937 random(12345);
  const int slack_ms = testing::GenerousMs(1000);  // the interval plus a write on a loaded machine
  std::uniform_int_distribution<int> delay_ms(0, 3 * slack_ms);
  int during_write = 0, checked_values = 0;
  float value = 1.0f, settled_value = 1.0f;
  for (int cycle = 0; cycle < cycles; ++cycle) {
    DaemonProcess d({"--listen", "127.0.0.1:0", "--config", (dir / "c.toml").string(),
                     "--state-dir", state.string()});
    const uint16_t port = d.Port();
    ASSERT_NE(port, 0) << d.Log();
    ASSERT_FALSE(d.WaitFor("info config tick_rate_hz=").empty()) << d.Log();
    std::string error;
    if (cycle > 0) {
      // The restart came up from the last complete state: every entity restored with its graph
      // state, nothing read from a torn file.
      EXPECT_FALSE(d.HasLine("state_read")) << d.Log();
      EXPECT_EQ(d.Count("info entity_restored id="), static_cast<size_t>(kEntities)) << d.Log();
      EXPECT_EQ(d.Count(" graph_state=restored"), static_cast<size_t>(kEntities)) << d.Log();
      EXPECT_TRUE(d.HasLine("name=e7 graph=default graph_state=restored")) << d.Log();
      EXPECT_FALSE(d.HasLine("entity_created")) << "an entity started from the config\n" << d.Log();
    }
    value += 0.25f;  // within the default graph's speed range [0, 8] (values are clamped to it)
    ASSERT_TRUE(SetSpeed(port, "secret", "e7", value, &error)) << error;
    const auto set_at = std::chrono::steady_clock::now();
    if (cycle % 2 == 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(random)));
    } else {
      // As soon as a write is in progress.
      const auto end = set_at + std::chrono::milliseconds(testing::GenerousMs(3000));
      while (!fs::exists(state / "state.json.tmp") && std::chrono::steady_clock::now() < end) {
        std::this_thread::yield();
      }
    }
    const auto killed_at = std::chrono::steady_clock::now();
    d.Kill();
    during_write += fs::exists(state / "state.json.tmp");
    const double since_set_ms =
        std::chrono::duration<double, std::milli>(killed_at - set_at).count();
    // What the next start will read: always a complete file.
    std::optional<daemon::EngineSnapshot> s = ReadState(state, &error);
    ASSERT_TRUE(s.has_value()) << "cycle " << cycle << ": torn or missing state: " << error;
    ASSERT_EQ(s->entities.size(), static_cast<size_t>(kEntities));
    const double restored = SpeedOf(*s, "e7");
    if (since_set_ms > slack_ms) {
      EXPECT_EQ(restored, value) << "cycle " << cycle << ": a value set " << since_set_ms
                                 << " ms before the kill was lost (state of tick " << s->tick
                                 << ")\n"
                                 << d.Log();
      ++checked_values;
    } else {
      // Within the interval: the new value or the one before, nothing else.
      EXPECT_TRUE(restored == value || restored == settled_value)
          << "cycle " << cycle << ": restored " << restored;
    }
    settled_value = static_cast<float>(restored);
  }
  std::printf("%d kill -9 cycles, %d with a write in progress, %d values old enough to check\n",
              cycles, during_write, checked_values);
  EXPECT_GT(during_write, 0) << "no kill landed during a write";
  EXPECT_GT(checked_values, 0) << "no kill came late enough to check a value";
}

}  // namespace
}  // namespace posecast
