#include "command.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <iostream>
#include <limits>
#include <ostream>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

namespace mpdm::cli {
namespace {

constexpr const char* kProgram = "mpdm";
constexpr const char* kVersion = "0.1.0";
// The first column of the help tables is padded to at most this width; longer entries put their
// help text on the next line.
constexpr std::size_t kMaxNameColumn = 28;

using Path = std::vector<std::string>;

// A usage error with extra lines printed between the error and the "see ..." hint (used for
// "did you mean ...?").
class DetailedUsageError : public UsageError {
 public:
  DetailedUsageError(const std::string& message, std::vector<std::string> notes)
      : UsageError(message), notes_(std::move(notes)) {}
  const std::vector<std::string>& notes() const { return notes_; }

 private:
  std::vector<std::string> notes_;
};

std::string Join(const Path& path, std::size_t begin = 0, std::size_t end = std::string::npos) {
  std::string out;
  end = std::min(end, path.size());
  for (std::size_t i = begin; i < end; ++i) {
    if (!out.empty()) out += ' ';
    out += path[i];
  }
  return out;
}

// "mpdm" or "mpdm recording info".
std::string FullName(const Path& path) {
  return path.empty() ? std::string(kProgram) : std::string(kProgram) + " " + Join(path);
}

bool StartsWith(const Path& path, const Path& prefix) {
  return prefix.size() <= path.size() && std::equal(prefix.begin(), prefix.end(), path.begin());
}

bool IsHelpOption(std::string_view token) { return token == "--help" || token == "-h"; }

// Optimal string alignment distance (Levenshtein plus adjacent transpositions).
std::size_t EditDistance(std::string_view a, std::string_view b) {
  const std::size_t n = a.size();
  const std::size_t m = b.size();
  std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= n; ++i) {
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    }
  }
  return d[n][m];
}

constexpr std::size_t kMaxSuggestionDistance = 2;

// "'a'", "'a' or 'b'", "one of 'a', 'b', 'c'".
std::string DidYouMean(const std::vector<std::string>& candidates) {
  std::string out = "did you mean ";
  if (candidates.size() > 2) out += "one of ";
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (i > 0) out += (candidates.size() == 2) ? " or " : ", ";
    out += "'" + candidates[i] + "'";
  }
  return out + "?";
}

// Keeps the candidates at the smallest distance (<= kMaxSuggestionDistance), sorted, unique.
class Suggestions {
 public:
  void Consider(std::string_view typed, std::string_view compare_to, std::string shown) {
    const std::size_t dist = EditDistance(typed, compare_to);
    if (dist > kMaxSuggestionDistance || dist > best_) return;
    if (dist < best_) {
      best_ = dist;
      names_.clear();
    }
    names_.insert(std::move(shown));
  }
  std::vector<std::string> Get() const { return {names_.begin(), names_.end()}; }

 private:
  std::size_t best_ = std::numeric_limits<std::size_t>::max();
  std::set<std::string> names_;
};

// Replaces line breaks (and the blanks around them) with a single space; trims the ends.
std::string OneLine(std::string_view text) {
  std::string out;
  bool pending_space = false;
  bool in_break = false;
  for (char c : text) {
    if (c == '\n' || c == '\r') {
      while (!out.empty() && (out.back() == ' ' || out.back() == '\t')) out.pop_back();
      pending_space = !out.empty();
      in_break = true;
      continue;
    }
    if (in_break && (c == ' ' || c == '\t')) continue;
    in_break = false;
    if (pending_space) {
      out += ' ';
      pending_space = false;
    }
    out += c;
  }
  while (!out.empty() && (out.back() == ' ' || out.back() == '\t')) out.pop_back();
  return out;
}

// --- Looking up commands ---------------------------------------------------------------------

class CommandTable {
 public:
  explicit CommandTable(const std::vector<CommandSpec>& commands) : commands_(commands) {}

