// `posecast hid replay` end to end: the JSON shape the issue fixes, one line per input report
// in file order, errors as lines, exit 0 whenever the file could be read.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tests/input/test_files.h"

namespace posecast::input {
namespace {

using nlohmann::json;

struct ToolRun {
  int status = -1;
  std::vector<json> lines;
  std::string out;
};

ToolRun Replay(const std::string& arguments) {
  const auto tool = ::posecast::testing::BinaryDir() / "server" / "posecast";
  const std::string command = tool.string() + " hid replay " + arguments + " 2>/dev/null";
  ToolRun run;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return run;
  char buffer[4096];
  size_t n;
  while ((n = fread(buffer, 1, sizeof buffer, pipe)) > 0) run.out.append(buffer, n);
  const int status = pclose(pipe);
  run.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  size_t start = 0;
  while (start < run.out.size()) {
    const size_t end = run.out.find('\n', start);
    const std::string line = run.out.substr(start, end - start);
    json parsed = json::parse(line, nullptr, false);
    EXPECT_FALSE(parsed.is_discarded()) << "not JSON: " << line;
    run.lines.push_back(parsed);
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return run;
}

std::string Shared(const std::string& name) { return (testing::HidDir() / name).string(); }

void ExpectShape(const json& line) {
  ASSERT_TRUE(line.contains("t"));
  if (line.contains("error")) {
    EXPECT_TRUE(line["error"].is_string());
    EXPECT_EQ(line.size(), 2u);
    return;
  }
  for (const char* key : {"report_id", "usages", "axes", "hats", "buttons"}) {
    EXPECT_TRUE(line.contains(key)) << key << " in " << line.dump();
  }
  EXPECT_EQ(line.size(), 6u);
  for (const auto& [name, value] : line["axes"].items()) {
    EXPECT_GE(value.get<double>(), -1.0) << name;
    EXPECT_LE(value.get<double>(), 1.0) << name;
    EXPECT_TRUE(line["usages"].contains(name)) << name;
  }
  for (const auto& [name, value] : line["hats"].items()) {
    EXPECT_TRUE(value.is_null() || (value.get<int>() >= 0 && value.get<int>() <= 7)) << name;
  }
}

TEST(ReplayCli, PdpRemoteHidRecord) {
  POSECAST_REQUIRE_SHARED("hid");
  const ToolRun run = Replay(Shared("pdp_ps4_media_remote_bt.hidrecord") + " --json");
  ASSERT_EQ(run.status, 0);
  ASSERT_EQ(run.lines.size(), 44u);
  for (const json& line : run.lines) ExpectShape(line);
  const json& share = run.lines[0];
  EXPECT_DOUBLE_EQ(share["t"].get<double>(), 0.0);
  EXPECT_EQ(share["report_id"], 1);
  EXPECT_EQ(share["usages"]["hat_switch"], 8);
  EXPECT_TRUE(share["hats"]["hat_switch"].is_null());
  EXPECT_EQ(share["buttons"], json::array({9}));
  EXPECT_DOUBLE_EQ(run.lines[1]["t"].get<double>(), 0.109914);
  EXPECT_EQ(run.lines[1]["buttons"], json::array());
  EXPECT_DOUBLE_EQ(run.lines[43]["t"].get<double>(), 122.233063);
  // "UP ARROW" is the 23rd report (after 11 press/release pairs).
  EXPECT_EQ(run.lines[22]["hats"]["hat_switch"], 0);
  // Vendor usages repeat: _2 ... _6.
  EXPECT_TRUE(share["usages"].contains("usage_ff00_0021_6"));
  EXPECT_FALSE(share["usages"].contains("usage_ff00_0021_7"));
}

TEST(ReplayCli, XboxSeriesNamesAndNullHat) {
  POSECAST_REQUIRE_SHARED("hid");
  const ToolRun run = Replay(Shared("xbox_series_bt_0b13.hidrecord") + " --json");
  ASSERT_EQ(run.status, 0);
  ASSERT_EQ(run.lines.size(), 6u);
  const json& first = run.lines[0];
  ExpectShape(first);
  EXPECT_EQ(first["usages"]["x"], 32491);
  EXPECT_EQ(first["usages"]["rz"], 32901);
  EXPECT_EQ(first["usages"]["brake"], 0);
  EXPECT_EQ(first["usages"]["record"], 0);
  EXPECT_EQ(first["usages"]["hat_switch"], 0);
  EXPECT_TRUE(first["hats"]["hat_switch"].is_null());
  EXPECT_NEAR(first["axes"]["x"].get<double>(), 2.0 * 32491 / 65535.0 - 1.0, 1e-7);
  EXPECT_DOUBLE_EQ(first["axes"]["brake"].get<double>(), -1.0);
  EXPECT_EQ(first["buttons"], json::array({12}));
  EXPECT_EQ(run.lines[2]["usages"]["record"], 1);
  EXPECT_EQ(run.lines[4]["buttons"], json::array({11}));
}

TEST(ReplayCli, EventsNeedADescriptor) {
  POSECAST_REQUIRE_SHARED("hid");
  const ToolRun bare = Replay(Shared("dualshock4_clone_usb.events") + " --json");
  EXPECT_EQ(bare.status, 0);
  ASSERT_EQ(bare.lines.size(), 24u);
  for (const json& line : bare.lines) {
    ExpectShape(line);
    EXPECT_TRUE(line.contains("error"));
  }
  const ToolRun run = Replay(Shared("dualshock4_clone_usb.events") + " --json --descriptor " +
                             Shared("dualshock4_usb.desc.hex"));
  EXPECT_EQ(run.status, 0);
  ASSERT_EQ(run.lines.size(), 24u);
  for (const json& line : run.lines) {
    ExpectShape(line);
    EXPECT_EQ(line["usages"]["x"], 128);
    EXPECT_EQ(line["usages"]["ry"], 0);
    EXPECT_TRUE(line["hats"]["hat_switch"].is_null());
  }
  EXPECT_DOUBLE_EQ(run.lines[1]["t"].get<double>(), 0.004);
}

TEST(ReplayCli, UsbTraces) {
  POSECAST_REQUIRE_SHARED("hid");
  const ToolRun x360 = Replay(Shared("xbox360_wired_usb.usbtrace.txt") + " --json");
  EXPECT_EQ(x360.status, 0);
  ASSERT_EQ(x360.lines.size(), 3u);  // status messages carry no input: no line
  for (const json& line : x360.lines) ExpectShape(line);
  EXPECT_TRUE(x360.lines[0]["t"].is_null());  // usbtrace files have no timestamps
  EXPECT_EQ(x360.lines[0]["report_id"], 0);
  EXPECT_EQ(x360.lines[0]["usages"]["x"], -4759);
  EXPECT_EQ(x360.lines[2]["usages"]["ry"], -558);
  EXPECT_EQ(x360.lines[0]["hats"], json::object());

  const ToolRun pro = Replay(Shared("switch_pro_usb.usbtrace.txt") + " --json");
  EXPECT_EQ(pro.status, 0);
  ASSERT_EQ(pro.lines.size(), 19u);  // 18 subcommand replies (input header) + one 0x30
  EXPECT_EQ(pro.lines[0]["report_id"], 0x21);
  EXPECT_EQ(pro.lines[0]["buttons"], json::array());
  const json& full = pro.lines[18];
  EXPECT_EQ(full["report_id"], 0x30);
  EXPECT_EQ(full["usages"]["x"], 2097);
  EXPECT_EQ(full["usages"]["rz"], 1971);

  const ToolRun gip = Replay(Shared("xbox_one_gip_usb.usbtrace.txt") + " --json");
  EXPECT_EQ(gip.status, 0);
  EXPECT_TRUE(gip.lines.empty());  // only the announce packet was captured
}

TEST(ReplayCli, BadReportsBecomeErrorLinesInOrder) {
  POSECAST_REQUIRE_SHARED("hid");
  std::string text;
  std::string error;
  ASSERT_TRUE(ReadTextFile(Shared("dualsense_bt.hidrecord"), text, error));
  text +=
      "E: 000001.000000 4 01 7d 7e 83\n"                      // truncated
      "E: 000002.000000 3 42 00 00\n"                         // unknown report ID
      "E: 000003.000000 10 01 00 ff 80 80 12 00 00 00 ff\n";  // right, button 1, Ry full
  const auto path = std::filesystem::temp_directory_path() / "posecast_replay_bad.hidrecord";
  std::ofstream(path) << text;
  const ToolRun run = Replay(path.string() + " --json");
  std::filesystem::remove(path);
  EXPECT_EQ(run.status, 0);
  ASSERT_EQ(run.lines.size(), 4u);
  for (const json& line : run.lines) ExpectShape(line);
  EXPECT_FALSE(run.lines[0].contains("error"));
  EXPECT_NE(run.lines[1]["error"].get<std::string>().find("truncated"), std::string::npos);
  EXPECT_DOUBLE_EQ(run.lines[1]["t"].get<double>(), 1.0);
  EXPECT_NE(run.lines[2]["error"].get<std::string>().find("0x42"), std::string::npos);
  const json& last = run.lines[3];
  EXPECT_EQ(last["hats"]["hat_switch"], 2);
  EXPECT_EQ(last["buttons"], json::array({1}));
  EXPECT_DOUBLE_EQ(last["axes"]["x"].get<double>(), -1.0);
  EXPECT_DOUBLE_EQ(last["axes"]["y"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(last["axes"]["ry"].get<double>(), 1.0);
}

TEST(ReplayCli, RealtimePrintsTheSameAndMissingFilesFail) {
  POSECAST_REQUIRE_SHARED("hid");
  const ToolRun fast = Replay(Shared("dualsense_usb.hidrecord") + " --json");
  const ToolRun paced = Replay(Shared("dualsense_usb.hidrecord") + " --json --realtime");
  EXPECT_EQ(paced.status, 0);
  EXPECT_EQ(fast.out, paced.out);
  EXPECT_NE(Replay("/nonexistent/file.hidrecord --json").status, 0);
  EXPECT_NE(Replay("").status, 0);
}

TEST(ReplayCli, TextOutputWithoutJson) {
  POSECAST_REQUIRE_SHARED("hid");
  const auto tool = ::posecast::testing::BinaryDir() / "server" / "posecast";
  FILE* pipe =
      popen((tool.string() + " hid replay " + Shared("dualsense_bt.hidrecord")).c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  char buffer[512] = {};
  ASSERT_NE(fgets(buffer, sizeof buffer, pipe), nullptr);
  pclose(pipe);
  EXPECT_NE(std::string(buffer).find("x=125"), std::string::npos) << buffer;
  EXPECT_NE(std::string(buffer).find("hat_switch:null"), std::string::npos) << buffer;
}

}  // namespace
}  // namespace posecast::input
