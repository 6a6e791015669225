#pragma once
// Errors shared by every module. Bad input is reported by exception with a message that names
// the place (file:line, parameter, vehicle, ...) and the reason; the CLI turns it into a one-line
// message on stderr and a non-zero exit code.

#include <stdexcept>
#include <string>
#include <string_view>

namespace mpdm {

// Malformed or inconsistent input data (files, messages, scenes).
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Error in a named file at a 1-based line (line 0: the file as a whole).
// what() reads "FILE:LINE: REASON" (or "FILE: REASON"), the convention of compilers.
class FileError : public InputError {
 public:
  FileError(std::string file, std::size_t line, std::string reason);
  const std::string& file() const { return file_; }
  std::size_t line() const { return line_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string file_;
  std::size_t line_;
  std::string reason_;
};

// Throws std::invalid_argument("NAME: REASON") unless `ok`. For checked preconditions on
// parameters of public API (Drake's DRAKE_THROW_UNLESS, with the parameter named).
void CheckArgument(bool ok, std::string_view name, std::string_view reason);
[[noreturn]] void ThrowInvalidArgument(std::string_view name, std::string_view reason);

// A number as an error message shows it (iostream's default format, e.g. "1.5", "nan").
std::string FormatNumber(double v);
// `v` with exactly `decimals` decimals ("%.*f"), for report tables.
std::string FormatFixed(double v, int decimals = 2);
// Throw std::invalid_argument("NAME: must be positive and finite, got V") (resp. non-negative)
// unless the value qualifies; nothing is formatted when it does.
void CheckPositive(double value, std::string_view name);
void CheckNonNegative(double value, std::string_view name);

}  // namespace mpdm

// CheckArgument that builds its message only on failure: for checks on hot paths (constructors
// of polylines and paths run thousands of times per planning cycle) whose reasons format numbers.
#define MPDM_CHECK_ARGUMENT(ok, name, reason)                  \
  do {                                                         \
    if (!(ok)) ::mpdm::ThrowInvalidArgument((name), (reason)); \
  } while (false)