  const CommandSpec* Find(const Path& path) const {
    for (const CommandSpec& c : commands_) {
      if (c.path == path) return &c;
    }
    return nullptr;
  }
  // True when `path` is a command or a group (a prefix of some command's path).
  bool Exists(const Path& path) const {
    return std::any_of(commands_.begin(), commands_.end(),
                       [&](const CommandSpec& c) { return StartsWith(c.path, path); });
  }
  // The commands strictly below `path`, in registration order.
  std::vector<const CommandSpec*> Below(const Path& path) const {
    std::vector<const CommandSpec*> out;
    for (const CommandSpec& c : commands_) {
      if (c.path.size() > path.size() && StartsWith(c.path, path)) out.push_back(&c);
    }
    return out;
  }
  // Consumes args[begin...] while they extend a known path; returns the longest such path.
  Path Resolve(const std::vector<std::string>& args, std::size_t begin) const {
    Path path;
    for (std::size_t i = begin; i < args.size(); ++i) {
      if (!args[i].empty() && args[i][0] == '-') break;
      path.push_back(args[i]);
      if (!Exists(path)) {
        path.pop_back();
        break;
      }
    }
    return path;
  }

  [[noreturn]] void ThrowUnknownCommand(const Path& group, const std::string& token) const {
    Suggestions suggestions;
    for (const CommandSpec* c : Below(group)) {
      Path child(c->path.begin(), c->path.begin() + static_cast<std::ptrdiff_t>(group.size()) + 1);
      suggestions.Consider(token, child.back(), Join(child));
      // `mpdm info` -> 'recording info'.
      if (c->path.size() > group.size() + 1) {
        suggestions.Consider(token, c->path.back(), Join(c->path));
      }
    }
    Path typed = group;
    typed.push_back(token);
    std::vector<std::string> notes;
    if (const auto names = suggestions.Get(); !names.empty()) notes.push_back(DidYouMean(names));
    throw DetailedUsageError("unknown command '" + Join(typed) + "'", std::move(notes));
  }

 private:
  const std::vector<CommandSpec>& commands_;
};

// --- Help ------------------------------------------------------------------------------------

struct TableRow {
  std::string name;
  std::string help;
};

void PrintTable(std::ostream& out, const std::vector<TableRow>& rows) {
  std::size_t width = 0;
  for (const TableRow& row : rows) {
    if (row.name.size() <= kMaxNameColumn) width = std::max(width, row.name.size());
  }
  const std::string indent(2 + width + 2, ' ');
  for (const TableRow& row : rows) {
    out << "  " << row.name;
    if (row.help.empty()) {
      out << '\n';
      continue;
    }
    if (row.name.size() > width) {
      out << '\n' << indent;
    } else {
      out << std::string(width - row.name.size() + 2, ' ');
    }
    // Multi-line help continues in the help column.
    for (char c : row.help) {
      out << c;
      if (c == '\n') out << indent;
    }
    out << '\n';
  }
}

void PrintCommandList(std::ostream& out, const CommandTable& table, const Path& group) {
  std::vector<TableRow> rows;
  for (const CommandSpec* c : table.Below(group)) {
    rows.push_back({Join(c->path, group.size()), c->summary});
  }
  PrintTable(out, rows);
}

void PrintTopHelp(std::ostream& out, const CommandTable& table) {
  out << "usage: " << kProgram << " [--version] [--help] <command> [<args>]\n\n"
      << "The vbin-mpdm command-line tool.\n\n"
      << "commands:\n";
  PrintCommandList(out, table, {});
  out << "\n"
      << "Run '" << kProgram << " help <command>' or '" << kProgram
      << " <command> --help' for the help of a command.\n"
      << "Running '" << kProgram
      << "' or a command group without a subcommand prints this kind of list and exits with\n"
      << "status 1, like git.\n\n"
      << "exit status: 0 success, 1 the command failed, 2 usage error.\n";
}

void PrintGroupHelp(std::ostream& out, const CommandTable& table, const Path& group) {
  const std::string name = FullName(group);
  out << "usage: " << name << " <command> [<args>]\n\n"
      << "commands:\n";
  PrintCommandList(out, table, group);
  out << "\nRun '" << name << " <command> --help' for the help of a command.\n";
}

