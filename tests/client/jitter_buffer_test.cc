#include <gtest/gtest.h>

#include <cmath>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>

#include "client/lib/client.h"
#include "client/lib/jitter_buffer.h"

namespace posecast::client {
namespace {

glm::mat4 Trs(glm::vec3 t, float angle_y, float scale) {
  glm::mat4 m = glm::translate(glm::mat4(1.0f), t);
  m = glm::rotate(m, angle_y, glm::vec3(0, 1, 0));
  return glm::scale(m, glm::vec3(scale));
}

void ExpectNear(const glm::mat4& a, const glm::mat4& b, float tolerance) {
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) EXPECT_NEAR(a[c][r], b[c][r], tolerance) << c << "," << r;
  }
}

TEST(InterpolateAffine, SlerpsRotationAndLerpsTranslationAndScale) {
  const glm::mat4 a = Trs({0, 0, 0}, 0.0f, 1.0f);
  const glm::mat4 b = Trs({2, 4, 6}, static_cast<float>(M_PI / 2), 3.0f);
  // Halfway: 45 degrees (slerp, not a lerp of matrix entries), translation and scale halfway.
  ExpectNear(InterpolateAffine(a, b, 0.5f), Trs({1, 2, 3}, static_cast<float>(M_PI / 4), 2.0f), 1e-5f);
  ExpectNear(InterpolateAffine(a, b, 0.0f), a, 0.0f);
  ExpectNear(InterpolateAffine(a, b, 1.0f), b, 0.0f);
  // Rotations a half-turn apart in quaternion sign still take the short way.
  const glm::mat4 c = Trs({0, 0, 0}, static_cast<float>(M_PI * 0.9), 1.0f);
  const glm::mat4 d = Trs({0, 0, 0}, static_cast<float>(-M_PI * 0.9), 1.0f);
  ExpectNear(InterpolateAffine(c, d, 0.5f), Trs({0, 0, 0}, static_cast<float>(M_PI), 1.0f), 1e-5f);
}

TEST(JitterBuffer, SamplesBetweenHeldTicksAndHoldsAtTheEnds) {
  JitterBuffer buffer(1, 0, 4);
  EXPECT_FALSE(buffer.Sample(0.0, {}, nullptr));
  for (uint32_t tick : {10u, 12u}) {
    JitterBuffer::Frame* f = buffer.Insert(tick);
    ASSERT_NE(f, nullptr);
    f->palette[0] = Trs({static_cast<float>(tick), 0, 0}, 0.0f, 1.0f);
  }
  glm::mat4 out[1];
  ASSERT_TRUE(buffer.Sample(11.0, out, nullptr));  // tick 11 was lost: interpolated
  EXPECT_NEAR(out[0][3][0], 11.0f, 1e-5f);
  ASSERT_TRUE(buffer.Sample(11.5, out, nullptr));
  EXPECT_NEAR(out[0][3][0], 11.5f, 1e-5f);
  JitterBuffer::SampleInfo info;
  ASSERT_TRUE(buffer.Sample(13.0, out, nullptr, &info));  // late: extrapolated one tick
  EXPECT_EQ(info.mode, JitterBuffer::SampleMode::kExtrapolated);
  EXPECT_NEAR(out[0][3][0], 13.0f, 1e-5f);
  ASSERT_TRUE(buffer.Sample(20.0, out, nullptr, &info));  // far past: at most 3 ticks, then held
  EXPECT_NEAR(out[0][3][0], 15.0f, 1e-5f);
  EXPECT_DOUBLE_EQ(info.effective_tick, 15.0);
  ASSERT_TRUE(buffer.Sample(3.0, out, nullptr));  // before the oldest: held
  EXPECT_NEAR(out[0][3][0], 10.0f, 1e-6f);
}

TEST(JitterBuffer, ExtrapolatesRotationAtTheSameRateAndResyncsAcrossAnOutage) {
  JitterBuffer buffer(1, 0, 8);
  for (uint32_t tick : {10u, 11u}) {
    buffer.Insert(tick)->palette[0] = Trs({0, 0, 0}, 0.1f * static_cast<float>(tick - 10), 1.0f);
  }
  glm::mat4 out[1];
  JitterBuffer::SampleInfo info;
  ASSERT_TRUE(buffer.Sample(13.0, out, nullptr, &info));
  ExpectNear(out[0], Trs({0, 0, 0}, 0.3f, 1.0f), 1e-5f);
  // A frame 60 ticks later (after an outage): no blend across the hole, the fresh pose shows.
  buffer.Insert(71)->palette[0] = Trs({5, 0, 0}, 0.0f, 1.0f);
  ASSERT_TRUE(buffer.Sample(40.0, out, nullptr, &info));
  EXPECT_EQ(info.mode, JitterBuffer::SampleMode::kResynced);
  EXPECT_NEAR(out[0][3][0], 5.0f, 1e-6f);
}

