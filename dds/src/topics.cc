#include "mpdm/dds/topics.h"

#include <cstdlib>
#include <filesystem>
#include <vector>

#include "mpdm/common/data_files.h"
#include "mpdm/common/error.h"

namespace mpdm::dds {

Qos StateQos(double deadline_s) {
  return Qos().Reliable().KeepLast(1).Volatile().Deadline(deadline_s);
}

Qos OutputQos(double deadline_s) {
  Qos qos;
  qos.Reliable().KeepLast(1).Volatile();
  if (deadline_s != kNoDeadline) qos.Deadline(deadline_s);
  return qos;
}

Qos RoadQos() { return Qos().Reliable().KeepLast(1).TransientLocal(); }

std::string LoopbackConfigPath() {
  if (const char* env = std::getenv("MPDM_DDS_CONFIG"); env != nullptr && *env != '\0') return env;
  const std::vector<std::filesystem::path> dirs =
      DataDirectories(nullptr, MPDM_DDS_CONFIG_DIR, "dds");
  if (const auto found = FindDataFile(dirs, "loopback.xml")) return found->string();
  throw InputError("the DDS loopback configuration is missing: none of " +
                   CandidateList(dirs, "loopback.xml") +
                   " exists (set MPDM_DDS_CONFIG or CYCLONEDDS_URI)");
}

std::string UseLoopbackConfigUnlessSet() {
  if (const char* env = std::getenv("CYCLONEDDS_URI"); env != nullptr && *env != '\0') return env;
  const std::string uri = "file://" + LoopbackConfigPath();
  setenv("CYCLONEDDS_URI", uri.c_str(), 0);
  return uri;
}

}  // namespace mpdm::dds