std::string UsageLine(const CommandSpec& spec) {
  std::string line = "usage: " + FullName(spec.path) + " [options]";
  if (!spec.positional_name.empty() && spec.max_positional != 0) {
    line += ' ';
    line += spec.min_positional > 0 ? spec.positional_name : "[" + spec.positional_name + "]";
  }
  return line;
}

void PrintCommandHelp(std::ostream& out, const CommandTable& table, const CommandSpec& spec) {
  out << UsageLine(spec) << "\n";
  if (!spec.summary.empty()) out << "\n" << spec.summary << "\n";
  if (!spec.description.empty()) {
    out << "\n" << spec.description;
    if (spec.description.back() != '\n') out << '\n';
  }
  std::vector<TableRow> rows;
  for (const OptionSpec& o : spec.options) {
    TableRow row{o.name, o.help};
    if (!o.value_name.empty()) row.name += " " + o.value_name;
    std::string extra;
    if (!o.default_value.empty()) extra += "default: " + o.default_value;
    if (o.repeatable) extra += std::string(extra.empty() ? "" : "; ") + "repeatable";
    if (!extra.empty()) row.help += std::string(row.help.empty() ? "" : " ") + "(" + extra + ")";
    rows.push_back(std::move(row));
  }
  rows.push_back({"-h, --help", "show this help and exit"});
  out << "\noptions:\n";
  PrintTable(out, rows);
  if (!table.Below(spec.path).empty()) {
    out << "\ncommands:\n";
    PrintCommandList(out, table, spec.path);
  }
}

// Help for a command or a group.
void PrintHelp(std::ostream& out, const CommandTable& table, const Path& path) {
  if (path.empty()) {
    PrintTopHelp(out, table);
  } else if (const CommandSpec* spec = table.Find(path)) {
    PrintCommandHelp(out, table, *spec);
  } else {
    PrintGroupHelp(out, table, path);
  }
}

// --- Parsing a command's arguments -----------------------------------------------------------

const OptionSpec* FindOption(const CommandSpec& spec, std::string_view name) {
  for (const OptionSpec& o : spec.options) {
    if (o.name == name) return &o;
  }
  return nullptr;
}

bool LooksLikeNegativeNumber(std::string_view token) {
  return token.size() > 1 && token[0] == '-' &&
         ((token[1] >= '0' && token[1] <= '9') || token[1] == '.');
}

// "--name=value" -> {"--name", "value", true}.
struct OptionToken {
  std::string name;
  std::string value;
  bool has_value = false;
};

OptionToken SplitOption(const std::string& token) {
  if (token.rfind("--", 0) == 0) {
    if (const auto eq = token.find('='); eq != std::string::npos) {
      return {token.substr(0, eq), token.substr(eq + 1), true};
    }
  }
  return {token, "", false};
}

// Whether `token` (before "--") is an option rather than a positional.
bool IsOptionToken(const CommandSpec& spec, const std::string& token) {
  if (token.size() < 2 || token[0] != '-') return false;  // "" and "-" are positionals
  if (token.rfind("--", 0) == 0) return true;
  if (FindOption(spec, token) != nullptr || IsHelpOption(token)) return true;
  return !LooksLikeNegativeNumber(token);
}

// A value may follow its option unless it looks like another long option.
bool CanBeValue(const std::string& token) { return token.rfind("--", 0) != 0; }

// True when --help or -h appears among the options (so help wins over other errors).
bool WantsHelp(const CommandSpec& spec, const std::vector<std::string>& args) {
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& token = args[i];
    if (token == "--") return false;
    if (!IsOptionToken(spec, token)) continue;
    if (IsHelpOption(token)) return true;
    const OptionToken opt = SplitOption(token);
    const OptionSpec* o = FindOption(spec, opt.name);
    if (o != nullptr && !o->value_name.empty() && !opt.has_value && i + 1 < args.size() &&
        CanBeValue(args[i + 1])) {
      ++i;
    }
  }
  return false;
}

