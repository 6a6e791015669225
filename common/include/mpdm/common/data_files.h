#pragma once
// Where shipped data (the bundled models, the DDS configuration) is found at run time: one rule
// for every kind, so that a binary in its build tree and an installed one behave alike.

#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace mpdm {

// The directories to look in, in order: the one named by environment variable `env_var` (if
// `env_var` is non-null and the variable is set and non-empty), `source_dir` (the source tree
// the binary was built from), and <prefix>/share/vbin_mpdm/<installed_subdir> where the running
// executable is <prefix>/bin/<name> (the installed layout; absent if /proc/self/exe cannot be
// read).
std::vector<std::filesystem::path> DataDirectories(const char* env_var,
                                                   const std::filesystem::path& source_dir,
                                                   const std::filesystem::path& installed_subdir);

// The first dir/file_name that exists as a regular file, or nullopt.
std::optional<std::filesystem::path> FindDataFile(std::span<const std::filesystem::path> dirs,
                                                  const std::string& file_name);

// "a, b, c": the candidate files, for an error message that says where it looked.
std::string CandidateList(std::span<const std::filesystem::path> dirs,
                          const std::string& file_name);

}  // namespace mpdm
