// Loading the shared recordings for the input tests.
#pragma once

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "server/input/hid_descriptor.h"
#include "server/input/recordings.h"
#include "tests/test_support.h"

namespace posecast::input::testing {

inline std::filesystem::path HidDir() { return ::posecast::testing::SharedDir() / "hid"; }

inline std::vector<std::filesystem::path> HidFiles(const std::string& suffix) {
  std::vector<std::filesystem::path> out;
  if (!std::filesystem::is_directory(HidDir())) return out;
  for (const auto& entry : std::filesystem::directory_iterator(HidDir())) {
    const std::string name = entry.path().filename().string();
    if (name.size() >= suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      out.push_back(entry.path());
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

inline std::vector<uint8_t> LoadDescriptor(const std::string& name) {
  std::vector<uint8_t> bytes;
  std::string error;
  EXPECT_TRUE(LoadDescriptorFile((HidDir() / name).string(), bytes, error)) << error;
  return bytes;
}

inline HidDescriptor ParseShared(const std::string& name) {
  HidDescriptor descriptor;
  std::string error;
  EXPECT_TRUE(ParseHidDescriptor(LoadDescriptor(name), descriptor, error)) << name << ": " << error;
  return descriptor;
}

inline HidRecording LoadRecording(const std::string& name) {
  std::string text, error;
  HidRecording recording;
  EXPECT_TRUE(ReadTextFile((HidDir() / name).string(), text, error)) << error;
  EXPECT_TRUE(ParseHidRecording(text, recording, error)) << name << ": " << error;
  return recording;
}

}  // namespace posecast::input::testing
