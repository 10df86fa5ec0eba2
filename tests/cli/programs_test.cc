// The command lines of posecast, posecastd and posecast-view as users and scripts meet them:
// every command's --help (stdout, exit 0), usage errors (stderr, the status each command has
// always had: 1 for eval and inspect, 2 elsewhere), and values parsed as before.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "run_program.h"

namespace posecast::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;
using Args = std::vector<std::string>;

ProgramResult Posecast(const Args& args) { return RunProgram("posecast", args); }

TEST(PosecastCli, HelpListsEveryCommand) {
  for (const Args& args : {Args{"--help"}, Args{"-h"}, Args{"help"}}) {
    const ProgramResult r = Posecast(args);
    EXPECT_EQ(r.status, 0) << args[0];
    EXPECT_TRUE(r.err.empty()) << r.err;
    EXPECT_THAT(r.out, StartsWith("usage: posecast <command> [args]\n"));
    for (const char* line :
         {"  posecast inspect FILE|default\n",
          "  posecast eval FILE|default --clip NAME|INDEX --times T1,T2,... [--skin N] "
          "[--vertices]\n",
          "  posecast version\n", "  posecast graph check FILE|default [--rig PATH]\n",
          "  posecast graph show default\n", "  posecast graph run FILE|default --ticks N",
          "  posecast hid replay FILE", "  posecast hid list [--json]\n", "  posecast hid monitor",
          "  posecast take export TAKE --out clip.glb [--name NAME]\n",
          "  posecast take replay TAKE [--json]\n", "  posecast export-default OUT.glb\n",
          "  posecast demo [--out FILE.glb]\n",
          "  posecast watch HOST:PORT [--seconds S] [--encoding compact|raw] [--transport udp|tcp] "
          "[--udp-port P] [--json]\n",
          "  posecast set HOST:PORT ENTITY PARAM VALUE --token T\n",
          "  posecast fire HOST:PORT ENTITY TRIGGER --token T\n"}) {
      EXPECT_THAT(r.out, HasSubstr(line));
    }
  }
}

TEST(PosecastCli, EveryCommandHasHelp) {
  for (const Args& command :
       {Args{"inspect"}, Args{"eval"}, Args{"version"}, Args{"graph"}, Args{"graph", "check"},
        Args{"graph", "show"}, Args{"graph", "run"}, Args{"hid"}, Args{"hid", "replay"},
        Args{"hid", "list"}, Args{"hid", "monitor"}, Args{"take"}, Args{"take", "export"},
        Args{"take", "replay"}, Args{"export-default"}, Args{"demo"}, Args{"watch"}, Args{"set"},
        Args{"fire"}}) {
    Args args = command;
    args.push_back("--help");
    const ProgramResult r = Posecast(args);
    std::string name = "posecast";
    for (const std::string& word : command) name += " " + word;
    EXPECT_EQ(r.status, 0) << name;
    EXPECT_TRUE(r.err.empty()) << name << ": " << r.err;
    EXPECT_THAT(r.out, StartsWith("usage: " + name)) << r.out;
  }
  // A command's help names its flags.
  const ProgramResult eval = Posecast({"eval", "-h"});
  for (const char* flag : {"--clip NAME|INDEX", "--times T1,T2,...", "--skin N", "--vertices"}) {
    EXPECT_THAT(eval.out, HasSubstr(flag));
  }
  const ProgramResult watch = Posecast({"watch", "--help"});
  for (const char* flag :
       {"--seconds S", "--encoding compact|raw", "--transport udp|tcp", "--udp-port P", "--json"}) {
    EXPECT_THAT(watch.out, HasSubstr(flag));
  }
}

struct UsageCase {
  Args args;
  int status;
  std::string first_line;  // the start of the first stderr line
};

void ExpectUsageErrors(const std::string& program, const std::vector<UsageCase>& cases) {
  for (const UsageCase& c : cases) {
    const ProgramResult r = RunProgram(program, c.args);
    SCOPED_TRACE(program + " " + ::testing::PrintToString(c.args));
    EXPECT_EQ(r.status, c.status);
    EXPECT_TRUE(r.out.empty()) << r.out;
    EXPECT_THAT(r.FirstErrLine(), StartsWith(c.first_line)) << r.err;
    EXPECT_THAT(r.err, HasSubstr("\nusage: " + program));  // the synopsis follows
  }
}

