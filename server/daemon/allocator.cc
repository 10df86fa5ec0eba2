#include "server/daemon/allocator.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace posecast::daemon {

bool ConfigureAllocator() {
#if defined(__GLIBC__)
  return mallopt(M_MMAP_THRESHOLD, static_cast<int>(kAllocatorMapThresholdBytes)) == 1;
#else
  return false;
#endif
}

}  // namespace posecast::daemon
