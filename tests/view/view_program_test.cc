// posecast-view as a program against a real posecastd subprocess: headless frames and their
// JSON, the uniform background without --hud, nothing-arrived exit, a daemon that vanishes,
// and a window smoke test under Xvfb.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "support/process.h"
#include "test_support.h"

namespace {

namespace fs = std::filesystem;
using posecast::testing::BinaryDir;

fs::path ViewExe() { return BinaryDir() / "client/posecast-view"; }

// A posecastd on 127.0.0.1 with a port the kernel picked (read from its log); ended with
// SIGTERM, its output checked for sanitizer reports (tests/support/process.h).
class Daemon {
 public:
  Daemon()
      : process_(std::make_unique<posecast::testing::DaemonProcess>(
            std::vector<std::string>{"--listen", "127.0.0.1:0", "--for", "60s"})) {
    port_ = process_->Port();
    EXPECT_NE(port_, 0) << process_->Log();
  }
  void Stop() { process_.reset(); }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }

 private:
  std::unique_ptr<posecast::testing::DaemonProcess> process_;
  uint16_t port_ = 0;
};

// A port nothing listens on: bound (so no one else gets it while the test runs) but never
// listening, so a connection to it is refused.
class ClosedPort {
 public:
  ClosedPort() : fd_(socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
    socklen_t len = sizeof addr;
    getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
  }
  ~ClosedPort() { close(fd_); }
  int port() const { return port_; }

 private:
  int fd_;
  int port_ = 0;
};

struct RunResult {
  int status = -1;
  std::string output;
};

