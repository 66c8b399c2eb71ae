// DDS Security for onav's participants (docs/SECURITY.md): Cyclone's own plugins (Debian's
// libddsc0debian: authentication by PKI, access control by signed governance and permissions,
// AES-GCM encryption), configured per participant through its QoS properties, from a
// participant's directory as `onav-security` writes it:
//
//   identity_ca.pem   the organiser's CA (identities and permissions are both signed by it)
//   identity.pem      this participant's certificate (subject "CN=<name>,O=onav")
//   identity.key      its private key (ECDSA P-256)
//   governance.p7s    the domain's rules, signed by the CA
//   permissions.p7s   what this participant may publish and subscribe to, signed by the CA
//   crl.pem           (server's only) the certificates the CA revoked
//
// No Cyclone or OpenSSL header is included here.
#pragma once

#include <chrono>
#include <string>
#include <utility>
#include <vector>

namespace onav::dds {

// Where Debian installs Cyclone's security plugins (not on the loader's path, so named in
// full); the environment's ONAV_DDS_SECURITY_PLUGINS overrides it.
std::string security_plugin_dir();

struct Security {
  std::string dir;                   // the participant's directory, absolute
  std::string name;                  // the identity's CN: an agent's name, or "server"
  std::string identity_ca;           // absolute paths of the files above
  std::string identity_certificate;
  std::string private_key;
  std::string governance;
  std::string permissions;
  std::string crl;                   // empty when the directory has none
  std::chrono::system_clock::time_point not_after;  // the certificate's end of validity
};

// Reads and checks a participant's directory: every file present, the certificate signed by
// the CA, valid now (not expired, not yet valid: each named with its date), not revoked by the
// directory's CRL, its key the certificate's, and its CN a valid name. Throws onav::Error
// naming the file and the problem ("agents/b/identity.pem: expired on 2026-01-02 00:00:00 UTC
// (its notAfter); ask the organiser for a new identity").
Security load_security(const std::string& dir);

// The participant QoS properties that make Cyclone use `security` (dds.sec.*): the plugins'
// libraries and the files as file: URIs.
std::vector<std::pair<std::string, std::string>> security_properties(const Security& security);

// An identity name: 1-32 of [A-Za-z0-9_-] (no dot: a name is a partition prefix, and
// permissions match partitions by pattern). Throws onav::Error naming it otherwise.
void check_identity_name(const std::string& name);

// "2026-01-02 00:00:00 UTC"
std::string format_utc(std::chrono::system_clock::time_point t);

}  // namespace onav::dds
