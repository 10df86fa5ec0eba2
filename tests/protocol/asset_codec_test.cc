// The compact encoding on real rigs: whole clips of every shared skinned asset and of the
// default character, streamed at 60 Hz with a few ticks of ack delay, with loss and with
// reordering. Asserts the error bound (max skinned-vertex error <= 1e-4 * H, world space) on
// every decoded frame and <= 4 bytes per joint per tick on CesiumMan, Fox and the default
// character in steady streaming with the ack arriving 2 ticks after the frame was sent (at 3
// ticks CesiumMan measures about 4.2: see PROTOCOL.md §11; Fox and the default stay under 4).
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "anim/default_rig/default_character.h"
#include "tests/protocol/asset_rig.h"
#include "tests/protocol/stream_sim.h"
#include "tests/test_support.h"

namespace posecast::protocol {
namespace {

// Sanitizer builds stream fewer ticks (same code paths, a fraction of the run time) and leave the
// byte budget to the Release run, whose figures are the ones PROTOCOL.md reports.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
constexpr int kSteadyTicks = kSanitized ? 120 : 600;
constexpr int kLossTicks = kSanitized ? 120 : 240;

using testing::AssetRig;
using testing::SimulateStream;
using testing::StreamConfig;
using testing::StreamStats;

struct ClipResult {
  StreamStats total;
  double max_error = 0.0;
  int frames = 0;
};

// Streams every clip of the rig (each whole and looping, at 60 Hz, for at least min_ticks) and
// sums the stats.
ClipResult StreamAllClips(AssetRig& rig, const StreamConfig& base, const char* label,
                          int min_ticks) {
  ClipResult result;
  for (int c = 0; c < static_cast<int>(rig.clips().size()); ++c) {
    if (rig.clips()[c].tracks.empty()) continue;
    StreamConfig cfg = base;
    cfg.ticks = std::max(min_ticks, static_cast<int>(rig.clips()[c].duration() * 60.0f) + 1);
    cfg.seed = base.seed + static_cast<uint32_t>(c);
    auto pose = [&](uint32_t tick, std::vector<glm::mat4>& palette, std::vector<float>& morphs) {
      const double t = (tick - cfg.first_tick) / 60.0;
      rig.Palette(c, std::fmod(t, std::max(1e-3, static_cast<double>(rig.clips()[c].duration()))),
                  palette);
      rig.MorphWeights(morphs);
    };
    auto skin = [&](const std::vector<glm::mat4>& palette, std::vector<glm::vec3>& out) {
      rig.Skin(palette, out);
    };
    const StreamStats s = SimulateStream(rig.codec(), pose, skin, cfg);
    std::printf(
        "%s clip %d '%s': %d frames, %.3f B/joint/tick, max error %.3g (1e-4*H = %.3g)"
        ", keyframes %d, raw fallbacks %d, missing baseline %d\n",
        label, c, rig.clips()[c].name.c_str(), s.frames_received,
        s.bytes_per_joint_per_tick(rig.num_joints()), s.max_vertex_error, 1e-4 * rig.size_h(),
        s.keyframes_sent, s.raw_fallbacks, s.frames_missing_baseline);
    result.total.bytes_received += s.bytes_received;
    result.total.frames_received += s.frames_received;
    result.total.frames_decoded += s.frames_decoded;
    result.total.frames_sent += s.frames_sent;
    result.total.raw_fallbacks += s.raw_fallbacks;
    result.total.other_errors += s.other_errors;
    result.total.frames_missing_baseline += s.frames_missing_baseline;
    result.max_error = std::max(result.max_error, s.max_vertex_error);
  }
  return result;
}

struct AssetCase {
  const char* name;
  const char* file;  // under shared/assets, or nullptr for the default character
  bool budget;       // assert <= 4 B/joint/tick at an ack delay of 2 ticks
  bool budget_slow;  // ... and at 3 ticks
};

class AssetCodec : public ::testing::TestWithParam<AssetCase> {
 protected:
  // Each asset is imported once per process (import dominates the run time under sanitizers).
  AssetRig* Load() {
    static std::map<std::string, std::unique_ptr<AssetRig>> cache;
    const AssetCase& c = GetParam();
    auto& slot = cache[c.name];
    if (slot) return slot.get();
    auto rig = std::make_unique<AssetRig>();
    std::string error;
    const bool ok = c.file == nullptr
                        ? rig->LoadMemory(default_rig::DefaultCharacterGlb(), "default", &error)
                        : rig->LoadFile(posecast::testing::SharedDir() / "assets" / c.file, &error);
    EXPECT_TRUE(ok) << error;
    if (!ok) return nullptr;
    slot = std::move(rig);
    return slot.get();
  }
};

void SteadyStreaming(AssetRig& rig, const AssetCase& c, int ack_delay_ticks, bool budget) {
  StreamConfig cfg;  // 60 Hz; frame decoded 1 tick after sending, ack back after ack_delay_ticks
  cfg.uplink_ticks = ack_delay_ticks - cfg.downlink_ticks;
  const ClipResult r = StreamAllClips(rig, cfg, c.name, kSteadyTicks);
  const double bpjt = r.total.bytes_per_joint_per_tick(rig.num_joints());
  std::printf(
      "%s (ack delay %d): %d joints, H %.4g, all clips %.3f B/joint/tick, max error %.3g"
      " = %.3f of bound\n",
      c.name, ack_delay_ticks, rig.num_joints(), rig.size_h(), bpjt, r.max_error,
      r.max_error / (1e-4 * rig.size_h()));
  EXPECT_EQ(r.total.frames_decoded, r.total.frames_sent);
  EXPECT_EQ(r.total.other_errors, 0);
  EXPECT_LE(r.max_error, 1e-4 * rig.size_h());
  if (budget && !kSanitized) {
    EXPECT_LE(bpjt, 4.0);
  }
}

TEST_P(AssetCodec, SteadyStreamingAckDelay2) {
  if (GetParam().file != nullptr) {
    POSECAST_REQUIRE_SHARED("assets");
  }
  AssetRig* rig = Load();
  if (rig == nullptr) return;
  SteadyStreaming(*rig, GetParam(), 2, GetParam().budget);
}

TEST_P(AssetCodec, SteadyStreamingAckDelay3) {
  if (GetParam().file != nullptr) {
    POSECAST_REQUIRE_SHARED("assets");
  }
  AssetRig* rig = Load();
  if (rig == nullptr) return;
  SteadyStreaming(*rig, GetParam(), 3, GetParam().budget_slow);
}

TEST_P(AssetCodec, LossAndReorderingStayWithinBound) {
  if (GetParam().file != nullptr) {
    POSECAST_REQUIRE_SHARED("assets");
  }
  AssetRig* loaded = Load();
  if (loaded == nullptr) return;
  AssetRig& rig = *loaded;
  StreamConfig cfg;
  cfg.loss = 0.1;
  cfg.reorder_jitter = 3;
  cfg.uplink_ticks = 3;
  const ClipResult r = StreamAllClips(rig, cfg, GetParam().name, kLossTicks);
  EXPECT_GT(r.total.frames_decoded, r.total.frames_sent / 2);
  EXPECT_EQ(r.total.other_errors, 0);
  EXPECT_LE(r.max_error, 1e-4 * rig.size_h());
}

INSTANTIATE_TEST_SUITE_P(
    Assets, AssetCodec,
    ::testing::Values(AssetCase{"CesiumMan", "cesium_man.gltf", true, false},
                      AssetCase{"Fox", "Fox.glb", true, true},
                      AssetCase{"RiggedSimple", "rigged_simple.gltf", false, false},
                      AssetCase{"SimpleSkin", "SimpleSkin.gltf", false, false},
                      AssetCase{"Default", nullptr, true, true}),
    [](const ::testing::TestParamInfo<AssetCase>& info) { return info.param.name; });

}  // namespace
}  // namespace posecast::protocol