std::string CountText(int min, int max) {
  if (max < 0) return "at least " + std::to_string(min);
  if (min == max) return "exactly " + std::to_string(min);
  if (min == 0) return "at most " + std::to_string(max);
  return std::to_string(min) + " to " + std::to_string(max);
}

void CheckPositionals(const CommandSpec& spec, const ParsedArgs& parsed) {
  const auto& positional = parsed.positional();
  const long count = static_cast<long>(positional.size());
  const std::string name = spec.positional_name.empty() ? "argument" : spec.positional_name;
  const std::string full = FullName(spec.path);
  if (spec.max_positional == 0 && count > 0) {
    throw UsageError("unexpected argument '" + positional.front() + "': '" + full +
                     "' takes no positional arguments");
  }
  if (count < spec.min_positional) {
    throw UsageError("missing " + name + " (expected " +
                     CountText(spec.min_positional, spec.max_positional) + ", got " +
                     std::to_string(count) + ")");
  }
  if (spec.max_positional >= 0 && count > spec.max_positional) {
    throw UsageError("too many " + name + " arguments (expected " +
                     CountText(spec.min_positional, spec.max_positional) + ", got " +
                     std::to_string(count) + "; first extra: '" +
                     positional[static_cast<std::size_t>(spec.max_positional)] + "')");
  }
}

[[noreturn]] void ThrowUnknownOption(const CommandSpec& spec, const std::string& name) {
  std::string message = "unknown option '" + name + "' for '" + FullName(spec.path) + "'";
  Suggestions suggestions;
  for (const OptionSpec& o : spec.options) suggestions.Consider(name, o.name, o.name);
  suggestions.Consider(name, "--help", "--help");
  if (const auto names = suggestions.Get(); !names.empty() && name.size() > 3) {
    message += " (" + DidYouMean(names) + ")";
  }
  throw UsageError(message);
}

ParsedArgs Parse(const CommandSpec& spec, const std::vector<std::string>& args) {
  ParsedArgs parsed;
  parsed.SetDefaults(&spec.options);
  std::set<std::string> seen;
  bool only_positional = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& token = args[i];
    if (only_positional) {
      parsed.AddPositional(token);
      continue;
    }
    if (token == "--") {
      only_positional = true;
      continue;
    }
    if (!IsOptionToken(spec, token)) {
      parsed.AddPositional(token);
      continue;
    }
    OptionToken opt = SplitOption(token);
    const OptionSpec* o = FindOption(spec, opt.name);
    if (o == nullptr) ThrowUnknownOption(spec, opt.name);
    if (!o->repeatable && !seen.insert(o->name).second) {
      throw UsageError("option " + o->name + " given more than once");
    }
    if (o->value_name.empty()) {
      if (opt.has_value) throw UsageError("option " + o->name + " takes no value");
      parsed.Add(o->name, "true");
      continue;
    }
    if (!opt.has_value) {
      if (i + 1 >= args.size() || !CanBeValue(args[i + 1])) {
        throw UsageError("option " + o->name + " requires a value (" + o->value_name + ")");
      }
      opt.value = args[++i];
    }
    parsed.Add(o->name, opt.value);
  }
  CheckPositionals(spec, parsed);
  return parsed;
}

// --- Dispatch --------------------------------------------------------------------------------

