// The daemon's log ring: lines get through in order, and when its writer is stuck the tick
// thread's lines are dropped, counted and reported to the caller (so one that matters, such as
// the tick clock, can be tried again) instead of making the tick wait.
#include <fcntl.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <string>
#include <thread>

#include "server/daemon/log.h"

namespace posecast::daemon {
namespace {

TEST(LogRing, AStuckWriterMakesTheTickThreadDropAndSaySo) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  ::fcntl(fds[1], F_SETPIPE_SZ, 4096);  // nobody reads yet: the drain thread soon blocks
  std::FILE* out = ::fdopen(fds[1], "w");
  ASSERT_NE(out, nullptr);
  std::string text;
  std::thread reader;
  {
    LogRing ring(out);
    LogRing::SetThisThreadNoWait(true);
    // Lines until the ring is full (refusals before that are contention with the drain thread).
    int queued = 0, refused = 0;
    for (int i = 0; i < 8 * LogRing::kLines; ++i) {
      if (ring.Printf("posecastd: info filler line=%d pad=................................", i)) {
        ++queued;
      } else {
        ++refused;
        if (queued >= LogRing::kLines) break;
      }
    }
    LogRing::SetThisThreadNoWait(false);
    EXPECT_GE(queued, LogRing::kLines);  // the whole ring was usable first
    EXPECT_GE(refused, 1);
    EXPECT_EQ(ring.dropped(), static_cast<uint64_t>(refused));
    reader = std::thread([&] {
      char buffer[4096];
      ssize_t n;
      while ((n = ::read(fds[0], buffer, sizeof(buffer))) > 0) text.append(buffer, static_cast<size_t>(n));
    });
    ring.Flush();  // the writer is unstuck: everything queued reaches the file
    EXPECT_TRUE(ring.Printf("posecastd: info after"));
    ring.Flush();
  }
  std::fclose(out);
  reader.join();
  ::close(fds[0]);
  EXPECT_NE(text.find("filler line=0 "), std::string::npos);
  EXPECT_EQ(text.find("posecastd: info after\n"), text.size() - 22);
}

}  // namespace
}  // namespace posecast::daemon
