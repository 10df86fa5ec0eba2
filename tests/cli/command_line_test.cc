// cli::CommandLine's conventions, on a toy program built here: --help, usage errors and their
// statuses, values, and arguments that spell a command's name.
#include "client/cli/command_line.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "client/cli/values.h"

namespace posecast::cli {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

struct Result {
  int status = -1;
  std::string out, err;
};

// A program `toy` with `toy add NAME [--count N] [--loud]` (usage errors exit 3) and
// `toy group one|two`; `ran` records what ran with which values.
struct Toy {
  CommandLine cl{"toy", "a toy program", Usage{"toy", "usage: toy <command>"}};
  std::string name;
  int64_t count = 1;
  bool loud = false;
  std::vector<std::string> ran;

  Toy() {
    CLI::App& add =
        cl.Add(cl.app(), "add", "adds NAME", Usage{"toy add", "usage: toy add NAME", 3}, [this] {
          ran.push_back("add " + name + " " + std::to_string(count));
          return 0;
        });
    add.add_option("NAME", name, "a name")->required();
    AddCount(add, "--count", &count, 1, 99, "how many");
    add.add_flag("--loud", loud, "say it loud");
    CLI::App& group =
        cl.Add(cl.app(), "group", "two more", Usage{"toy group", "usage: toy group one|two"});
    cl.Add(group, "one", "the first", Usage{"toy group one", "usage: toy group one"}, [this] {
      ran.push_back("one");
      return 0;
    });
    cl.Add(group, "two", "the second", Usage{"toy group two", "usage: toy group two"},
           [this] { return cl.Fail(cl.selected(), "two is not ready"); });
  }

  Result Run(std::vector<std::string> args) {
    std::vector<const char*> argv = {"toy"};
    for (const std::string& a : args) argv.push_back(a.c_str());
    ::testing::internal::CaptureStdout();
    ::testing::internal::CaptureStderr();
    Result r;
    r.status = cl.Run(static_cast<int>(argv.size()), argv.data());
    r.out = ::testing::internal::GetCapturedStdout();
    r.err = ::testing::internal::GetCapturedStderr();
    return r;
  }
};

TEST(CommandLine, HelpGoesToStdoutAndExitsZero) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"--help"}, {"-h"}, {"add", "--help"}, {"group", "-h"}}) {
    Toy toy;
    const Result r = toy.Run(args);
    EXPECT_EQ(r.status, 0) << args[0];
    EXPECT_TRUE(r.err.empty()) << r.err;
    EXPECT_THAT(r.out, StartsWith("usage: toy"));
    EXPECT_TRUE(toy.ran.empty());
  }
  Toy toy;
  const Result root = toy.Run({"--help"});
  EXPECT_THAT(root.out, HasSubstr("a toy program"));
  EXPECT_THAT(root.out, HasSubstr("Commands:\n  toy add NAME\n  toy group one|two\n"));
  const Result add = toy.Run({"add", "--help"});
  EXPECT_THAT(add.out, StartsWith("usage: toy add NAME\n\nadds NAME\n"));
  EXPECT_THAT(add.out, HasSubstr("--count N"));
  EXPECT_THAT(add.out, HasSubstr("how many"));
  EXPECT_THAT(add.out, HasSubstr("--loud"));
}

TEST(CommandLine, UsageErrorsNameTheCommandAndExitWithItsStatus) {
  struct Case {
    std::vector<std::string> args;
    int status;
    std::string first_line;
  };
  const std::vector<Case> cases = {
      {{}, 2, "toy: expected a command: add, group"},
      {{"nosuch"}, 2, "toy: unknown command 'nosuch'"},
      {{"add"}, 3, "toy add: NAME is required"},
      {{"add", "x", "y"}, 3, "toy add: unexpected argument 'y'"},
      {{"add", "--bogus"},
       3,
       "toy add: unexpected argument '--bogus'"},  // before "NAME is required"
      {{"add", "x", "--count"}, 3, "toy add: --count: 1 required N missing"},
      {{"add", "x", "--count", "0x10"}, 3, "toy add: --count: expected a count 1..99, got '0x10'"},
      {{"add", "x", "--count", "100"}, 3, "toy add: --count: expected a count 1..99, got '100'"},
      {{"add", "x", "--loud=1"}, 3, "toy add: --loud takes no value"},
      {{"group"}, 2, "toy group: expected a command: one, two"},
      {{"group", "three"}, 2, "toy group: unknown subcommand 'three'"},
      {{"group", "two"}, 2, "toy group two: two is not ready"},
  };
  for (const Case& c : cases) {
    Toy toy;
    const Result r = toy.Run(c.args);
    SCOPED_TRACE(::testing::PrintToString(c.args));
    EXPECT_EQ(r.status, c.status);
    EXPECT_TRUE(r.out.empty()) << r.out;
    EXPECT_EQ(r.err.substr(0, r.err.find('\n')), c.first_line) << r.err;
    EXPECT_THAT(r.err, HasSubstr("\nusage: toy"));  // the synopsis follows
    EXPECT_TRUE(toy.ran.empty());
  }
}

TEST(CommandLine, ValuesAndTheLastOfARepeatedOption) {
  Toy toy;
  const Result r = toy.Run({"add", "--count", "4", "x", "--count=007", "--loud"});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(toy.loud);
  EXPECT_EQ(toy.ran, std::vector<std::string>({"add x 7"}));  // decimal, last one wins
}

// `posecast fire HOST demo wave`: a positional that spells a command's name is a positional.
TEST(CommandLine, APositionalSpellingACommandIsAPositional) {
  for (const char* name : {"group", "add", "one"}) {
    Toy toy;
    const Result r = toy.Run({"add", name});
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(toy.ran, std::vector<std::string>({std::string("add ") + name + " 1"}));
  }
  Toy toy;
  const Result r = toy.Run({"group", "one", "add"});
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, StartsWith("toy group one: unexpected argument 'add'"));
}

TEST(Values, ParseCountIsStrictDecimal) {
  int64_t v = -1;
  EXPECT_TRUE(ParseCount("0", 0, 10, &v));
  EXPECT_EQ(v, 0);
  EXPECT_TRUE(ParseCount("010", 0, 10, &v));
  EXPECT_EQ(v, 10);
  for (const char* bad :
       {"", "-1", "+1", "1e1", "0x1", " 1", "1 ", "11", "999999999999999999999"}) {
    EXPECT_FALSE(ParseCount(bad, 0, 10, &v)) << bad;
  }
  double d = 0;
  EXPECT_TRUE(ParseNumber("-0.25", &d));
  EXPECT_EQ(d, -0.25);
  for (const char* bad : {"", "x", "1x", "nan", "inf", "1e999"})
    EXPECT_FALSE(ParseNumber(bad, &d)) << bad;
}

}  // namespace
}  // namespace posecast::cli
