#pragma once
// DDS Security (OMG DDS Security 1.1, Cyclone's builtin plugins) for the participants of the
// planner service: authentication by X.509 identities of an identity CA, access control by a
// governance and per-node permissions signed by a permissions CA, and encryption of discovery,
// liveliness and topic data as the governance asks. docs/dds.md, "Secure mode";
// scripts/dds_security.sh makes a demo setup.

#include <string>

#include "mpdm/dds/entities.h"

namespace mpdm::dds {

// One node's security files: absolute paths.
struct SecurityFiles {
  std::string identity_ca;           // PEM, the CA that signs every identity of the domain
  std::string identity_certificate;  // PEM, this node's identity, signed by identity_ca
  std::string private_key;           // PEM, the key of identity_certificate
  std::string permissions_ca;        // PEM, the CA that signs governance and permissions
  std::string governance;            // S/MIME-signed governance XML (.p7s)
  std::string permissions;           // S/MIME-signed permissions XML of this node (.p7s)
};

// The files of one node's identity directory, as scripts/dds_security.sh lays it out:
// identity_ca.pem, cert.pem, key.pem, permissions_ca.pem, governance.p7s, permissions.p7s.
// Throws InputError naming the directory and every missing file.
SecurityFiles SecurityFilesIn(const std::string& dir);

// Where Cyclone's security plugins (libdds_security_{auth,ac,crypto}.so) are: the environment's
// MPDM_DDS_SECURITY_PLUGINS when set, else the directory CMake found them in (Debian keeps them in
// the private folder of libddsc0debian, which dlopen does not search). Throws InputError when the
// authentication plugin is not in it.
std::string SecurityPluginDir();

// A participant QoS that enables the three builtin plugins with `files`. Cyclone reads the files
// when the participant is created: a bad certificate, signature, subject or validity then makes
// the Participant constructor throw DdsError.
Qos SecureParticipantQos(const SecurityFiles& files);

// A participant on `domain`: plain DDS when `security_dir` is empty, else secured with that
// identity directory (SecurityFilesIn, SecureParticipantQos). Throws InputError naming the
// directory when files are missing or Cyclone refuses them (its reason is on stderr just
// before), DdsError for other DDS failures.
Participant MakeParticipant(dds_domainid_t domain, const std::string& security_dir);

}  // namespace mpdm::dds