// Runs the command line; `hint_path` receives the path whose --help the error hint names.
int Dispatch(const CommandTable& table, const std::vector<std::string>& args, Path* hint_path) {
  if (args.empty()) {
    PrintTopHelp(std::cout, table);
    return 1;
  }
  const std::string& first = args.front();
  if (first == "--version") {
    std::cout << kProgram << " " << kVersion << "\n";
    return 0;
  }
  if (first == "help" || IsHelpOption(first)) {
    const Path path = table.Resolve(args, 1);
    if (1 + path.size() < args.size()) {
      const std::string& next = args[1 + path.size()];
      if (!next.empty() && next[0] == '-') {
        throw UsageError("unknown option '" + next + "' for '" + kProgram + " help'");
      }
      *hint_path = path;
      table.ThrowUnknownCommand(path, next);
    }
    PrintHelp(std::cout, table, path);
    return 0;
  }
  if (first.size() > 1 && first[0] == '-') {
    throw UsageError("unknown option '" + SplitOption(first).name + "' for '" + kProgram + "'");
  }

  const Path path = table.Resolve(args, 0);
  *hint_path = path;
  const std::vector<std::string> rest(args.begin() + static_cast<std::ptrdiff_t>(path.size()),
                                      args.end());
  const CommandSpec* spec = table.Find(path);
  if (spec == nullptr) {  // the top level or a group
    if (rest.empty()) {
      PrintHelp(std::cout, table, path);
      return 1;
    }
    const std::string& next = rest.front();
    if (IsHelpOption(next)) {
      PrintHelp(std::cout, table, path);
      return 0;
    }
    if (next.size() > 1 && next[0] == '-') {
      throw UsageError("unknown option '" + SplitOption(next).name + "' for '" + FullName(path) +
                       "'");
    }
    table.ThrowUnknownCommand(path, next);
  }
  if (WantsHelp(*spec, rest)) {
    PrintCommandHelp(std::cout, table, *spec);
    return 0;
  }
  const ParsedArgs parsed = Parse(*spec, rest);
  return spec->run(parsed);
}

void ValidateSpec(const CommandSpec& spec) {
  const std::string name = "command '" + Join(spec.path) + "'";
  if (spec.path.empty()) throw std::logic_error("Registry::Add: empty command path");
  for (const std::string& word : spec.path) {
    if (word.empty() || word[0] == '-' || word.find_first_of(" \t\n") != std::string::npos) {
      throw std::logic_error("Registry::Add: bad word '" + word + "' in " + name);
    }
  }
  if (spec.path.front() == "help") {
    throw std::logic_error("Registry::Add: 'help' is reserved (" + name + ")");
  }
  if (!spec.run) throw std::logic_error("Registry::Add: " + name + " has no run function");
  if (spec.min_positional < 0 ||
      (spec.max_positional >= 0 && spec.max_positional < spec.min_positional)) {
    throw std::logic_error("Registry::Add: bad positional counts for " + name);
  }
  std::set<std::string> names;
  for (const OptionSpec& o : spec.options) {
    if (o.name.size() < 2 || o.name[0] != '-' || o.name.find('=') != std::string::npos ||
        o.name == "--") {
      throw std::logic_error("Registry::Add: bad option name '" + o.name + "' in " + name);
    }
    if (IsHelpOption(o.name)) {
      throw std::logic_error("Registry::Add: " + o.name + " is reserved (" + name + ")");
    }
    if (!names.insert(o.name).second) {
      throw std::logic_error("Registry::Add: duplicate option " + o.name + " in " + name);
    }
  }
}

const OptionSpec* FindSpec(const std::vector<OptionSpec>* specs, const std::string& name) {
  if (specs == nullptr) return nullptr;
  for (const OptionSpec& o : *specs) {
    if (o.name == name) return &o;
  }
  throw std::logic_error("option " + name + " is not declared by the command");
}

// Accepts "seed" for "--seed".
std::string Canonical(const std::string& name) {
  return (!name.empty() && name[0] == '-') ? name : "--" + name;
}

}  // namespace

// --- ParsedArgs ------------------------------------------------------------------------------

void ParsedArgs::Add(const std::string& name, const std::string& value) {
  values_.emplace_back(name, value);
}

bool ParsedArgs::Has(const std::string& name) const {
  const std::string key = Canonical(name);
  FindSpec(specs_, key);
  return std::any_of(values_.begin(), values_.end(),
                     [&](const auto& entry) { return entry.first == key; });
}

