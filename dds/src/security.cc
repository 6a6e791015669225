#include "mpdm/dds/security.h"

#include <cstdlib>
#include <filesystem>
#include <vector>

#include "mpdm/common/error.h"

namespace mpdm::dds {

namespace fs = std::filesystem;

SecurityFiles SecurityFilesIn(const std::string& dir) {
  const fs::path base = fs::absolute(dir);
  std::vector<std::string> missing;
  const auto file = [&](const char* name) {
    const fs::path p = base / name;
    std::error_code ec;
    if (!fs::is_regular_file(p, ec)) missing.push_back(name);
    return p.string();
  };
  SecurityFiles f{.identity_ca = file("identity_ca.pem"),
                  .identity_certificate = file("cert.pem"),
                  .private_key = file("key.pem"),
                  .permissions_ca = file("permissions_ca.pem"),
                  .governance = file("governance.p7s"),
                  .permissions = file("permissions.p7s")};
  if (!missing.empty()) {
    std::string list;
    for (const std::string& m : missing) list += (list.empty() ? "" : ", ") + m;
    throw InputError("DDS security directory " + base.string() + ": missing " + list +
                     " (scripts/dds_security.sh makes a demo setup; docs/dds.md)");
  }
  return f;
}

std::string SecurityPluginDir() {
  const char* env = std::getenv("MPDM_DDS_SECURITY_PLUGINS");
  const std::string dir = env != nullptr && *env != '\0' ? env : MPDM_DDS_SECURITY_PLUGIN_DIR;
  std::error_code ec;
  if (dir.empty() || !fs::is_regular_file(fs::path(dir) / "libdds_security_auth.so", ec)) {
    throw InputError("Cyclone DDS security plugins not found in '" + dir +
                     "' (Debian: libddsc0debian; set MPDM_DDS_SECURITY_PLUGINS to the directory "
                     "holding libdds_security_auth.so)");
  }
  return dir;
}

Qos SecureParticipantQos(const SecurityFiles& files) {
  const std::string plugins = SecurityPluginDir() + "/";
  const auto uri = [](const std::string& path) { return "file:" + path; };
  Qos qos;
  qos.Property("dds.sec.auth.library.path", plugins + "libdds_security_auth.so")
      .Property("dds.sec.auth.library.init", "init_authentication")
      .Property("dds.sec.auth.library.finalize", "finalize_authentication")
      .Property("dds.sec.access.library.path", plugins + "libdds_security_ac.so")
      .Property("dds.sec.access.library.init", "init_access_control")
      .Property("dds.sec.access.library.finalize", "finalize_access_control")
      .Property("dds.sec.crypto.library.path", plugins + "libdds_security_crypto.so")
      .Property("dds.sec.crypto.library.init", "init_crypto")
      .Property("dds.sec.crypto.library.finalize", "finalize_crypto")
      .Property("dds.sec.auth.identity_ca", uri(files.identity_ca))
      .Property("dds.sec.auth.identity_certificate", uri(files.identity_certificate))
      .Property("dds.sec.auth.private_key", uri(files.private_key))
      .Property("dds.sec.access.permissions_ca", uri(files.permissions_ca))
      .Property("dds.sec.access.governance", uri(files.governance))
      .Property("dds.sec.access.permissions", uri(files.permissions));
  return qos;
}

Participant MakeParticipant(dds_domainid_t domain, const std::string& security_dir) {
  if (security_dir.empty()) return Participant(domain);
  const Qos qos = SecureParticipantQos(SecurityFilesIn(security_dir));
  try {
    return Participant(domain, qos);
  } catch (const DdsError& e) {
    // The return code is a bare "Error"; Cyclone logs its reason to stderr just before.
    throw InputError("DDS Security refused the participant with the files of " + security_dir +
                     " (" + e.what() +
                     "; Cyclone's reason is in the line above): e.g. a certificate or permissions "
                     "signed by another CA, a subject that does not match, or permissions outside "
                     "their validity");
  }
}

}  // namespace mpdm::dds