TEST(PosecastCli, UsageErrorsKeepTheirExitStatus) {
  ExpectUsageErrors(
      "posecast",
      {
          {{}, 2, "posecast: expected a command: inspect, eval"},
          {{"nosuch"}, 2, "posecast: unknown command 'nosuch'"},
          {{"--version"}, 2, "posecast: unknown command '--version'"},
          {{"inspect"}, 1, "posecast inspect: FILE is required"},
          {{"inspect", "a", "b"}, 1, "posecast inspect: unexpected argument 'b'"},
          {{"eval"}, 1, "posecast eval: "},
          {{"eval", "default"}, 1, "posecast eval: --clip is required"},
          {{"eval", "default", "--clip", "0"}, 1, "posecast eval: --times is required"},
          {{"eval", "default", "--clip", "0", "--times"}, 1, "posecast eval: --times: "},
          {{"eval", "default", "--clip", "0", "--times", "0,abc"},
           1,
           "posecast eval: --times: 'abc' is not a finite number of seconds"},
          {{"eval", "default", "--clip", "0", "--times", "0", "--skin", "x"},
           1,
           "posecast eval: --skin: expected a skin index, got 'x'"},
          {{"eval", "default", "--clip", "0", "--times", "0", "--vertices=1"},
           1,
           "posecast eval: --vertices takes no value"},
          {{"eval", "default", "--clip", "0", "--times", "0", "--bogus"},
           1,
           "posecast eval: unexpected argument '--bogus'"},
          {{"eval", "default", "extra", "--clip", "0", "--times", "0"},
           1,
           "posecast eval: unexpected argument 'extra'"},
          {{"export-default"}, 2, "posecast export-default: OUT.glb is required"},
          {{"export-default", "a.glb", "b.glb"}, 2, "posecast export-default: unexpected argument"},
          {{"export-default", "-x"}, 2, "posecast export-default: unexpected argument '-x'"},
          {{"demo", "--bogus"}, 2, "posecast demo: unexpected argument '--bogus'"},
          {{"demo", "--out"}, 2, "posecast demo: --out"},
          {{"graph"}, 2, "posecast graph: expected a command: check, show, run"},
          {{"graph", "bogus"}, 2, "posecast graph: unknown subcommand 'bogus'"},
          {{"graph", "show"}, 2, "posecast graph show: NAME is required"},
          {{"graph", "show", "other"}, 2, "posecast graph show: expected default, got 'other'"},
          {{"graph", "check"}, 2, "posecast graph check: FILE is required"},
          {{"graph", "check", "default", "--rig"}, 2, "posecast graph check: --rig"},
          {{"graph", "run", "default"}, 2, "posecast graph run: --ticks is required"},
          {{"graph", "run", "default", "--ticks", "x"},
           2,
           "posecast graph run: --ticks: expected a count 0..100000000, got 'x'"},
          {{"graph", "run", "default", "--ticks", "2", "--snapshot-at", "-1"},
           2,
           "posecast graph run: --snapshot-at: expected a count"},
          {{"graph", "run", "default", "--ticks", "2", "--restore"},
           2,
           "posecast graph run: --restore requires --snapshot-at"},
          {{"hid"}, 2, "posecast hid: expected a command: replay, list, monitor"},
          {{"hid", "bogus"}, 2, "posecast hid: unknown subcommand 'bogus'"},
          {{"hid", "replay"}, 2, "posecast hid replay: FILE is required"},
          {{"hid", "replay", "--bogus"}, 2, "posecast hid replay: unexpected argument '--bogus'"},
          {{"hid", "list", "--bogus"}, 2, "posecast hid list: unexpected argument '--bogus'"},
          {{"hid", "monitor", "bad:selector:x:y", "--seconds", "0.1"},
           2,
           "posecast hid monitor: device selector 'bad:selector:x:y'"},
          {{"hid", "monitor", "--seconds", "x"}, 2, "posecast hid monitor: --seconds: expected"},
          {{"take"}, 2, "posecast take: expected a command: export, replay"},
          {{"take", "export", "x"}, 2, "posecast take export: --out is required"},
          {{"take", "replay", "x", "--bogus"}, 2, "posecast take replay: unexpected argument"},
          {{"watch"}, 2, "posecast watch: ADDRESS is required"},
          {{"watch", "nohostport"}, 2, "posecast watch: expected HOST:PORT, got 'nohostport'"},
          {{"watch", "127.0.0.1:1", "--seconds", "0"},
           2,
           "posecast watch: --seconds: expected a positive number, got '0'"},
          {{"watch", "127.0.0.1:1", "--encoding", "x"},
           2,
           "posecast watch: --encoding: expected compact or raw"},
          {{"watch", "127.0.0.1:1", "--transport", "x"},
           2,
           "posecast watch: --transport: expected udp or tcp"},
          {{"watch", "127.0.0.1:1", "--udp-port", "0"},
           2,
           "posecast watch: --udp-port: expected a count 1..65535, got '0'"},
          {{"watch", "127.0.0.1:1", "--bogus"}, 2, "posecast watch: unexpected argument '--bogus'"},
          {{"set", "127.0.0.1:1", "e", "p"}, 2, "posecast set: VALUE is required"},
          {{"set", "nohost", "e", "p", "1", "--token", "t"},
           2,
           "posecast set: expected HOST:PORT, got 'nohost'"},
          {{"set", "127.0.0.1:1", "e", "p", "1,2,3,4", "--token", "t"},
           2,
           "posecast set: expected a number, true/false, an enum name, x,y or x,y,z"},
          {{"set", "127.0.0.1:1", "e", "p", "1", "--token"}, 2, "posecast set: --token"},
          {{"fire", "127.0.0.1:1", "e", "t", "extra", "--token", "t"},
           2,
           "posecast fire: unexpected argument 'extra'"},
      });
}

