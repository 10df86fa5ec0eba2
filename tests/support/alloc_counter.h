// Counting global operator new for the allocation-free tests: linking posecast_alloc_counter
// (tests/CMakeLists.txt) into a test executable replaces every non-aligned form of global
// operator new / delete in it with malloc / free plus a counter, so a test can show that a path
// (a tick, a codec call) never reaches the heap once its buffers are sized.
#pragma once

namespace posecast::test {

// Global operator new calls (every form) in this executable so far.
long AllocationCount();

}  // namespace posecast::test
