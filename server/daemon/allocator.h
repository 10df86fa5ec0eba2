// How posecastd configures the C library's allocator at start (before anything of note is
// allocated), and why.
//
// glibc serves a block of at least its mmap threshold (128 kB at start) as its own mapping, but
// raises the threshold to the size of any such block freed (up to 32 MB) — after the first session
// closes, a session's frame slots (hundreds of kB each) come from the arena heaps instead. Freed
// there, between blocks still in use, their pages stay resident and are handed again to whoever
// asks next; with sessions, entities and reloads churning, each arena grows to a new high-water
// mark now and then and never shrinks: resident memory rose in steps within every life of the
// soak (README, "Soak"). A threshold set explicitly stays where it is, so every block of 128 kB
// or more is a fresh mapping: untouched pages cost nothing (Outbox's slots rely on it), and
// freeing it returns it to the system.
#pragma once

#include <cstddef>

namespace posecast::daemon {

inline constexpr size_t kAllocatorMapThresholdBytes = 128 * 1024;

// True when applied (false where the allocator is not glibc's, e.g. under a sanitizer's own
// allocator, which maps large blocks anyway).
bool ConfigureAllocator();

}  // namespace posecast::daemon
