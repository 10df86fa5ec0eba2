// WorldHistory (server/daemon/pose_history.h): the pose-query history of every entity.
// - answers are within the stated bound of the exact world matrices, on real rigs over whole
//   clips, and each stored palette element within 2^-15 of its part's largest magnitude;
// - the window is the last `capacity` ticks, skipped ticks are not held, a pose that is not
//   finite is not held;
// - the same inputs give the same bytes and answers whatever came before (determinism);
// - recording allocates nothing; a writer recording while readers query never gives a reader a
//   torn pose.
#include "server/daemon/pose_history.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <limits>
#include <thread>

#include "anim/default_rig/default_character.h"
#include "tests/protocol/asset_rig.h"
#include "tests/protocol/synthetic_rig.h"
#include "tests/support/alloc_counter.h"
#include "tests/test_support.h"

namespace posecast::daemon {
namespace {

using protocol::testing::AssetRig;

// A placement with rotation, a non-unit uniform scale and an offset, as a daemon's model matrix.
glm::mat4 Model(double t) {
  glm::mat4 m = glm::mat4_cast(
      glm::angleAxis(static_cast<float>(0.3 + t), glm::normalize(glm::vec3(0.2f, 1.0f, 0.1f))));
  m = glm::scale(m, glm::vec3(1.5f));
  m[3] = glm::vec4(12.0f, -3.0f, 40.0f * static_cast<float>(t), 1.0f);
  return m;
}

TEST(WorldHistory, AnswersWithinTheStatedBoundOnRealRigs) {
  POSECAST_REQUIRE_SHARED("assets");
  struct Case {
    const char* name;
    const char* file;  // nullptr: the default character
  };
  for (const Case& c :
       {Case{"Fox", "Fox.glb"}, Case{"CesiumMan", "cesium_man.gltf"}, Case{"Default", nullptr}}) {
    SCOPED_TRACE(c.name);
    AssetRig rig;
    std::string error;
    ASSERT_TRUE(c.file == nullptr
                    ? rig.LoadMemory(default_rig::DefaultCharacterGlb(), "default", &error)
                    : rig.LoadFile(posecast::testing::SharedDir() / "assets" / c.file, &error))
        << error;
    const protocol::RigCodec& codec = rig.codec();
    const int n = codec.num_joints();
    WorldHistory history(codec.binds, 8);
    std::vector<glm::mat4> palette, stored;
    std::vector<std::array<float, 12>> answer;
    std::vector<WorldHistory::Bound> bounds;
    double worst_translation = 0.0, worst_ratio = 0.0;
    uint32_t tick = 100;
    for (int clip = 0; clip < static_cast<int>(rig.clips().size()); ++clip) {
      if (rig.clips()[clip].tracks.empty()) continue;
      for (int k = 0; k < 90; ++k, ++tick) {
        const double t = k / 60.0;
        rig.Palette(clip, t, palette);
        const glm::mat4 model = Model(t) * rig.mesh_world();
        history.Record(tick, model, palette);
        ASSERT_TRUE(history.Find(tick, answer));
        ASSERT_TRUE(history.ErrorBound(tick, bounds));
        glm::mat4 stored_model;
        ASSERT_TRUE(history.FindPalette(tick, stored, stored_model));
        EXPECT_EQ(std::memcmp(&stored_model, &model, sizeof(model)), 0);  // exact
        double max_linear = 0.0, max_translation = 0.0;
        for (const glm::mat4& p : palette) {
          for (int col = 0; col < 4; ++col) {
            for (int r = 0; r < 3; ++r) {
              (col < 3 ? max_linear : max_translation) =
                  std::max(col < 3 ? max_linear : max_translation, std::fabs(double(p[col][r])));
            }
          }
        }
        ASSERT_EQ(static_cast<int>(answer.size()), n);
        for (int j = 0; j < n; ++j) {
          for (int col = 0; col < 4; ++col) {
            for (int r = 0; r < 3; ++r) {
              const double m = col < 3 ? max_linear : max_translation;
              ASSERT_LE(std::fabs(double(stored[j][col][r]) - palette[j][col][r]),
                        m * std::ldexp(1.0, -15) * (1.0 + std::ldexp(1.0, -14)));
            }
          }
          const glm::dmat4 exact =
              glm::dmat4(model) * glm::dmat4(palette[j]) * glm::dmat4(codec.binds[j]);
          double dt = 0.0, dl = 0.0, size = 0.0;
          for (int col = 0; col < 4; ++col) {
            for (int r = 0; r < 3; ++r) {
              const double d = answer[j][col * 3 + r] - exact[col][r];
              (col < 3 ? dl : dt) += d * d;
              size = std::max(size, std::fabs(exact[col][r]));
            }
          }
          // Float rounding of the rebuild's products: a few ulps of the largest element.
          const double slack = 1e-6 * size;
          EXPECT_LE(std::sqrt(dt), bounds[j].translation + slack) << "joint " << j;
          EXPECT_LE(std::sqrt(dl), bounds[j].linear + slack) << "joint " << j;
          worst_translation = std::max(worst_translation, std::sqrt(dt));
          worst_ratio = std::max(worst_ratio, std::sqrt(dt) / (bounds[j].translation + slack));
        }
      }
    }
    // World units: the placement scales by 1.5.
    std::printf("%s: worst joint translation error %.3g = %.2g * H (world), %.2f of its bound\n",
                c.name, worst_translation, worst_translation / (1.5 * rig.size_h()), worst_ratio);
    EXPECT_LT(worst_translation, 1e-4 * 1.5 * rig.size_h());
  }
}

TEST(WorldHistory, HoldsTheWindowOfTicksOnly) {
  const protocol::testing::SyntheticRig rig = protocol::testing::MakeSyntheticRig();
  WorldHistory history(rig.codec.binds, 5);
  std::vector<glm::mat4> palette;
  std::vector<std::array<float, 12>> answer;
  uint32_t oldest = 0, newest = 0;
  EXPECT_FALSE(history.Range(&oldest, &newest));
  EXPECT_FALSE(history.Find(0, answer));
  for (uint32_t tick = 1; tick <= 12; ++tick) {
    rig.Palette(tick / 60.0, palette);
    history.Record(tick, glm::mat4(1.0f), palette);
  }
  for (uint32_t tick = 0; tick <= 14; ++tick) {
    EXPECT_EQ(history.Find(tick, answer), tick >= 8 && tick <= 12) << tick;
  }
  ASSERT_TRUE(history.Range(&oldest, &newest));
  EXPECT_EQ(oldest, 8u);
  EXPECT_EQ(newest, 12u);
  // Ticks skipped (several evaluated in one step) are not held; the window is in ticks.
  for (uint32_t tick : {15u, 18u, 19u}) {
    rig.Palette(tick / 60.0, palette);
    history.Record(tick, glm::mat4(1.0f), palette);
  }
  for (uint32_t tick = 10; tick <= 20; ++tick) {
    EXPECT_EQ(history.Find(tick, answer), tick == 15 || tick == 18 || tick == 19) << tick;
  }
  ASSERT_TRUE(history.Range(&oldest, &newest));
  EXPECT_EQ(oldest, 15u);
  EXPECT_EQ(newest, 19u);
  // Not finite, or another rig's size: not held (and nothing else disturbed).
  palette[3][1][2] = std::numeric_limits<float>::quiet_NaN();
  history.Record(20, glm::mat4(1.0f), palette);
  EXPECT_FALSE(history.Find(20, answer));
  rig.Palette(0.5, palette);
  palette[0][3][0] = std::numeric_limits<float>::infinity();
  history.Record(21, glm::mat4(1.0f), palette);
  EXPECT_FALSE(history.Find(21, answer));
  rig.Palette(0.5, palette);
  history.Record(22, glm::mat4(1.0f), std::span<const glm::mat4>(palette).first(3));
  EXPECT_FALSE(history.Find(22, answer));
  EXPECT_TRUE(history.Find(19, answer));
}

TEST(WorldHistory, SameInputsSameBytesAndAnswers) {
  const protocol::testing::SyntheticRig rig = protocol::testing::MakeSyntheticRig();
  WorldHistory a(rig.codec.binds, 16), b(rig.codec.binds, 16);
  std::vector<glm::mat4> palette, pa, pb;
  // b saw other poses before; both then record the same inputs for tick 40.
  for (uint32_t tick = 20; tick < 40; ++tick) {
    rig.Palette(tick * 0.37, palette);
    b.Record(tick, Model(tick * 0.1), palette);
  }
  rig.Palette(1.234, palette);
  a.Record(40, Model(0.5), palette);
  b.Record(40, Model(0.5), palette);
  glm::mat4 ma, mb;
  ASSERT_TRUE(a.FindPalette(40, pa, ma));
  ASSERT_TRUE(b.FindPalette(40, pb, mb));
  EXPECT_EQ(std::memcmp(pa.data(), pb.data(), pa.size() * sizeof(glm::mat4)), 0);
  std::vector<std::array<float, 12>> wa, wb;
  ASSERT_TRUE(a.Find(40, wa));
  ASSERT_TRUE(b.Find(40, wb));
  EXPECT_EQ(std::memcmp(wa.data(), wb.data(), wa.size() * sizeof(wa[0])), 0);
  EXPECT_EQ(a.bytes(), 16u * (64u + 24u * static_cast<size_t>(rig.num_joints())));
}

TEST(WorldHistory, RecordingAllocatesNothing) {
  const protocol::testing::SyntheticRig rig = protocol::testing::MakeSyntheticRig();
  WorldHistory history(rig.codec.binds, 120);
  std::vector<glm::mat4> palette;
  rig.Palette(0.3, palette);
  const long before = posecast::test::AllocationCount();
  for (uint32_t tick = 0; tick < 500; ++tick) history.Record(tick, glm::mat4(1.0f), palette);
  EXPECT_EQ(posecast::test::AllocationCount() - before, 0);
}

// One writer records a pose that is a function of its tick as fast as it can into a small ring
// (slots rewritten constantly); readers query recent ticks and check every answer they get is
// the pose of that tick.
TEST(WorldHistory, ReadersNeverSeeATornPose) {
  const protocol::testing::SyntheticRig rig = protocol::testing::MakeSyntheticRig();
  WorldHistory history(rig.codec.binds, 4);
  constexpr int kPoses = 16;
  std::vector<std::vector<glm::mat4>> poses(kPoses);
  std::vector<std::vector<std::array<float, 12>>> expected(kPoses);
  {
    WorldHistory reference(rig.codec.binds, 1);
    for (int k = 0; k < kPoses; ++k) {
      rig.Palette(0.1 * k, poses[k]);
      reference.Record(static_cast<uint32_t>(k), Model(0.01 * k), poses[k]);
      ASSERT_TRUE(reference.Find(static_cast<uint32_t>(k), expected[k]));
    }
  }
  std::atomic<bool> stop{false};
  std::atomic<uint32_t> published{0};
  std::thread writer([&] {
    for (uint32_t tick = 0; !stop.load(std::memory_order_relaxed); ++tick) {
      history.Record(tick, Model(0.01 * (tick % kPoses)), poses[tick % kPoses]);
      published.store(tick, std::memory_order_relaxed);
    }
  });
  std::atomic<long> answers{0}, mismatches{0};
  auto read = [&] {
    std::vector<std::array<float, 12>> answer;
    for (int i = 0; i < 20000; ++i) {
      const uint32_t tick =
          published.load(std::memory_order_relaxed) - static_cast<uint32_t>(i % 3);
      if (!history.Find(tick, answer)) continue;
      ++answers;
      if (std::memcmp(answer.data(), expected[tick % kPoses].data(),
                      answer.size() * sizeof(answer[0])) != 0) {
        ++mismatches;
      }
    }
  };
  std::thread r1(read), r2(read);
  r1.join();
  r2.join();
  stop = true;
  writer.join();
  EXPECT_EQ(mismatches.load(), 0);
  EXPECT_GT(answers.load(), 0);
}

}  // namespace
}  // namespace posecast::daemon
