// GraphInstance::Snapshot / Restore: restoring at any tick and running on gives the same pose
// hashes bit for bit as never stopping (in process and through `posecast graph run
// --snapshot-at K --restore`); the decoder refuses damaged, truncated and foreign snapshots
// and leaves the instance untouched when it does.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "anim/graph/default_graph.h"
#include "anim/graph/graph_instance.h"
#include "anim/graph/graph_rig.h"
#include "anim/graph/snapshot.h"
#include "tests/test_support.h"

namespace posecast::graph {
namespace {

constexpr int kTicks = 240;

std::shared_ptr<const GraphDef> DefaultGraph() {
  LoadResult loaded = LoadGraphWithRig(DefaultGraphToml(), "default.graph.toml", ".", "");
  EXPECT_NE(loaded.graph, nullptr);
  return loaded.graph;
}

// Inputs that cover a crossfade in each layer, an interrupted fade, smoothing and a trigger
// pending across ticks.
void ApplyInputs(const GraphDef& g, int tick, GraphInstance& instance) {
  const int speed = g.FindParam("speed");
  if (tick == 3) instance.SetFloat(speed, 2.5f);
  if (tick == 20) instance.Fire(g.FindParam("wave"));
  if (tick == 40) instance.SetFloat(speed, 0.0f);
  if (tick == 44) instance.SetFloat(speed, 6.0f);  // interrupts locomotion -> idle
  if (tick == 90) instance.SetFloat(speed, 8.0f);
  if (tick == 120) instance.Fire(g.FindParam("wave"));
  if (tick == 150) instance.SetFloat(speed, 0.0f);
}

std::vector<uint64_t> UninterruptedHashes(const std::shared_ptr<const GraphDef>& g) {
  GraphInstance instance(g);
  std::vector<uint64_t> hashes;
  for (int t = 0; t < kTicks; ++t) {
    ApplyInputs(*g, t, instance);
    instance.Tick();
    hashes.push_back(instance.PoseHash());
  }
  return hashes;
}

TEST(GraphSnapshot, RestoreAtAnyTickContinuesBitForBit) {
  const auto g = DefaultGraph();
  ASSERT_NE(g, nullptr);
  const std::vector<uint64_t> expected = UninterruptedHashes(g);
  // The hashes must actually move, or equality would prove nothing.
  EXPECT_NE(expected[10], expected[60]);
  int mid_inertialization = 0;
  for (int k = 0; k < kTicks; k += 11) {
    auto instance = std::make_unique<GraphInstance>(g);
    for (int t = 0; t <= k; ++t) {
      ApplyInputs(*g, t, *instance);
      instance->Tick();
    }
    // The default graph inertializes: count restore points in the middle of a decay.
    for (int slot = 0; slot < static_cast<int>(g->machine_slots.size()); ++slot) {
      const InertialState* st = instance->inertial_state(slot);
      if (st != nullptr && st->phase != InertialState::kIdle) ++mid_inertialization;
    }
    const std::string bytes = instance->Snapshot();
    auto restored = std::make_unique<GraphInstance>(g);
    std::string error;
    ASSERT_TRUE(restored->Restore(bytes, &error)) << error;
    EXPECT_EQ(restored->tick(), k);
    EXPECT_EQ(restored->Snapshot(), bytes) << k;
    instance.reset();  // nothing may still point into the old instance
    for (int t = k + 1; t < kTicks; ++t) {
      ApplyInputs(*g, t, *restored);
      restored->Tick();
      ASSERT_EQ(restored->PoseHash(), expected[t]) << "snapshot after " << k << ", tick " << t;
    }
  }
  EXPECT_GE(mid_inertialization, 2);
}

TEST(GraphSnapshot, KeepsSmoothingStateAndPendingTriggers) {
  // The default graph with `speed` smoothed, so the smoothed value lags its target.
  std::string text(DefaultGraphToml());
  const std::string range = "range = [0.0, 8.0]\n";
  const size_t at = text.find(range);
  ASSERT_NE(at, std::string::npos);
  text.insert(at + range.size(), "smooth_seconds = 0.2\n");
  const auto g = LoadGraphWithRig(text, "smoothed.graph.toml", ".", "").graph;
  ASSERT_NE(g, nullptr);
  GraphInstance a(g);
  a.Tick();
  a.SetFloat(g->FindParam("speed"), 3.0f);
  a.Tick();
  a.Tick();
  // Mid-way: the smoothed value is between the default 0 and the target 3.
  EXPECT_GT(a.param_value(g->FindParam("speed")).x, 0.0f);
  EXPECT_LT(a.param_value(g->FindParam("speed")).x, 3.0f);
  a.Fire(g->FindParam("wave"));
  const std::string bytes = a.Snapshot();  // the trigger is not yet seen by a tick
  GraphInstance b(g);
  std::string error;
  ASSERT_TRUE(b.Restore(bytes, &error)) << error;
  EXPECT_TRUE(b.trigger_pending(g->FindParam("wave")));
  for (int t = 0; t < 30; ++t) {
    a.Tick();
    b.Tick();
    ASSERT_EQ(a.param_value(g->FindParam("speed")).x, b.param_value(g->FindParam("speed")).x);
    ASSERT_EQ(a.PoseHash(), b.PoseHash()) << t;
  }
}

void ExpectRefused(const std::shared_ptr<const GraphDef>& g, const std::string& bytes,
                   const std::string& message_part) {
  GraphInstance instance(g);
  for (int t = 0; t < 7; ++t) instance.Tick();
  const std::string before = instance.Snapshot();
  std::string error;
  EXPECT_FALSE(instance.Restore(bytes, &error));
  EXPECT_NE(error.find(message_part), std::string::npos) << error;
  EXPECT_EQ(instance.Snapshot(), before) << "a refused restore must not change the instance";
}

TEST(GraphSnapshot, RefusesDamagedSnapshots) {
  const auto g = DefaultGraph();
  ASSERT_NE(g, nullptr);
  GraphInstance source(g);
  for (int t = 0; t < 30; ++t) {
    ApplyInputs(*g, t, source);
    source.Tick();
  }
  const std::string good = source.Snapshot();
  ExpectRefused(g, "", "bad magic");
  std::string bad = good;
  bad[0] = 'X';
  ExpectRefused(g, bad, "bad magic");
  bad = good;
  bad[4] = 99;  // version 99
  ExpectRefused(g, bad, "version 99");
  bad = good;
  bad[8] ^= 1;  // identity hash
  ExpectRefused(g, bad, "different graph");
  for (size_t n = 4; n < good.size(); ++n) {
    ExpectRefused(g, good.substr(0, n), "truncated");
  }
  ExpectRefused(g, good + '\0', "trailing bytes");
  // Parameter 0 (speed) smoothed value: NaN, then outside [0, 8].
  const size_t speed_at = 4 + 4 + 8 + 8 + 4;
  bad = good;
  const uint32_t nan_bits = 0x7fc00000u, nine_bits = 0x41100000u;  // NaN, 9.0f
  std::memcpy(&bad[speed_at], &nan_bits, 4);
  ExpectRefused(g, bad, "speed");
  std::memcpy(&bad[speed_at], &nine_bits, 4);
  ExpectRefused(g, bad, "speed");
}

TEST(GraphSnapshot, RefusesAnotherGraphsSnapshot) {
  const auto g = DefaultGraph();
  ASSERT_NE(g, nullptr);
  std::string other_text(DefaultGraphToml());
  const size_t at = other_text.find("tick_hz = 60");
  ASSERT_NE(at, std::string::npos);
  other_text.replace(at, 12, "tick_hz = 30");
  LoadResult other = LoadGraphWithRig(other_text, "other.graph.toml", ".", "");
  ASSERT_NE(other.graph, nullptr);
  EXPECT_NE(GraphIdentityHash(*other.graph), GraphIdentityHash(*g));
  GraphInstance foreign(other.graph);
  foreign.Tick();
  ExpectRefused(g, foreign.Snapshot(), "different graph");
  // The same text loaded twice is the same graph.
  EXPECT_EQ(GraphIdentityHash(*DefaultGraph()), GraphIdentityHash(*g));
}

// --- the tool ---

std::vector<std::string> RunToolLines(const std::string& args, int* status) {
  const auto tool = posecast::testing::BinaryDir() / "server/posecast";
  const std::string command = tool.string() + " " + args + " 2>/dev/null";
  FILE* pipe = ::popen(command.c_str(), "r");
  std::vector<std::string> lines;
  if (pipe == nullptr) return lines;
  std::string out;
  char buffer[4096];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) out.append(buffer, n);
  const int raw = ::pclose(pipe);
  *status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

TEST(GraphSnapshot, ToolSnapshotRestorePrintsTheSameLinesAsAPlainRun) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("posecast_graph_snapshot_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto inputs = (dir / "inputs.jsonl").string();
  std::ofstream(inputs) << "{\"tick\":3,\"set\":{\"speed\":2.5}}\n"
                           "{\"tick\":20,\"fire\":[\"wave\"]}\n"
                           "{\"tick\":44,\"set\":{\"speed\":0.0}}\n"
                           "{\"tick\":47,\"set\":{\"speed\":6.0}}\n";
  int status = -1;
  const auto plain = RunToolLines("graph run default --ticks 120 --inputs " + inputs, &status);
  ASSERT_EQ(status, 0);
  ASSERT_EQ(plain.size(), 120u);
  for (int k : {0, 21, 45, 500}) {
    for (const char* restore : {" --restore", ""}) {
      if (k != 45 && *restore == '\0') continue;  // same-instance decode check once
      const auto resumed = RunToolLines("graph run default --ticks 120 --inputs " + inputs +
                                            " --snapshot-at " + std::to_string(k) + restore,
                                        &status);
      EXPECT_EQ(status, 0);
      EXPECT_EQ(resumed, plain) << "--snapshot-at " << k << restore;
    }
  }
  RunToolLines("graph run default --ticks 5 --restore", &status);
  EXPECT_EQ(status, 2) << "--restore needs --snapshot-at";
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace posecast::graph
