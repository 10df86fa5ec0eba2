// The tick schedule on simulated time, asserted in ticks.
#include <gtest/gtest.h>

#include "server/daemon/tick_scheduler.h"

namespace posecast::daemon {
namespace {

constexpr int64_t kPeriod = 16'666'667;

TEST(TickScheduler, OnTimeTicksAdvanceByOne) {
  TickScheduler s(1000, kPeriod);
  for (int k = 0; k < 1000; ++k) {
    // Work takes half a period.
    EXPECT_EQ(s.Finish(s.Deadline(s.tick()) + kPeriod / 2), 1);
  }
  EXPECT_EQ(s.tick(), 1000);
  EXPECT_EQ(s.overruns(), 0u);
}

TEST(TickScheduler, DeadlinesAreAbsoluteSoLateWakeUpsDoNotDrift) {
  TickScheduler s(0, kPeriod);
  // Every tick wakes 3 ms late and works 10 ms: still on time, deadlines stay k * period.
  for (int k = 0; k < 216000; ++k) s.Finish(s.Deadline(s.tick()) + 13'000'000);
  EXPECT_EQ(s.tick(), 216000);
  EXPECT_EQ(s.Deadline(216000), 216000 * kPeriod);
  EXPECT_EQ(s.overruns(), 0u);
}

TEST(TickScheduler, OverrunSkipsToTheCurrentSlot) {
  TickScheduler s(0, kPeriod);
  s.Finish(kPeriod / 2);  // tick 0 on time -> tick 1
  // Tick 1 runs 3.5 periods: it ends inside tick 4's slot.
  const int64_t end = s.Deadline(1) + 3 * kPeriod + kPeriod / 2;
  EXPECT_EQ(s.Finish(end), 3);  // 1 -> 4: ticks 2 and 3 are skipped
  EXPECT_EQ(s.tick(), 4);
  EXPECT_EQ(s.overruns(), 1u);
  EXPECT_EQ(s.skipped_ticks(), 2u);
}

TEST(TickScheduler, SlightOverrunRunsTheNextTickImmediately) {
  TickScheduler s(0, kPeriod);
  // Ends just after tick 1's deadline: an overrun, nothing skipped, tick 1 runs late.
  EXPECT_EQ(s.Finish(kPeriod + 1), 1);
  EXPECT_EQ(s.overruns(), 1u);
  EXPECT_EQ(s.skipped_ticks(), 0u);
}

TEST(SampleWindow, PercentilesOverTheWindow) {
  SampleWindow w(100);
  for (int i = 1; i <= 100; ++i) w.Add(i * 1000);
  const SampleWindow::Summary s = w.Summarize();
  EXPECT_EQ(s.count, 100);
  EXPECT_NEAR(s.p50_us, 50.0, 1.0);
  EXPECT_NEAR(s.p99_us, 99.0, 1.0);
  EXPECT_EQ(s.max_us, 100.0);
  for (int i = 0; i < 100; ++i) w.Add(1000);  // the window forgets old samples
  EXPECT_EQ(w.Summarize().max_us, 1.0);
}

}  // namespace
}  // namespace posecast::daemon
