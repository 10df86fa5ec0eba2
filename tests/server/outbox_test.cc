#include "server/daemon/outbox.h"

#include <gtest/gtest.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "server/daemon/allocator.h"

namespace posecast::daemon {
namespace {

// Bytes of the pages of [p, p + n) that are resident (mincore), whole pages.
size_t ResidentBytes(const uint8_t* p, size_t n) {
  const auto page = static_cast<uintptr_t>(sysconf(_SC_PAGESIZE));
  const uintptr_t first = reinterpret_cast<uintptr_t>(p) & ~(page - 1);
  const uintptr_t last = (reinterpret_cast<uintptr_t>(p) + n + page - 1) & ~(page - 1);
  std::vector<unsigned char> pages((last - first) / page);
  if (mincore(reinterpret_cast<void*>(first), last - first, pages.data()) != 0) return SIZE_MAX;
  return static_cast<size_t>(std::count_if(pages.begin(), pages.end(),
                                           [](unsigned char v) { return (v & 1) != 0; })) *
         page;
}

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

// Slots are sized for the largest frame a session could need; a session's memory is what its
// frames wrote. Zero-filled slots made the whole reservation resident: 8 x 4 MB here.
TEST(Outbox, ReservedSlotsAreResidentOnlyWhereFramesWrote) {
  ConfigureAllocator();  // as posecastd does first (no-op under a sanitizer's allocator)
  constexpr size_t kReserve = 4u << 20, kFrame = 20000;
  constexpr int kSlots = 8;
  Outbox o(kSlots, 8);
  o.Reserve(kReserve);
  std::vector<Outbox::Slot*> slots;
  for (int i = 0; i < kSlots; ++i) {
    Outbox::Slot* s = o.Acquire(kReserve);
    ASSERT_NE(s, nullptr);
    ASSERT_GE(s->data.size(), kReserve);
    slots.push_back(s);
  }
  std::fill_n(slots[0]->data.data(), kFrame, uint8_t{0xab});
  size_t resident = 0;
  for (Outbox::Slot* s : slots) resident += ResidentBytes(s->data.data(), s->data.size());
  // The frame's pages, and per slot a page or two of allocator bookkeeping (a sanitizer's
  // allocator also fills the first 4 kB of each block).
  EXPECT_LT(resident, kFrame + kSlots * 3 * 4096u) << "of " << kSlots * kReserve << " reserved";
}

TEST(Outbox, QueuedFrameSurvivesTheSlotGrowing) {
  Outbox o(2, 8);
  Outbox::Slot* s = o.Acquire(16);
  ASSERT_NE(s, nullptr);
  for (uint8_t i = 0; i < 16; ++i) s->data[i] = i;
  o.Publish(s, 16);
  o.Reserve(1u << 20);  // the entity set grew while the frame waited
  Outbox::Slot* queued = o.TakeOldest();
  ASSERT_EQ(queued, s);
  ASSERT_GE(queued->data.size(), 1u << 20);
  ASSERT_EQ(queued->size, 16u);
  for (uint8_t i = 0; i < 16; ++i) EXPECT_EQ(queued->data[i], i);
  o.Release(queued);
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
