#include "command.h"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "progress.h"

namespace mpdm::cli {
namespace {

::testing::AssertionResult Contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << part << "' not found in:\n" << text;
}

::testing::AssertionResult BeginsWith(const std::string& text, const std::string& prefix) {
  if (text.rfind(prefix, 0) == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "does not start with '" << prefix << "':\n" << text;
}

struct Result {
  int code = -1;
  std::string out;
  std::string err;
};

Result RunCli(const Registry& registry, std::vector<std::string> args) {
  args.insert(args.begin(), "mpdm");
  std::vector<const char*> argv;
  for (const std::string& a : args) argv.push_back(a.c_str());
  argv.push_back(nullptr);
  Result result;
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  result.code = registry.Run(static_cast<int>(args.size()), argv.data());
  result.err = testing::internal::GetCapturedStderr();
  result.out = testing::internal::GetCapturedStdout();
  return result;
}

std::size_t CountLines(const std::string& text) {
  std::size_t n = 0;
  for (char c : text) n += c == '\n' ? 1 : 0;
  return n;
}

// Helpers instead of designated initializers (g++ 12 warns about the omitted members under
// -Wextra).
OptionSpec Opt(std::string name, std::string value_name, std::string help,
               std::string default_value = "", bool repeatable = false) {
  OptionSpec o;
  o.name = std::move(name);
  o.value_name = std::move(value_name);
  o.help = std::move(help);
  o.default_value = std::move(default_value);
  o.repeatable = repeatable;
  return o;
}

CommandSpec Cmd(std::vector<std::string> path, std::string summary,
                std::function<int(const ParsedArgs&)> run, std::string positional_name = "",
                int min_positional = 0, int max_positional = 0,
                std::vector<OptionSpec> options = {}, std::string description = "") {
  CommandSpec c;
  c.path = std::move(path);
  c.summary = std::move(summary);
  c.description = std::move(description);
  c.positional_name = std::move(positional_name);
  c.min_positional = min_positional;
  c.max_positional = max_positional;
  c.options = std::move(options);
  c.run = std::move(run);
  return c;
}

// A registry of dummy commands that record what they were called with.
class CommandTest : public ::testing::Test {
 protected:
  void SetUp() override {
    registry_.Add(Cmd(
        {"recording", "info"}, "Show what a recording holds.",
        [this](const ParsedArgs& args) { return Record("info", args); }, "FILE...", 1, -1,
        {Opt("--json", "", "print JSON"),
         Opt("--out", "PATH", "write the result here", "info.json"),
         Opt("--tag", "TAG", "a tag", "", /*repeatable=*/true), Opt("--seed", "N", "random seed"),
         Opt("--dt", "S", "time step")},
        "Reads each FILE and prints its vehicles and lanes."));
    registry_.Add(Cmd({"recording", "info", "deep"}, "A deeper command.",
                      [this](const ParsedArgs& args) { return Record("deep", args); }));
    registry_.Add(Cmd(
        {"recording", "convert"}, "Convert a recording.",
        [this](const ParsedArgs& args) { return Record("convert", args); }, "IN OUT", 2, 2));
    registry_.Add(Cmd({"status"}, "Print the status.",
                      [this](const ParsedArgs& args) { return Record("status", args); }));
    registry_.Add(Cmd({"fail"}, "Always throws.", [](const ParsedArgs&) -> int {
      throw std::runtime_error("cannot read 'x.csv':\nline 3: bad field\n");
    }));
    registry_.Add(Cmd({"code"}, "Returns 7.",
                      [this](const ParsedArgs& args) {
                        Record("code", args);
                        last_seed_ = args.Has("--seed") ? args.GetInt("--seed") : -1;
                        last_dt_ = args.GetDouble("--dt");
                        return 7;
                      },
                      "", 0, 0, {Opt("--seed", "N", "seed"), Opt("--dt", "S", "step", "0.1")}));
  }

  int Record(const std::string& name, const ParsedArgs& args) {
    called_.push_back(name);
    positional_ = args.positional();
    if (name == "info") {
      json_ = args.Has("--json");
      out_ = args.Get("--out");
      tags_ = args.GetAll("--tag");
    }
    return 0;
  }

  Registry registry_;
  std::vector<std::string> called_;
  std::vector<std::string> positional_;
  bool json_ = false;
  std::string out_;
  std::vector<std::string> tags_;
  long last_seed_ = 0;
  double last_dt_ = 0;
};

TEST_F(CommandTest, DispatchesToTheLongestPath) {
  Result r = RunCli(registry_, {"recording", "info", "a.csv", "b.csv"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(called_, (std::vector<std::string>{"info"}));
  EXPECT_EQ(positional_, (std::vector<std::string>{"a.csv", "b.csv"}));
  EXPECT_FALSE(json_);
  EXPECT_EQ(out_, "info.json");  // the default
  EXPECT_TRUE(tags_.empty());

  called_.clear();
  r = RunCli(registry_, {"recording", "info", "deep"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(called_, (std::vector<std::string>{"deep"}));
}

TEST_F(CommandTest, CommandReturnValueIsPassedThrough) {
  const Result r = RunCli(registry_, {"code"});
  EXPECT_EQ(r.code, 7);
  EXPECT_EQ(called_, (std::vector<std::string>{"code"}));
  EXPECT_DOUBLE_EQ(last_dt_, 0.1);
  EXPECT_EQ(last_seed_, -1);
}

TEST_F(CommandTest, OptionsBeforeAndAfterPositionals) {
  const Result r =
      RunCli(registry_, {"recording", "info", "--json", "a.csv", "--out", "o.json", "b.csv"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(json_);
  EXPECT_EQ(out_, "o.json");
  EXPECT_EQ(positional_, (std::vector<std::string>{"a.csv", "b.csv"}));
}

TEST_F(CommandTest, EqualsFormOfAValue) {
  const Result r = RunCli(registry_, {"recording", "info", "--out=x=y.json", "a.csv"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(out_, "x=y.json");
}

TEST_F(CommandTest, RepeatableOption) {
  const Result r =
      RunCli(registry_, {"recording", "info", "--tag", "a", "f", "--tag=b", "--tag", "c"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(tags_, (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(positional_, (std::vector<std::string>{"f"}));
}

TEST_F(CommandTest, DoubleDashEndsOptions) {
  const Result r = RunCli(registry_, {"recording", "info", "--", "--json", "-x", "--help"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(json_);
  EXPECT_EQ(positional_, (std::vector<std::string>{"--json", "-x", "--help"}));
}

TEST_F(CommandTest, DashAndNegativeNumbersArePositionals) {
  const Result r = RunCli(registry_, {"recording", "info", "-", "-5", "--seed", "-3"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(positional_, (std::vector<std::string>{"-", "-5"}));
}

TEST_F(CommandTest, NonRepeatableOptionTwiceIsAUsageError) {
  const Result r = RunCli(registry_, {"recording", "info", "--out", "a", "--out=b", "f"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(called_.empty());
  EXPECT_TRUE(Contains(r.err, "mpdm: error: option --out given more than once\n"));
  EXPECT_TRUE(Contains(r.err, "see 'mpdm recording info --help'\n"));
}

TEST_F(CommandTest, FlagWithValueIsAUsageError) {
  const Result r = RunCli(registry_, {"recording", "info", "--json=yes", "f"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(Contains(r.err, "option --json takes no value"));
}

TEST_F(CommandTest, UnknownOption) {
  const Result r = RunCli(registry_, {"recording", "info", "f", "--x"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(called_.empty());
  EXPECT_EQ(r.err,
            "mpdm: error: unknown option '--x' for 'mpdm recording info'\n"
            "see 'mpdm recording info --help'\n");
  EXPECT_TRUE(r.out.empty());
}

TEST_F(CommandTest, UnknownOptionSuggestsACloseOne) {
  const Result r = RunCli(registry_, {"recording", "info", "f", "--jsno=1"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(Contains(r.err,
                       "unknown option '--jsno' for 'mpdm recording info' (did you mean "
                       "'--json'?)"));
}

TEST_F(CommandTest, MissingValue) {
  Result r = RunCli(registry_, {"recording", "info", "f", "--out"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(Contains(r.err, "mpdm: error: option --out requires a value (PATH)\n"));
  // A following long option is not taken as the value.
  r = RunCli(registry_, {"recording", "info", "f", "--out", "--json"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(Contains(r.err, "option --out requires a value"));
  EXPECT_TRUE(called_.empty());
}

TEST_F(CommandTest, TooFewPositionals) {
  const Result r = RunCli(registry_, {"recording", "info", "--json"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(Contains(r.err, "mpdm: error: missing FILE... (expected at least 1, got 0)\n"));
  EXPECT_TRUE(Contains(r.err, "see 'mpdm recording info --help'"));
  EXPECT_TRUE(called_.empty());
}

TEST_F(CommandTest, TooManyPositionals) {
  Result r = RunCli(registry_, {"recording", "convert", "a", "b", "c"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(Contains(r.err,
                       "mpdm: error: too many IN OUT arguments (expected exactly 2, got 3; "
                       "first extra: 'c')\n"));
  r = RunCli(registry_, {"status", "extra"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(Contains(r.err,
                       "unexpected argument 'extra': 'mpdm status' takes no positional "
                       "arguments"));
  // Optional and bounded positionals.
  registry_.Add(Cmd(
      {"range"}, "", [](const ParsedArgs&) { return 0; }, "N", 1, 3));
  r = RunCli(registry_, {"range"});
  EXPECT_TRUE(Contains(r.err, "missing N (expected 1 to 3, got 0)"));
  r = RunCli(registry_, {"range", "1", "2", "3"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(called_.empty());
}

TEST_F(CommandTest, GetIntAndGetDouble) {
  Result r = RunCli(registry_, {"code", "--seed", "42", "--dt=-2.5e-1"});
  EXPECT_EQ(r.code, 7) << r.err;
  EXPECT_EQ(last_seed_, 42);
  EXPECT_DOUBLE_EQ(last_dt_, -0.25);
  r = RunCli(registry_, {"code", "--seed=+5"});
  EXPECT_EQ(r.code, 7) << r.err;
  EXPECT_EQ(last_seed_, 5);
}

TEST_F(CommandTest, GetIntErrors) {
  for (const std::string bad : {"abc", "12x", "", "1.5", " 3", "0x10", "--5"}) {
    const Result r = RunCli(registry_, {"code", "--seed=" + bad});
    EXPECT_EQ(r.code, 2) << bad;
    EXPECT_TRUE(Contains(r.err, "mpdm: error: option --seed: '" + bad + "' is not")) << bad;
    EXPECT_TRUE(Contains(r.err, "see 'mpdm code --help'")) << bad;
  }
  const Result big = RunCli(registry_, {"code", "--seed=99999999999999999999999"});
  EXPECT_EQ(big.code, 2);
  EXPECT_TRUE(Contains(big.err, "option --seed: '99999999999999999999999' is out of range"));
  const Result r = RunCli(registry_, {"code", "--seed", "abc"});
  EXPECT_EQ(r.err,
            "mpdm: error: option --seed: 'abc' is not an integer\n"
            "see 'mpdm code --help'\n");
}

TEST_F(CommandTest, GetDoubleErrors) {
  for (const std::string bad : {"abc", "1.0s", "", "nan", "inf", "-inf", "0x10", "1,5"}) {
    const Result r = RunCli(registry_, {"code", "--dt=" + bad});
    EXPECT_EQ(r.code, 2) << bad;
    EXPECT_TRUE(Contains(r.err, "mpdm: error: option --dt: '" + bad + "' is not")) << bad;
  }
  Result r = RunCli(registry_, {"code", "--dt", "inf"});
  EXPECT_TRUE(Contains(r.err, "option --dt: 'inf' is not a finite number"));
  r = RunCli(registry_, {"code", "--dt", "1e999"});
  EXPECT_TRUE(Contains(r.err, "option --dt: '1e999' is out of range"));
}

TEST_F(CommandTest, ExceptionFromACommandGivesExit1AndOneLine) {
  const Result r = RunCli(registry_, {"fail"});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, "mpdm: error: cannot read 'x.csv': line 3: bad field\n");
  EXPECT_EQ(CountLines(r.err), 1u);
}

TEST_F(CommandTest, CommandHelp) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"recording", "info", "--help"},
        std::vector<std::string>{"recording", "info", "-h"},
        std::vector<std::string>{"recording", "info", "--bogus", "--help"},
        std::vector<std::string>{"help", "recording", "info"},
        std::vector<std::string>{"--help", "recording", "info"}}) {
    const Result r = RunCli(registry_, args);
    EXPECT_EQ(r.code, 0) << testing::PrintToString(args);
    EXPECT_TRUE(r.err.empty());
    EXPECT_TRUE(BeginsWith(r.out, "usage: mpdm recording info [options] FILE...\n"));
    EXPECT_TRUE(Contains(r.out, "Show what a recording holds."));
    EXPECT_TRUE(Contains(r.out, "Reads each FILE and prints its vehicles and lanes."));
    EXPECT_TRUE(Contains(r.out, "options:"));
  }
  EXPECT_TRUE(called_.empty());
}

TEST_F(CommandTest, HelpOptionsTableIsAligned) {
  const Result r = RunCli(registry_, {"recording", "info", "--help"});
  // The widest first column is "--out PATH" / "--tag TAG " / "-h, --help" (10 characters).
  EXPECT_TRUE(Contains(r.out, "\n  --json      print JSON\n"));
  EXPECT_TRUE(Contains(r.out, "\n  --out PATH  write the result here (default: info.json)\n"));
  EXPECT_TRUE(Contains(r.out, "\n  --tag TAG   a tag (repeatable)\n"));
  EXPECT_TRUE(Contains(r.out, "\n  -h, --help  show this help and exit\n"));
  // The subcommand below the command is listed too.
  EXPECT_TRUE(Contains(r.out, "commands:\n  deep  A deeper command.\n"));
}

TEST_F(CommandTest, OptionalPositionalsInUsage) {
  const Result r = RunCli(registry_, {"status", "--help"});
  EXPECT_EQ(r.code, 0);
  EXPECT_TRUE(BeginsWith(r.out, "usage: mpdm status [options]\n"));
}

TEST_F(CommandTest, GroupListsItsSubcommands) {
  Result r = RunCli(registry_, {"recording"});
  EXPECT_EQ(r.code, 1);  // like bare `git`: help on stdout, status 1
  EXPECT_TRUE(BeginsWith(r.out, "usage: mpdm recording <command> [<args>]\n"));
  EXPECT_TRUE(Contains(r.out, "  info       Show what a recording holds.\n"));
  EXPECT_TRUE(Contains(r.out, "  info deep  A deeper command.\n"));
  EXPECT_TRUE(Contains(r.out, "  convert    Convert a recording.\n"));
  EXPECT_FALSE(Contains(r.out, "status"));
  EXPECT_TRUE(called_.empty());

  r = RunCli(registry_, {"recording", "--help"});
  EXPECT_EQ(r.code, 0);
  EXPECT_TRUE(Contains(r.out, "convert    Convert a recording."));
  r = RunCli(registry_, {"help", "recording"});
  EXPECT_EQ(r.code, 0);
  EXPECT_TRUE(Contains(r.out, "convert    Convert a recording."));
}

TEST_F(CommandTest, TopLevelHelp) {
  for (const std::string flag : {"--help", "-h", "help"}) {
    const Result r = RunCli(registry_, {flag});
    EXPECT_EQ(r.code, 0) << flag;
    EXPECT_TRUE(r.err.empty());
    EXPECT_TRUE(BeginsWith(r.out, "usage: mpdm [--version] [--help] <command> [<args>]\n"));
    // The widest first column is "recording info deep" (19 characters).
    EXPECT_TRUE(Contains(r.out, "\n  recording info" + std::string(19 - 14 + 2, ' ') +
                                    "Show what a recording holds.\n"));
    EXPECT_TRUE(
        Contains(r.out, "\n  status" + std::string(19 - 6 + 2, ' ') + "Print the status.\n"));
  }
}

TEST_F(CommandTest, BareMpdmPrintsHelpAndExits1) {
  const Result r = RunCli(registry_, {});
  EXPECT_EQ(r.code, 1);
  EXPECT_TRUE(BeginsWith(r.out, "usage: mpdm "));
  EXPECT_TRUE(Contains(r.out, "exits with\nstatus 1"));
  EXPECT_TRUE(r.err.empty());
}

TEST_F(CommandTest, Version) {
  const Result r = RunCli(registry_, {"--version"});
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(r.out, "mpdm 0.1.0\n");
}

TEST_F(CommandTest, UnknownCommandWithSuggestion) {
  Result r = RunCli(registry_, {"recodring", "info"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err,
            "mpdm: error: unknown command 'recodring'\n"
            "did you mean 'recording'?\n"
            "see 'mpdm --help'\n");
  EXPECT_TRUE(r.out.empty());

  r = RunCli(registry_, {"recording", "inof", "f"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err,
            "mpdm: error: unknown command 'recording inof'\n"
            "did you mean 'recording info'?\n"
            "see 'mpdm recording --help'\n");

  // A command's last word is suggested from the top.
  r = RunCli(registry_, {"convert"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(Contains(r.err, "did you mean 'recording convert'?\n"));

  r = RunCli(registry_, {"help", "statuss"});
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(Contains(r.err, "unknown command 'statuss'\ndid you mean 'status'?\n"));
  EXPECT_TRUE(called_.empty());
}

TEST_F(CommandTest, UnknownCommandWithoutSuggestion) {
  const Result r = RunCli(registry_, {"foo"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "mpdm: error: unknown command 'foo'\nsee 'mpdm --help'\n");
}

TEST_F(CommandTest, UnknownTopLevelOption) {
  const Result r = RunCli(registry_, {"--verbose", "status"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "mpdm: error: unknown option '--verbose' for 'mpdm'\nsee 'mpdm --help'\n");
}

TEST(RegistryTest, RejectsDuplicatesAndBadSpecs) {
  Registry registry;
  const auto run = [](const ParsedArgs&) { return 0; };
  registry.Add(Cmd({"a", "b"}, "", run));
  EXPECT_THROW(registry.Add(Cmd({"a", "b"}, "", run)), std::logic_error);
  EXPECT_NO_THROW(registry.Add(Cmd({"a"}, "", run)));
  EXPECT_THROW(registry.Add(Cmd({}, "", run)), std::logic_error);
  EXPECT_THROW(registry.Add(Cmd({"help"}, "", run)), std::logic_error);
  EXPECT_THROW(registry.Add(Cmd({"-c"}, "", run)), std::logic_error);
  EXPECT_THROW(registry.Add(Cmd({"c"}, "", nullptr)), std::logic_error);
  EXPECT_THROW(
      registry.Add(Cmd({"d"}, "", run, "", 0, 0, {Opt("--x", "", ""), Opt("--x", "", "")})),
      std::logic_error);
  EXPECT_THROW(registry.Add(Cmd({"e"}, "", run, "", 0, 0, {Opt("--help", "", "")})),
               std::logic_error);
  EXPECT_THROW(registry.Add(Cmd({"e"}, "", run, "", 0, 0, {Opt("x", "", "")})), std::logic_error);
  EXPECT_THROW(registry.Add(Cmd({"f"}, "", run, "N", 2, 1)), std::logic_error);
}

TEST(ParsedArgsTest, GetWithoutDefaultIsAUsageError) {
  const std::vector<OptionSpec> specs = {Opt("--in", "FILE", ""), Opt("--n", "N", "", "3")};
  ParsedArgs args;
  args.SetDefaults(&specs);
  EXPECT_FALSE(args.Has("--in"));
  EXPECT_THROW(args.Get("--in"), UsageError);
  EXPECT_EQ(args.Get("--n"), "3");
  EXPECT_EQ(args.GetInt("--n"), 3);
  EXPECT_EQ(args.GetAll("--n"), (std::vector<std::string>{"3"}));
  EXPECT_TRUE(args.GetAll("--in").empty());
  args.Add("--in", "x");
  EXPECT_TRUE(args.Has("--in"));
  EXPECT_EQ(args.Get("--in"), "x");
  // An undeclared name is a programming error, not a usage error.
  EXPECT_THROW(args.Get("--typo"), std::logic_error);
  try {
    args.GetDouble("--in");
    FAIL() << "no exception";
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "option --in: 'x' is not a number");
  }
}

// --- Progress --------------------------------------------------------------------------------

std::string ReadAll(std::FILE* file) {
  std::fflush(file);
  std::rewind(file);
  std::string text;
  char buffer[512];
  std::size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof(buffer), file)) > 0) text.append(buffer, n);
  return text;
}

TEST(ProgressTest, PlainModeWritesLinesWithTheCounts) {
  std::FILE* file = std::tmpfile();
  ASSERT_NE(file, nullptr);
  {
    Progress progress("reading", 10000, "rows", file, /*plain_interval_s=*/0.0);
    progress.Update(4500, "file 2/3");
    progress.Finish();
    progress.Finish();  // idempotent
  }                     // the destructor does not print again
  const std::string text = ReadAll(file);
  std::fclose(file);
  ASSERT_EQ(CountLines(text), 2u) << text;
  EXPECT_TRUE(BeginsWith(text, "reading: 4500/10000 rows (45%)"));
  const std::string second = text.substr(text.find('\n') + 1);
  EXPECT_TRUE(BeginsWith(second, "reading: 4500/10000 rows (45%)"));
  EXPECT_TRUE(Contains(second, ", done in "));
  EXPECT_TRUE(Contains(second, "file 2/3\n"));
  EXPECT_FALSE(Contains(text, "\r"));
}

TEST(ProgressTest, PlainModeRespectsTheInterval) {
  std::FILE* file = std::tmpfile();
  ASSERT_NE(file, nullptr);
  {
    Progress progress("sim", 0, "steps", file, /*plain_interval_s=*/3600.0);
    progress.Update(10);
    progress.Update(20);
    progress.Update(30, "loss 0.41");
  }  // the destructor finishes
  const std::string text = ReadAll(file);
  std::fclose(file);
  ASSERT_EQ(CountLines(text), 1u) << text;
  EXPECT_TRUE(BeginsWith(text, "sim: 30 steps, "));
  EXPECT_TRUE(Contains(text, "done in"));
  EXPECT_TRUE(Contains(text, ", loss 0.41\n"));
  EXPECT_FALSE(Contains(text, "%"));  // unknown total: no percentage
}

TEST(ProgressTest, TtyModeRedrawsOneLine) {
  const int master = posix_openpt(O_RDWR | O_NOCTTY);
  ASSERT_GE(master, 0);
  ASSERT_EQ(grantpt(master), 0);
  ASSERT_EQ(unlockpt(master), 0);
  const int slave = open(ptsname(master), O_RDWR | O_NOCTTY);
  ASSERT_GE(slave, 0);
  termios mode{};
  ASSERT_EQ(tcgetattr(slave, &mode), 0);
  cfmakeraw(&mode);  // no "\n" -> "\r\n"
  ASSERT_EQ(tcsetattr(slave, TCSANOW, &mode), 0);
  std::FILE* out = fdopen(slave, "w");
  ASSERT_NE(out, nullptr);
  {
    Progress progress("train", 200, "items", out);
    progress.Update(50, "loss 0.5");  // the first update is drawn at once
    progress.Finish("loss 0.1");
  }
  std::fclose(out);
  std::string text;
  char buffer[1024];
  pollfd fd{master, POLLIN, 0};
  while (poll(&fd, 1, 100) > 0 && (fd.revents & POLLIN) != 0) {
    const ssize_t n = read(master, buffer, sizeof(buffer));
    if (n <= 0) break;
    text.append(buffer, static_cast<std::size_t>(n));
  }
  close(master);
  EXPECT_TRUE(BeginsWith(text, "\rtrain [#####...............] 25% 50/200 items"));
  EXPECT_TRUE(Contains(text, "loss 0.5"));
  EXPECT_TRUE(Contains(text, "\rtrain [#####...............] 25% 50/200 items"));
  EXPECT_TRUE(Contains(text, " in 0:0"));
  EXPECT_TRUE(Contains(text, " loss 0.1\n"));
  EXPECT_EQ(CountLines(text), 1u) << text;
  EXPECT_EQ(text.back(), '\n');
}

}  // namespace
}  // namespace mpdm::cli
