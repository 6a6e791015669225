#include "mpdm/common/data_files.h"

#include <cstdlib>
#include <system_error>

namespace mpdm {

std::vector<std::filesystem::path> DataDirectories(const char* env_var,
                                                   const std::filesystem::path& source_dir,
                                                   const std::filesystem::path& installed_subdir) {
  std::vector<std::filesystem::path> dirs;
  if (env_var != nullptr) {
    if (const char* v = std::getenv(env_var); v != nullptr && *v != '\0') dirs.emplace_back(v);
  }
  dirs.push_back(source_dir);
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    dirs.push_back(exe.parent_path().parent_path() / "share" / "vbin_mpdm" / installed_subdir);
  }
  return dirs;
}

std::optional<std::filesystem::path> FindDataFile(std::span<const std::filesystem::path> dirs,
                                                  const std::string& file_name) {
  for (const std::filesystem::path& dir : dirs) {
    const std::filesystem::path file = dir / file_name;
    std::error_code ec;
    if (std::filesystem::is_regular_file(file, ec)) return file;
  }
  return std::nullopt;
}

std::string CandidateList(std::span<const std::filesystem::path> dirs,
                          const std::string& file_name) {
  std::string out;
  for (const std::filesystem::path& dir : dirs) {
    out += (out.empty() ? "" : ", ") + (dir / file_name).string();
  }
  return out;
}

}  // namespace mpdm
