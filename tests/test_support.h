// Shared helpers for the test suites: where the shared assets are, and skipping when absent.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>

namespace posecast::testing {

inline std::filesystem::path SharedDir() { return POSECAST_SHARED_DIR; }
inline std::filesystem::path SourceDir() { return POSECAST_SOURCE_DIR; }
inline std::filesystem::path BinaryDir() { return POSECAST_BINARY_DIR; }

// Any non-empty CI counts (CI=true, CI=1, CI=github, ...): there, missing shared data fails.
inline bool RunningInCi() {
  const char* ci = std::getenv("CI");
  return ci != nullptr && *ci != '\0';
}

// True in AddressSanitizer builds (gcc defines __SANITIZE_ADDRESS__, clang has __has_feature).
#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif
#else
inline constexpr bool kSanitized = false;
#endif

// A wall-clock bound for a shared, loaded machine: `ms` as given, four times that under the
// sanitizers. Use it only where a time bound is behaviour that cannot run on simulated time, and
// name the bound after what it allows for.
// An empty folder of the calling test's own under the system's temporary directory:
// posecast_NAME_PID (emptied if a previous run left it).
inline std::filesystem::path FreshTempDir(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("posecast_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline constexpr int GenerousMs(int ms) { return kSanitized ? 4 * ms : ms; }

}  // namespace posecast::testing

// Use at the top of a test that needs ../shared/<sub>: skips with a message when the folder is
// missing, except under CI (any non-empty CI variable) where a missing folder is a failure.
#define POSECAST_REQUIRE_SHARED(sub)                                                        \
  do {                                                                                      \
    const auto posecast_dir_ = ::posecast::testing::SharedDir() / (sub);                    \
    if (!std::filesystem::is_directory(posecast_dir_)) {                                    \
      if (::posecast::testing::RunningInCi()) {                                             \
        FAIL() << "shared folder missing under CI: " << posecast_dir_;                      \
      }                                                                                     \
      GTEST_SKIP() << "shared folder missing (set POSECAST_SHARED_DIR): " << posecast_dir_; \
    }                                                                                       \
  } while (0)
