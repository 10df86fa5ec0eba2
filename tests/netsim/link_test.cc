#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "netsim/link.h"

namespace posecast::netsim {
namespace {

std::vector<uint8_t> Datagram(uint32_t i) {
  return {static_cast<uint8_t>(i), static_cast<uint8_t>(i >> 8), static_cast<uint8_t>(i >> 16), 7, 7, 7, 7, 7};
}

// Sends one datagram per ms for `count` ms and collects (index, arrival) pairs.
struct LinkRun {
  std::vector<uint32_t> order;
  std::vector<int64_t> delay_ns;
  int corrupted = 0;
  LinkStats stats;
};
LinkRun Drive(const LinkConfig& config, int count) {
  Link link(config);
  LinkRun run;
  std::vector<int64_t> sent_at;
  for (int64_t t = 0; t < (count + 2000) * 1'000'000LL; t += 1'000'000) {
    const int i = static_cast<int>(t / 1'000'000);
    if (i < count) {
      link.Send(Datagram(static_cast<uint32_t>(i)), t);
      sent_at.push_back(t);
    }
    link.Deliver(t, [&](std::span<const uint8_t> d, bool corrupted) {
      const uint32_t index = d[0] | (d[1] << 8) | (d[2] << 16);
      run.corrupted += corrupted ? 1 : 0;
      if (corrupted) return;
      run.order.push_back(index);
      run.delay_ns.push_back(t - sent_at[index]);
    });
  }
  run.stats = link.stats();
  return run;
}

TEST(NetsimLink, LossDelayAndJitterFollowTheConfiguration) {
  LinkConfig c;
  c.loss = 0.1;
  c.delay_ms = 50;
  c.jitter_ms = 30;
  c.seed = 42;
  const LinkRun run = Drive(c, 20000);
  const double loss = static_cast<double>(run.stats.lost) / 20000.0;
  EXPECT_NEAR(loss, 0.1, 0.01);
  int64_t lo = INT64_MAX, hi = 0;
  double sum = 0;
  for (int64_t d : run.delay_ns) {
    lo = std::min(lo, d);
    hi = std::max(hi, d);
    sum += static_cast<double>(d);
  }
  // Delays land on the 1 ms delivery grid: within [20, 81] ms, mean near 50.
  EXPECT_GE(lo, 20'000'000);
  EXPECT_LE(hi, 81'000'000);
  EXPECT_NEAR(sum / static_cast<double>(run.delay_ns.size()) / 1e6, 50.5, 1.0);
  // Jitter reorders: some later datagram arrives before an earlier one.
  int inversions = 0;
  for (size_t i = 1; i < run.order.size(); ++i) inversions += run.order[i] < run.order[i - 1] ? 1 : 0;
  EXPECT_GT(inversions, 1000);
}

TEST(NetsimLink, TheSameSeedGivesTheSameRunAndAnotherSeedDoesNot) {
  LinkConfig c;
  c.loss = 0.2;
  c.jitter_ms = 10;
  c.delay_ms = 10;
  c.duplicate = 0.05;
  c.corrupt = 0.05;
  c.seed = 7;
  const LinkRun a = Drive(c, 2000), b = Drive(c, 2000);
  EXPECT_EQ(a.order, b.order);
  EXPECT_EQ(a.delay_ns, b.delay_ns);
  c.seed = 8;
  const LinkRun other = Drive(c, 2000);
  EXPECT_NE(a.order, other.order);
}

TEST(NetsimLink, DuplicatesCorruptionReorderingAndOutages) {
  LinkConfig c;
  c.duplicate = 0.1;
  c.corrupt = 0.1;
  c.reorder = 0.1;
  c.reorder_ms = 5;
  c.outages.push_back({1000'000'000, 1500'000'000});  // 0.5 s
  c.seed = 3;
  const LinkRun run = Drive(c, 3000);
  EXPECT_EQ(run.stats.outage_lost, 500u);
  EXPECT_NEAR(static_cast<double>(run.stats.duplicated) / 2500.0, 0.1, 0.03);
  EXPECT_NEAR(static_cast<double>(run.corrupted) / 2500.0, 0.1, 0.03);
  EXPECT_GT(run.stats.reordered, 150u);
  for (uint32_t i : run.order) EXPECT_FALSE(i >= 1000 && i < 1500) << i;
  // Duplicates: some index delivered twice.
  std::vector<int> seen(3000, 0);
  for (uint32_t i : run.order) ++seen[i];
  EXPECT_GT(std::count(seen.begin(), seen.end(), 2), 100);
}

}  // namespace
}  // namespace posecast::netsim
