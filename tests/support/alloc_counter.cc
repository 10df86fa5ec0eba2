// The replaced global operator new / delete behind tests/support/alloc_counter.h: one
// definition per executable, shared by every allocation-counting test.
#if defined(__GNUC__) && !defined(__clang__)
// GCC 12 (with the sanitizers' inlining) reports free() in the replaced operator delete as a
// mismatch with the malloc in the replaced operator new; the pair is consistent by construction.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
#include "tests/support/alloc_counter.h"

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<long> g_allocations{0};

void* CountedAlloc(std::size_t size) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(size == 0 ? 1 : size);
}

void* CountedAllocOrThrow(std::size_t size) {
  if (void* p = CountedAlloc(size)) return p;
  throw std::bad_alloc();
}
}  // namespace

long posecast::test::AllocationCount() { return g_allocations.load(std::memory_order_relaxed); }

// The standard library uses the nothrow forms too, so every non-aligned form is replaced.
void* operator new(std::size_t size) { return CountedAllocOrThrow(size); }
void* operator new[](std::size_t size) { return CountedAllocOrThrow(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return CountedAlloc(size); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return CountedAlloc(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
