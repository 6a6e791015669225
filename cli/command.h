#pragma once
// The git-style command framework of the `mpdm` tool: subcommands with their options, generated
// --help at every level, one-line errors and exit codes.
//
// Exit codes: 0 success, 1 the command failed (bad input data, I/O), 2 usage error.

#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace mpdm::cli {

// A command line that does not fit the command's spec. RunCli prints it with the usage hint.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct OptionSpec {
  std::string name;          // with dashes: "--json"
  std::string value_name{};  // "" for a flag without value, else e.g. "FILE"
  std::string help{};
  std::string default_value{};  // shown in --help; returned by Get when absent ("" = none)
  bool repeatable = false;      // may be given several times (GetAll)
};

class ParsedArgs {
 public:
  bool Has(const std::string& name) const;
  // The option's value, or its default. Throws UsageError when absent without default.
  std::string Get(const std::string& name) const;
  // Converted values; UsageError names the option and the bad text.
  double GetDouble(const std::string& name) const;
  long GetInt(const std::string& name) const;
  std::vector<std::string> GetAll(const std::string& name) const;
  const std::vector<std::string>& positional() const { return positional_; }

  // Used by the parser.
  void Add(const std::string& name, const std::string& value);
  void AddPositional(const std::string& value) { positional_.push_back(value); }
  void SetDefaults(const std::vector<OptionSpec>* specs) { specs_ = specs; }

 private:
  std::vector<std::pair<std::string, std::string>> values_;
  std::vector<std::string> positional_;
  const std::vector<OptionSpec>* specs_ = nullptr;
};

struct CommandSpec {
  std::vector<std::string> path;  // {"recording", "info"}
  std::string summary{};          // one line, shown in the parent's --help
  std::string description{};      // paragraphs shown in this command's --help
  std::string positional_name{};  // e.g. "FILE..." ("" for none)
  int min_positional = 0;
  int max_positional = 0;  // -1: unbounded
  std::vector<OptionSpec> options{};
  std::function<int(const ParsedArgs&)> run{};
};

class Registry {
 public:
  void Add(CommandSpec spec);
  // Parses argv, dispatches and returns the exit code. Catches every exception: UsageError gives
  // "mpdm: error: ..." plus "see 'mpdm ... --help'" and exit 2; any other error one line
  // "mpdm: error: ..." and exit 1.
  int Run(int argc, const char* const* argv) const;

 private:
  std::vector<CommandSpec> commands_;
};

}  // namespace mpdm::cli
