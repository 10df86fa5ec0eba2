// The real device backends and the commands that show them, on whatever this machine has: the
// hidapi (hidraw) and libusb sources come up (or say why not) and enumerate — zero game
// controllers is a valid answer here, and every device listed carries a path and its backend —
// and `posecast hid list` / `posecast hid monitor` run on them, say when nothing is found, keep
// their output shape, and refuse bad arguments with a usage error (exit 2).
#include <gtest/gtest.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "server/input/device_source.h"
#include "support/process.h"

namespace posecast {
namespace {

using testing::PosecastBinary;
using testing::RunProgram;

// Game controllers the two backends see now (each once; a device may show on both).
size_t CheckBackend(std::unique_ptr<input::DeviceSource> source, const std::string& why,
                    const std::string& backend) {
  if (source == nullptr) {
    // No USB in a container is an answer too, but it must say why.
    EXPECT_FALSE(why.empty()) << backend << " failed without a reason";
    return 0;
  }
  const std::vector<input::DeviceInfo> first = source->Enumerate();
  const std::vector<input::DeviceInfo> again = source->Enumerate();
  EXPECT_EQ(first.size(), again.size()) << backend << ": enumeration is not stable";
  for (const input::DeviceInfo& d : first) {
    EXPECT_FALSE(d.path.empty()) << backend;
    EXPECT_EQ(d.backend, backend);
  }
  std::printf("[hid] %s: %zu game controllers\n", backend.c_str(), first.size());
  return first.size();
}

TEST(HidBackends, HidapiAndLibusbEnumerateGameControllers) {
  std::string why;
  const size_t hid = CheckBackend(input::MakeHidapiSource(why), why, "hidraw");
  why.clear();
  const size_t usb = CheckBackend(input::MakeLibusbSource(why), why, "libusb");
  // Twice in one process: the libraries' global state survives a second source.
  why.clear();
  EXPECT_EQ(CheckBackend(input::MakeHidapiSource(why), why, "hidraw"), hid);
  why.clear();
  EXPECT_EQ(CheckBackend(input::MakeLibusbSource(why), why, "libusb"), usb);
}

size_t Lines(const std::string& text) {
  size_t n = 0;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) n += !line.empty();
  return n;
}

TEST(HidCli, ListShowsEveryControllerOrSaysThereIsNone) {
  std::string why;
  size_t devices = 0;
  if (auto s = input::MakeHidapiSource(why)) devices += s->Enumerate().size();
  if (auto s = input::MakeLibusbSource(why)) devices += s->Enumerate().size();

  const testing::ProgramResult text = RunProgram(PosecastBinary(), {"hid", "list"});
  ASSERT_EQ(text.status, 0) << text.err;
  EXPECT_EQ(Lines(text.out), devices) << text.out;
  if (devices == 0) {
    EXPECT_NE(text.err.find("no game controllers found"), std::string::npos) << text.err;
  }
  const testing::ProgramResult json = RunProgram(PosecastBinary(), {"hid", "list", "--json"});
  ASSERT_EQ(json.status, 0) << json.err;
  EXPECT_EQ(Lines(json.out), devices) << json.out;
  std::istringstream in(json.out);
  for (std::string line; std::getline(in, line);) {
    const nlohmann::json j = nlohmann::json::parse(line);
    for (const char* key :
         {"path", "vid", "pid", "bus", "backend", "decoder", "serial", "product"}) {
      EXPECT_TRUE(j.contains(key)) << key << " in " << line;
    }
  }
  const testing::ProgramResult bad = RunProgram(PosecastBinary(), {"hid", "list", "--bogus"});
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("--bogus"), std::string::npos) << bad.err;
}

TEST(HidCli, MonitorWatchesForItsSecondsAndStops) {
  const auto start = std::chrono::steady_clock::now();
  const testing::ProgramResult r = RunProgram(
      PosecastBinary(), {"hid", "monitor", "--seconds", "1"}, testing::GenerousMs(30000));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_FALSE(r.timed_out) << "hid monitor --seconds 1 did not stop";
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_GE(seconds, 1.0);
  EXPECT_NE(r.err.find("monitoring "), std::string::npos) << r.err;
  // Whatever it printed is a connection change or a state line; with no controller, nothing.
  std::istringstream in(r.out);
  for (std::string line; std::getline(in, line);) {
    const bool known = line.rfind("connected ", 0) == 0 || line.rfind("disconnected", 0) == 0 ||
                       line.find("pressed=[") != std::string::npos;
    EXPECT_TRUE(known) << line;
  }
  // A selector naming a vendor:product pad that is not here: still a clean, timed run.
  const testing::ProgramResult absent =
      RunProgram(PosecastBinary(), {"hid", "monitor", "ffff:fffe", "--seconds", "0.3"},
                 testing::GenerousMs(30000));
  EXPECT_EQ(absent.status, 0) << absent.err;
  EXPECT_NE(absent.err.find("monitoring "), std::string::npos) << absent.err;
  const testing::ProgramResult bad =
      RunProgram(PosecastBinary(), {"hid", "monitor", "not:a:pad:x"});
  EXPECT_EQ(bad.status, 2) << bad.err;
  EXPECT_NE(bad.err.find("usage"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace posecast