// Past the command line, failures are the commands' own: exit 1 with the reason.
TEST(PosecastCli, ArgumentsReachTheCommands) {
  // Nothing listens on 127.0.0.1:1: each command got as far as connecting.
  for (const Args& args : {Args{"fire", "127.0.0.1:1", "demo", "wave", "--token", "t"},
                           Args{"set", "127.0.0.1:1", "demo", "speed", "-1.5", "--token", "t"},
                           Args{"set", "127.0.0.1:1", "inspect", "mode", "run"}}) {
    const ProgramResult r = Posecast(args);
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_THAT(r.err,
                StartsWith("posecast " + args[0] + ": refused: cannot connect to 127.0.0.1:1"));
  }
  const ProgramResult watch = Posecast({"watch", "127.0.0.1:1", "--seconds", "0.2", "--json"});
  EXPECT_EQ(watch.status, 1);
  EXPECT_THAT(watch.err, StartsWith("posecast watch: cannot connect to 127.0.0.1:1"));
  EXPECT_TRUE(watch.out.empty());

  const ProgramResult version = Posecast({"version", "extra"});
  EXPECT_EQ(version.status, 0);
  EXPECT_EQ(version.out, "posecast 0.1.0\n");
}

TEST(PosecastCli, ValuesParseAsBefore) {
  using Json = nlohmann::json;
  auto times = [](const ProgramResult& r) {
    EXPECT_EQ(r.status, 0) << r.err;
    std::vector<double> t;
    const Json j = Json::parse(r.out, nullptr, false);
    for (const Json& f : j.value("frames", Json::array())) t.push_back(f["t"].get<double>());
    return t;
  };
  // --times adds up over repeats; a value may start with '-'; --opt=value works.
  const std::vector<double> want = {-0.5, 0.25};
  EXPECT_EQ(
      times(Posecast({"eval", "default", "--clip", "0", "--times", "-0.5", "--times", "0.25"})),
      want);
  EXPECT_EQ(times(Posecast({"eval", "default", "--times=-0.5,0.25", "--clip=0", "--skin=0"})),
            want);
  // Any other repeated option keeps its last value.
  const ProgramResult clip =
      Posecast({"eval", "default", "--clip", "0", "--clip", "walk", "--times", "0"});
  ASSERT_EQ(clip.status, 0) << clip.err;
  EXPECT_EQ(Json::parse(clip.out)["clip"], "walk");

  const ProgramResult run =
      Posecast({"graph", "run", "default", "--ticks", "3", "--snapshot-at", "1", "--restore"});
  EXPECT_EQ(run.status, 0) << run.err;
  EXPECT_EQ(std::count(run.out.begin(), run.out.end(), '\n'), 3);
  const ProgramResult shown = Posecast({"graph", "show", "default"});
  EXPECT_EQ(shown.status, 0);
  EXPECT_THAT(shown.out, HasSubstr("[[layers]]"));
}

