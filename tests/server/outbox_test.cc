#include <gtest/gtest.h>

#include "server/daemon/outbox.h"

namespace posecast::daemon {
namespace {

void Put(Outbox& o, uint8_t value) {
  Outbox::Slot* s = o.Acquire(4);
  ASSERT_NE(s, nullptr);
  s->data[0] = value;
  o.Publish(s, 1);
}

TEST(Outbox, FullQueueOverwritesTheOldestFrame) {
  Outbox o(3, 8);
  for (uint8_t v = 1; v <= 5; ++v) Put(o, v);
  EXPECT_EQ(o.dropped(), 2u);
  for (uint8_t want : {3, 4, 5}) {
    Outbox::Slot* s = o.TakeOldest();
    ASSERT_NE(s, nullptr);
    EXPECT_EQ(s->data[0], want);
    o.Release(s);
  }
  EXPECT_EQ(o.TakeOldest(), nullptr);
}

TEST(Outbox, FrameBeingWrittenIsNeverOverwritten) {
  Outbox o(2, 8);
  Put(o, 1);
  Outbox::Slot* writing = o.TakeOldest();
  ASSERT_NE(writing, nullptr);
  Put(o, 2);
  Put(o, 3);  // overwrites 2, not the slot in flight
  EXPECT_EQ(writing->data[0], 1);
  o.Release(writing);
  Outbox::Slot* next = o.TakeOldest();
  ASSERT_NE(next, nullptr);
  EXPECT_EQ(next->data[0], 3);
}

TEST(Outbox, AckRingKeepsTheNewest) {
  Outbox o(2, 3);
  std::vector<protocol::FrameAckEntry> acks;
  for (uint32_t t = 1; t <= 5; ++t) acks.push_back({7, t});
  o.PushAcks(acks);
  std::vector<protocol::FrameAckEntry> out(8);
  ASSERT_EQ(o.DrainAcks(out), 3u);
  EXPECT_EQ(out[0].tick, 3u);
  EXPECT_EQ(out[2].tick, 5u);
  EXPECT_EQ(o.DrainAcks(out), 0u);
}

}  // namespace
}  // namespace posecast::daemon
