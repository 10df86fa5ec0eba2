// Shared helpers for the test suites: where the shared assets are, and skipping when absent.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>

namespace posecast::testing {

inline std::filesystem::path SharedDir() { return POSECAST_SHARED_DIR; }
inline std::filesystem::path SourceDir() { return POSECAST_SOURCE_DIR; }
inline std::filesystem::path BinaryDir() { return POSECAST_BINARY_DIR; }

inline bool RunningInCi() {
  const char* ci = std::getenv("CI");
  return ci != nullptr && std::string_view(ci) == "true";
}

}  // namespace posecast::testing

// Use at the top of a test that needs ../shared/<sub>: skips with a message when the folder is
// missing, except under CI=true where a missing folder is a failure.
#define POSECAST_REQUIRE_SHARED(sub)                                                       \
  do {                                                                                     \
    const auto posecast_dir_ = ::posecast::testing::SharedDir() / (sub);                   \
    if (!std::filesystem::is_directory(posecast_dir_)) {                                   \
      if (::posecast::testing::RunningInCi()) {                                            \
        FAIL() << "shared folder missing under CI=true: " << posecast_dir_;                \
      }                                                                                    \
      GTEST_SKIP() << "shared folder missing (set POSECAST_SHARED_DIR): " << posecast_dir_; \
    }                                                                                      \
  } while (0)