TEST(PosecastdCli, HelpNamesEveryFlagAndTheDefaultLimits) {
  for (const Args& args : {Args{"--help"}, Args{"-h"}}) {
    const ProgramResult r = RunProgram("posecastd", args);
    EXPECT_EQ(r.status, 0);
    EXPECT_TRUE(r.err.empty()) << r.err;
    EXPECT_THAT(r.out, StartsWith("usage: posecastd [--listen HOST:PORT]"));
    for (const char* flag :
         {"--listen HOST:PORT", "--metrics HOST:PORT", "--state-dir DIR", "--config FILE",
          "--for DURATION", "--http HOST:PORT", "--hid-replay FILE", "--hid-descriptor F",
          "--take-dir DIR", "--help"}) {
      EXPECT_THAT(r.out, HasSubstr(flag));
    }
    EXPECT_THAT(r.out, HasSubstr("256 clients"));
    EXPECT_THAT(r.out, HasSubstr("5 s handshake"));
    EXPECT_THAT(r.out, HasSubstr("(default 127.0.0.1:7430"));
  }
}

TEST(PosecastdCli, UsageErrorsExitTwo) {
  ExpectUsageErrors(
      "posecastd",
      {
          {{"--bogus"}, 2, "posecastd: unexpected argument '--bogus'"},
          {{"extra"}, 2, "posecastd: unexpected argument 'extra'"},
          {{"--listen"}, 2, "posecastd: --listen: "},
          {{"--listen", "nohost"}, 2, "posecastd: --listen: expected HOST:PORT, got 'nohost'"},
          {{"--metrics", "bad"}, 2, "posecastd: --metrics: expected HOST:PORT, got 'bad'"},
          {{"--http", "bad"}, 2, "posecastd: --http: expected HOST:PORT, got 'bad'"},
          {{"--for", "x"}, 2, "posecastd: --for: expected a duration such as 10s or 2m, got 'x'"},
      });
  const ProgramResult config = RunProgram("posecastd", {"--config", "/nonexistent/posecastd.toml"});
  EXPECT_EQ(config.status, 1);
  EXPECT_THAT(config.err, StartsWith("posecastd: /nonexistent/posecastd.toml: cannot read"));
}

TEST(PosecastdCli, RunsForTheGivenDuration) {
  const ProgramResult r = RunProgram("posecastd", {"--listen", "127.0.0.1:0", "--for", "300ms"});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.err, StartsWith("posecastd: listening on 127.0.0.1:"));
  EXPECT_THAT(r.err, HasSubstr("tick statistics: ticks="));
}

TEST(ViewCli, HelpNamesEveryFlag) {
  const ProgramResult r = RunProgram("posecast-view", {"--help"});
  EXPECT_EQ(r.status, 0);
  EXPECT_TRUE(r.err.empty()) << r.err;
  EXPECT_THAT(r.out, StartsWith("usage: posecast-view --connect HOST:PORT"));
  for (const char* flag : {"--connect HOST:PORT", "--size WxH", "--headless", "--frames N",
                           "--out DIR", "--hud", "--cache DIR", "--timeout S", "--help"}) {
    EXPECT_THAT(r.out, HasSubstr(flag));
  }
}

TEST(ViewCli, UsageErrorsExitTwo) {
  ExpectUsageErrors(
      "posecast-view",
      {
          {{}, 2, "posecast-view: --connect is required"},
          {{"--bogus"}, 2, "posecast-view: unexpected argument '--bogus'"},
          {{"--connect"}, 2, "posecast-view: --connect: "},
          {{"--connect", "nohost"},
           2,
           "posecast-view: --connect: expected HOST:PORT, got 'nohost'"},
          {{"--connect", "127.0.0.1:1", "--size", "0x10"},
           2,
           "posecast-view: --size: expected WxH (1..8192), got '0x10'"},
          {{"--connect", "127.0.0.1:1", "--frames", "0"}, 2, "posecast-view: --frames: expected"},
          {{"--connect", "127.0.0.1:1", "--timeout", "x"}, 2, "posecast-view: --timeout: expected"},
          {{"--connect", "127.0.0.1:1", "--headless", "--frames", "2"},
           2,
           "posecast-view: --headless needs --frames N and --out DIR"},
      });
}

}  // namespace
}  // namespace posecast::testing