RunResult Shell(const std::string& command) {
  RunResult r;
  std::FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return r;
  char buffer[4096];
  for (size_t got; (got = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) r.output.append(buffer, got);
  const int status = pclose(pipe);
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;
};

// Reads the PNGs posecast-view writes (8-bit RGB, filter 0 rows) and checks the header.
bool ReadPng(const fs::path& path, Image* image) {
  std::ifstream file(path, std::ios::binary);
  std::vector<uint8_t> png((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  if (png.size() < 33 || png[1] != 'P' || png[2] != 'N' || png[3] != 'G') return false;
  auto u32 = [&](size_t i) {
    return (uint32_t{png[i]} << 24) | (uint32_t{png[i + 1]} << 16) | (uint32_t{png[i + 2]} << 8) | png[i + 3];
  };
  std::vector<uint8_t> idat;
  for (size_t at = 8; at + 12 <= png.size();) {
    const uint32_t len = u32(at);
    const std::string type(png.begin() + static_cast<long>(at + 4), png.begin() + static_cast<long>(at + 8));
    if (type == "IHDR") {
      image->width = static_cast<int>(u32(at + 8));
      image->height = static_cast<int>(u32(at + 12));
      if (png[at + 16] != 8 || png[at + 17] != 2 || png[at + 20] != 0) return false;
    } else if (type == "IDAT") {
      idat.insert(idat.end(), png.begin() + static_cast<long>(at + 8), png.begin() + static_cast<long>(at + 8 + len));
    }
    at += 12 + len;
  }
  const size_t row = static_cast<size_t>(image->width) * 3;
  std::vector<uint8_t> raw((row + 1) * static_cast<size_t>(image->height));
  uLongf size = static_cast<uLongf>(raw.size());
  if (uncompress(raw.data(), &size, idat.data(), static_cast<uLong>(idat.size())) != Z_OK || size != raw.size()) {
    return false;
  }
  image->rgb.clear();
  for (int y = 0; y < image->height; ++y) {
    if (raw[static_cast<size_t>(y) * (row + 1)] != 0) return false;
    const auto begin = raw.begin() + static_cast<long>(static_cast<size_t>(y) * (row + 1) + 1);
    image->rgb.insert(image->rgb.end(), begin, begin + static_cast<long>(row));
  }
  return true;
}

// Pixels that differ from the top-left corner's colour, in rows [y0, y1).
int CountNonBackground(const Image& image, int y0, int y1) {
  int count = 0;
  for (int y = y0; y < y1; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const uint8_t* p = &image.rgb[static_cast<size_t>((y * image.width + x) * 3)];
      count += p[0] != image.rgb[0] || p[1] != image.rgb[1] || p[2] != image.rgb[2];
    }
  }
  return count;
}

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("posecast_view_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(dir);
  return dir;
}

TEST(ViewProgram, HeadlessWritesConsecutiveTicksWithJson) {
  Daemon daemon;
  const fs::path out = FreshDir("headless");
  const RunResult r = Shell(ViewExe().string() + " --connect " + daemon.address() + " --headless --frames 4 --out " +
                      out.string() + " --size 320x240 --cache " + (out / "cache").string());
  ASSERT_EQ(r.status, 0) << r.output;
  int64_t previous_tick = -1;
  for (int i = 0; i < 4; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%04d", i);
    Image image;
    ASSERT_TRUE(ReadPng(out / (std::string(name) + ".png"), &image)) << name;
    EXPECT_EQ(image.width, 320);
    EXPECT_EQ(image.height, 240);
    // Without --hud only the character is drawn: the top rows (where a HUD would go) and the
    // border are pure background, and the character covers a fair area.
    EXPECT_EQ(CountNonBackground(image, 0, 20), 0) << name;
    EXPECT_GT(CountNonBackground(image, 0, image.height), 2000) << name;
    std::ifstream file(out / (std::string(name) + ".json"));
    const nlohmann::json json = nlohmann::json::parse(file);
    EXPECT_EQ(json["view"].size(), 16u);
    EXPECT_EQ(json["proj"].size(), 16u);
    EXPECT_EQ(json["entities"], nlohmann::json::array({"demo"}));
    const int64_t tick = json["tick"].get<int64_t>();
    if (previous_tick >= 0) {
      EXPECT_EQ(tick, previous_tick + 1);
    }
    previous_tick = tick;
  }
  // The asset landed in the disk cache (by content hash).
  EXPECT_FALSE(fs::is_empty(out / "cache"));
  fs::remove_all(out);
}

TEST(ViewProgram, HudDrawsTextLine) {
  Daemon daemon;
  const fs::path out = FreshDir("hud");
  const RunResult r = Shell(ViewExe().string() + " --connect " + daemon.address() +
                      " --headless --frames 1 --hud --out " + out.string() + " --cache " + (out / "cache").string());
  ASSERT_EQ(r.status, 0) << r.output;
  Image image;
  ASSERT_TRUE(ReadPng(out / "frame_0000.png", &image));
  EXPECT_GT(CountNonBackground(image, 0, 20), 50);
  fs::remove_all(out);
}

TEST(ViewProgram, ExitsOneWhenNothingArrives) {
  const fs::path out = FreshDir("nothing");
  const ClosedPort closed;
  const RunResult r =
      Shell(ViewExe().string() + " --connect 127.0.0.1:" + std::to_string(closed.port()) +
            " --headless --frames 2 --timeout 1 --out " + out.string());
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("nothing to render"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "frame_0000.png"));
  fs::remove_all(out);
}

TEST(ViewProgram, DaemonThatVanishesKeepsLastPoseAndExitsCleanly) {
  auto daemon = std::make_unique<Daemon>();
  const fs::path out = FreshDir("vanish");
  const std::string command = ViewExe().string() + " --connect " + daemon->address() +
                              " --headless --frames 90 --size 160x120 --out " + out.string() +
                              " --cache " + (out / "cache").string();
  std::FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  for (int i = 0; i < 200 && !fs::exists(out / "frame_0002.json"); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  daemon->Stop();
  std::string output;
  char buffer[4096];
  for (size_t got; (got = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) output.append(buffer, got);
  const int status = pclose(pipe);
  ASSERT_TRUE(WIFEXITED(status)) << output;
  EXPECT_EQ(WEXITSTATUS(status), 0) << output;
  Image last;
  ASSERT_TRUE(ReadPng(out / "frame_0089.png", &last)) << output;
  EXPECT_GT(CountNonBackground(last, 0, last.height), 200) << "last good pose still drawn";
  fs::remove_all(out);
}

TEST(ViewProgram, WindowSmokeUnderXvfb) {
  if (Shell("command -v xvfb-run").status != 0) {
    if (posecast::testing::RunningInCi()) FAIL() << "xvfb-run missing under CI";
    GTEST_SKIP() << "xvfb-run not installed (Debian xvfb + xauth)";
  }
  Daemon daemon;
  const RunResult r = Shell("xvfb-run -a " + ViewExe().string() + " --connect " + daemon.address() +
                      " --frames 20 --hud --size 320x240 --cache " + FreshDir("window").string());
  EXPECT_EQ(r.status, 0) << r.output;
  fs::remove_all(FreshDir("window"));
}

}  // namespace