TEST(PlayoutDelay, FollowsMeasuredJitterWithinBoundsAndSlews) {
  PlayoutDelay::Options o;
  PlayoutDelay steady(o);
  for (uint32_t t = 0; t < 200; ++t) steady.Observe(t, t + 0.3);  // constant lateness
  EXPECT_NEAR(steady.deviation(), 0.0, 1e-9);
  EXPECT_NEAR(steady.target(), std::max(o.min_ticks, 0.3 + o.margin_ticks), 1e-9);
  PlayoutDelay jittery(o);
  uint64_t x = 1;
  for (uint32_t t = 0; t < 2000; ++t) {
    x = x * 6364136223846793005ull + 1442695040888963407ull;
    const double u = static_cast<double>(x >> 11) / 9007199254740992.0;
    jittery.Observe(t, t + 3.0 + (u * 2.0 - 1.0) * 1.8);  // 50 ± 30 ms at 60 Hz
  }
  EXPECT_NEAR(jittery.mean(), 3.0, 0.3);
  EXPECT_NEAR(jittery.deviation(), 0.9, 0.25);  // mean |d| of a uniform ±1.8
  EXPECT_GT(jittery.target(), 4.8);               // covers the latest arrivals
  EXPECT_LT(jittery.target(), o.max_ticks);
  // The delay moves toward a new target by at most `slew` per tick of time.
  PlayoutDelay slow(o);
  for (uint32_t t = 0; t < 8; ++t) slow.Observe(t, t + 1.0);
  const double before = slow.Update(100.0);
  for (uint32_t t = 8; t < 200; ++t) slow.Observe(t, t + 10.0);
  EXPECT_NEAR(slow.Update(110.0) - before, 10.0 * o.slew, 1e-9);
  PlayoutDelay bounded(o);
  for (uint32_t t = 0; t < 100; ++t) bounded.Observe(t, t + 500.0);
  EXPECT_DOUBLE_EQ(bounded.target(), o.max_ticks);
}

TEST(JitterBuffer, KeepsTheNewestFramesAndRefusesDuplicatesAndStaleOnes) {
  JitterBuffer buffer(1, 0, 3);
  for (uint32_t tick = 1; tick <= 5; ++tick) ASSERT_NE(buffer.Insert(tick), nullptr);
  EXPECT_EQ(buffer.oldest_tick(), 3u);
  EXPECT_EQ(buffer.newest_tick(), 5u);
  EXPECT_EQ(buffer.Insert(4), nullptr);  // duplicate
  EXPECT_EQ(buffer.Insert(2), nullptr);  // older than everything held
  EXPECT_NE(buffer.Find(3), nullptr);
  EXPECT_EQ(buffer.Find(1), nullptr);
  buffer.Clear();
  EXPECT_TRUE(buffer.empty());
}

TEST(ParseAddress, HostAndPort) {
  std::string host;
  uint16_t port = 0;
  EXPECT_TRUE(ParseAddress("127.0.0.1:7430", &host, &port));
  EXPECT_EQ(host, "127.0.0.1");
  EXPECT_EQ(port, 7430);
  EXPECT_TRUE(ParseAddress("[::1]:9", &host, &port));
  EXPECT_EQ(host, "::1");
  for (const char* bad : {"", "host", ":1", "h:", "h:0", "h:70000", "h:1x"}) {
    EXPECT_FALSE(ParseAddress(bad, &host, &port)) << bad;
  }
}

TEST(Client, ConnectToNothingFailsWithAReason) {
  ClientOptions options;
  options.port = 1;  // nothing listens on port 1 here
  options.connect_timeout_ms = 500;
  Client client(options);
  std::string error;
  EXPECT_FALSE(client.Connect(&error));
  EXPECT_NE(error.find("cannot connect"), std::string::npos) << error;
  options.reconnect = false;
  Client once(options);
  EXPECT_FALSE(once.Poll(10));
}

}  // namespace
}  // namespace posecast::client
