#include "mpdm/common/error.h"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace mpdm {

namespace {
std::string FormatFileError(const std::string& file, std::size_t line, const std::string& reason) {
  std::string out = file;
  if (line > 0) out += ":" + std::to_string(line);
  return out + ": " + reason;
}
}  // namespace

FileError::FileError(std::string file, std::size_t line, std::string reason)
    : InputError(FormatFileError(file, line, reason)),
      file_(std::move(file)),
      line_(line),
      reason_(std::move(reason)) {}

void CheckArgument(bool ok, std::string_view name, std::string_view reason) {
  if (!ok) ThrowInvalidArgument(name, reason);
}

void ThrowInvalidArgument(std::string_view name, std::string_view reason) {
  throw std::invalid_argument(std::string(name) + ": " + std::string(reason));
}

std::string FormatFixed(double v, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, v);
  return buffer;
}

std::string FormatNumber(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

void CheckPositive(double value, std::string_view name) {
  if (std::isfinite(value) && value > 0.0) return;
  ThrowInvalidArgument(name, "must be positive and finite, got " + FormatNumber(value));
}

void CheckNonNegative(double value, std::string_view name) {
  if (std::isfinite(value) && value >= 0.0) return;
  ThrowInvalidArgument(name, "must be non-negative and finite, got " + FormatNumber(value));
}

}  // namespace mpdm
