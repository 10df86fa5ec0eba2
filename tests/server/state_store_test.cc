// The state directory's file format and writer (server/daemon/state_store.h): round trips,
// damaged files refused, write-then-rename (a leftover temporary never matters), and the
// writer's ordering (an older capture never overwrites a newer state). Crash recovery through
// the real daemon (kill -9 at random moments) is in state_dir_test.cc.
#include "server/daemon/state_store.h"

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

namespace posecast::daemon {
namespace {

TEST(StateStore, RoundTripsEntities) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("posecast_state_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  EngineSnapshot snap;
  snap.next_id = 9;
  EngineSnapshot::Entity e;
  e.id = 4;
  e.rig = "default";
  e.config.id = "hero";
  e.config.graph = "default";
  e.config.position[0] = 1.5f;
  e.config.wander = true;
  EntityConfig::Param p;
  p.name = "speed";
  p.number = 2.25;
  e.config.params.push_back(p);
  snap.entities.push_back(e);
  std::string error;
  ASSERT_TRUE(WriteStateFile(dir, snap, &error)) << error;
  std::optional<EngineSnapshot> back = ReadStateFile(dir, &error);
  ASSERT_TRUE(back) << error;
  EXPECT_EQ(back->next_id, 9u);
  ASSERT_EQ(back->entities.size(), 1u);
  EXPECT_EQ(back->entities[0].id, 4u);
  EXPECT_EQ(back->entities[0].config.id, "hero");
  EXPECT_EQ(back->entities[0].config.position[0], 1.5f);
  EXPECT_TRUE(back->entities[0].config.wander);
  EXPECT_EQ(back->entities[0].config.params[0].number, 2.25);
  std::filesystem::remove_all(dir);
  EXPECT_FALSE(ReadStateFile(dir, &error));
  EXPECT_TRUE(error.empty());  // no file is not an error
}

TEST(StateStore, RejectsDamagedFiles) {
  std::string error;
  for (const char* bad :
       {"", "[]", "{\"format\":2}", "{\"format\":1,\"next_id\":1,\"entities\":[{}]}",
        "{\"format\":1,\"next_id\":1,\"entities\":[{\"id\":1,\"name\":\"a\",\"rig\":\"r\",\"graph\":\"g\","
        "\"position\":[0,0,0],\"rotation\":[0,0,0,2],\"scale\":1}]}"}) {
    EXPECT_FALSE(ParseState(bad, &error)) << bad;
    EXPECT_FALSE(error.empty());
  }
}

std::filesystem::path FreshDir(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("posecast_state_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  return dir;
}

EngineSnapshot SnapshotAtTick(int64_t tick) {
  EngineSnapshot snap;
  snap.tick = tick;
  snap.next_id = 2;
  EngineSnapshot::Entity e;
  e.id = 1;
  e.rig = "default";
  e.config.id = "hero";
  e.config.graph = "default";
  snap.entities.push_back(e);
  return snap;
}

TEST(StateStore, WritesThenRenamesSoALeftoverTemporaryNeverMatters) {
  const std::filesystem::path dir = FreshDir("rename");
  std::string error;
  ASSERT_TRUE(WriteStateFile(dir, SnapshotAtTick(10), &error)) << error;
  EXPECT_FALSE(std::filesystem::exists(dir / "state.json.tmp")) << "the temporary was renamed";
  // A write killed halfway leaves a torn temporary next to the last complete state: reading
  // ignores it, and the next write replaces it.
  { std::ofstream(dir / "state.json.tmp") << "{\"format\": 1, \"next_id\": 2, \"entit"; }
  std::optional<EngineSnapshot> back = ReadStateFile(dir, &error);
  ASSERT_TRUE(back) << error;
  EXPECT_EQ(back->tick, 10);
  ASSERT_TRUE(WriteStateFile(dir, SnapshotAtTick(20), &error)) << error;
  back = ReadStateFile(dir, &error);
  ASSERT_TRUE(back) << error;
  EXPECT_EQ(back->tick, 20);
  EXPECT_FALSE(std::filesystem::exists(dir / "state.json.tmp"));
  std::filesystem::remove_all(dir);
}

// The interval writer collects a capture (here: slowly) while the shutdown writes the final,
// newer state: the older capture must not land on top of it.
TEST(StateStore, AnOlderCaptureNeverOverwritesTheFinalState) {
  const std::filesystem::path dir = FreshDir("order");
  std::mutex m;
  std::condition_variable cv;
  bool collecting = false, release = false;
  {
    StateWriter writer(dir, nullptr);
    writer.SetSource([&]() -> std::optional<EngineSnapshot> {
      std::unique_lock<std::mutex> lock(m);
      collecting = true;
      cv.notify_all();
      cv.wait(lock, [&] { return release; });
      return SnapshotAtTick(100);  // the capture of an earlier tick
    });
    writer.Kick();
    {
      std::unique_lock<std::mutex> lock(m);
      ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(10), [&] { return collecting; }));
    }
    ASSERT_TRUE(writer.WriteNow(SnapshotAtTick(200)));  // shutdown: the newest state
    {
      std::lock_guard<std::mutex> lock(m);
      release = true;
    }
    cv.notify_all();
    // The writer thread finishes its (older) capture; give it the time to try.
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  std::string error;
  const std::optional<EngineSnapshot> back = ReadStateFile(dir, &error);
  ASSERT_TRUE(back) << error;
  EXPECT_EQ(back->tick, 200) << "an older interval capture overwrote the final state";
  std::filesystem::remove_all(dir);
}

// Interval captures are written in the order they were taken: each kick's capture replaces the
// file, and the file always holds the newest one written.
TEST(StateStore, IntervalCapturesReplaceTheFileInOrder) {
  const std::filesystem::path dir = FreshDir("interval");
  std::mutex m;
  int64_t next = 1;
  StateWriter writer(dir, nullptr);
  writer.SetSource([&]() -> std::optional<EngineSnapshot> {
    std::lock_guard<std::mutex> lock(m);
    return SnapshotAtTick(next);
  });
  std::string error;
  for (int64_t t = 1; t <= 5; ++t) {
    {
      std::lock_guard<std::mutex> lock(m);
      next = t * 10;
    }
    writer.Kick();
    std::optional<EngineSnapshot> back;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (std::chrono::steady_clock::now() < end) {
      back = ReadStateFile(dir, &error);
      if (back && back->tick == t * 10) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    ASSERT_TRUE(back) << error;
    ASSERT_EQ(back->tick, t * 10);
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace posecast::daemon