std::string ParsedArgs::Get(const std::string& name) const {
  const std::string key = Canonical(name);
  const OptionSpec* spec = FindSpec(specs_, key);
  for (auto it = values_.rbegin(); it != values_.rend(); ++it) {
    if (it->first == key) return it->second;  // the last one given wins
  }
  if (spec != nullptr && !spec->default_value.empty()) return spec->default_value;
  throw UsageError("missing required option " + key);
}

std::vector<std::string> ParsedArgs::GetAll(const std::string& name) const {
  const std::string key = Canonical(name);
  const OptionSpec* spec = FindSpec(specs_, key);
  std::vector<std::string> out;
  for (const auto& [n, v] : values_) {
    if (n == key) out.push_back(v);
  }
  if (out.empty() && spec != nullptr && !spec->default_value.empty()) {
    out.push_back(spec->default_value);
  }
  return out;
}

long ParsedArgs::GetInt(const std::string& name) const {
  const std::string text = Get(name);
  std::string_view digits = text;
  if (digits.size() > 1 && digits[0] == '+' && digits[1] != '-') digits.remove_prefix(1);
  long value = 0;
  const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  const std::string prefix = "option " + Canonical(name) + ": '" + text + "'";
  if (ec == std::errc::result_out_of_range) throw UsageError(prefix + " is out of range");
  if (ec != std::errc() || ptr != digits.data() + digits.size()) {
    throw UsageError(prefix + " is not an integer");
  }
  return value;
}

double ParsedArgs::GetDouble(const std::string& name) const {
  const std::string text = Get(name);
  std::string_view digits = text;
  if (digits.size() > 1 && digits[0] == '+' && digits[1] != '-') digits.remove_prefix(1);
  double value = 0.0;
  const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  const std::string prefix = "option " + Canonical(name) + ": '" + text + "'";
  if (ec == std::errc::result_out_of_range) throw UsageError(prefix + " is out of range");
  if (ec != std::errc() || ptr != digits.data() + digits.size()) {
    throw UsageError(prefix + " is not a number");
  }
  if (!std::isfinite(value)) throw UsageError(prefix + " is not a finite number");
  return value;
}

// --- Registry --------------------------------------------------------------------------------

void Registry::Add(CommandSpec spec) {
  ValidateSpec(spec);
  for (const CommandSpec& c : commands_) {
    if (c.path == spec.path) {
      throw std::logic_error("Registry::Add: duplicate command '" + Join(spec.path) + "'");
    }
  }
  commands_.push_back(std::move(spec));
}

int Registry::Run(int argc, const char* const* argv) const {
  std::vector<std::string> args;
  for (int i = 1; argv != nullptr && i < argc; ++i) {
    args.emplace_back(argv[i] != nullptr ? argv[i] : "");
  }
  const CommandTable table(commands_);
  Path hint_path;
  int code = 1;
  try {
    code = Dispatch(table, args, &hint_path);
  } catch (const UsageError& e) {
    std::cout.flush();
    std::cerr << kProgram << ": error: " << OneLine(e.what()) << "\n";
    if (const auto* detailed = dynamic_cast<const DetailedUsageError*>(&e)) {
      for (const std::string& note : detailed->notes()) std::cerr << note << "\n";
    }
    std::cerr << "see '" << FullName(hint_path) << " --help'\n";
    std::cerr.flush();
    return 2;
  } catch (const std::exception& e) {
    std::cout.flush();
    std::cerr << kProgram << ": error: " << OneLine(e.what()) << "\n";
    std::cerr.flush();
    return 1;
  } catch (...) {
    std::cout.flush();
    std::cerr << kProgram << ": error: unknown exception\n";
    std::cerr.flush();
    return 1;
  }
  std::cout.flush();
  if (!std::cout) {  // e.g. `mpdm ... > /dev/full`
    std::cout.clear();
    std::cerr << kProgram << ": error: writing to standard output failed\n";
    return code == 0 ? 1 : code;
  }
  return code;
}

}  // namespace mpdm::cli
