#pragma once
// Locating the real NGSIM pieces for integration tests. The directory is MPDM_DATA_DIR (set by
// ctest from the CMake cache variable of the same name, default ../shared/data beside the repo).
// A test whose data is absent is skipped with a visible message, never passed silently.

#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace mpdm::testing {

inline std::filesystem::path DataDir() {
  const char* env = std::getenv("MPDM_DATA_DIR");
  return env != nullptr ? std::filesystem::path(env) : std::filesystem::path("../shared/data");
}

// Path of a data file relative to DataDir(), or "" when it does not exist.
inline std::string DataFile(const std::string& relative) {
  const auto p = DataDir() / relative;
  return std::filesystem::exists(p) ? p.string() : std::string();
}

}  // namespace mpdm::testing

// Skips the current test with a message naming the missing file.
#define MPDM_REQUIRE_DATA(var, relative)                                                          \
  const std::string var = ::mpdm::testing::DataFile(relative);                                    \
  if (var.empty()) {                                                                              \
    GTEST_SKIP() << "data file " << relative << " not found under " << ::mpdm::testing::DataDir() \
                 << " (set MPDM_DATA_DIR)";                                                       \
  }
