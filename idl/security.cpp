#include "idl/security.h"

#include <algorithm>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <memory>

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/x509.h>

#include "common/check.h"

namespace onav::dds {
namespace {

namespace fs = std::filesystem;

struct BioFree {
  void operator()(BIO* b) const { BIO_free(b); }
};
struct X509Free {
  void operator()(X509* x) const { X509_free(x); }
};
struct CrlFree {
  void operator()(X509_CRL* c) const { X509_CRL_free(c); }
};
struct KeyFree {
  void operator()(EVP_PKEY* k) const { EVP_PKEY_free(k); }
};
using Bio = std::unique_ptr<BIO, BioFree>;
using Cert = std::unique_ptr<X509, X509Free>;
using Crl = std::unique_ptr<X509_CRL, CrlFree>;
using Key = std::unique_ptr<EVP_PKEY, KeyFree>;

// OpenSSL's last error as text (and the queue cleared), or `fallback`
std::string openssl_error(const char* fallback) {
  const unsigned long e = ERR_get_error();
  ERR_clear_error();
  if (e == 0) return fallback;
  char buf[256];
  ERR_error_string_n(e, buf, sizeof buf);
  return buf;
}

Bio open(const std::string& path) {
  Bio bio(BIO_new_file(path.c_str(), "r"));
  if (!bio) throw Error(path + ": cannot open (" + openssl_error("no such file?") + ")");
  return bio;
}

Cert read_cert(const std::string& path) {
  Bio bio = open(path);
  Cert cert(PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
  if (!cert) throw Error(path + ": not a PEM certificate (" + openssl_error("unreadable") + ")");
  return cert;
}

std::chrono::system_clock::time_point to_time_point(const ASN1_TIME* t) {
  std::tm tm{};
  if (ASN1_TIME_to_tm(t, &tm) != 1) return {};
  return std::chrono::system_clock::from_time_t(timegm(&tm));
}

std::string common_name(X509* cert) {
  char buf[256] = {};
  const int n = X509_NAME_get_text_by_NID(X509_get_subject_name(cert), NID_commonName, buf, sizeof buf);
  return n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string();
}

std::string required(const fs::path& dir, const char* file, const std::string& what) {
  const fs::path p = dir / file;
  if (!fs::is_regular_file(p)) {
    throw Error(p.string() + ": missing (" + what + "); a participant's directory is written by " +
                "`onav-security init` (the server's) or `onav-security add-agent` (an agent's)");
  }
  return p.string();
}

}  // namespace

std::string security_plugin_dir() {
  const char* env = std::getenv("ONAV_DDS_SECURITY_PLUGINS");
  if (env != nullptr && env[0] != '\0') return env;
  return "/usr/lib/x86_64-linux-gnu/libddsc0debian";
}

void check_identity_name(const std::string& name) {
  const bool ok = !name.empty() && name.size() <= 32 && std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_';
  });
  if (!ok) throw Error("identity name '" + name + "': use 1-32 of [A-Za-z0-9_-]");
}

std::string format_utc(std::chrono::system_clock::time_point t) {
  const std::time_t s = std::chrono::system_clock::to_time_t(t);
  std::tm tm{};
  gmtime_r(&s, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return buf;
}

Security load_security(const std::string& dir_arg) {
  std::error_code ec;
  const fs::path dir = fs::absolute(dir_arg, ec);
  if (ec || !fs::is_directory(dir)) {
    throw Error("security directory " + dir_arg + ": not a directory (written by onav-security)");
  }
  Security s;
  s.dir = dir.string();
  s.identity_ca = required(dir, "identity_ca.pem", "the organiser's CA certificate");
  s.identity_certificate = required(dir, "identity.pem", "this participant's certificate");
  s.private_key = required(dir, "identity.key", "this participant's private key");
  s.governance = required(dir, "governance.p7s", "the signed governance");
  s.permissions = required(dir, "permissions.p7s", "this participant's signed permissions");
  if (fs::is_regular_file(dir / "crl.pem")) s.crl = (dir / "crl.pem").string();

  const Cert ca = read_cert(s.identity_ca);
  const Cert cert = read_cert(s.identity_certificate);
  const std::string& id = s.identity_certificate;
  if (X509_verify(cert.get(), X509_get0_pubkey(ca.get())) != 1) {
    ERR_clear_error();
    throw Error(id + ": not signed by the CA in " + s.identity_ca + " (an identity of another organiser?)");
  }
  s.not_after = to_time_point(X509_get0_notAfter(cert.get()));
  if (X509_cmp_current_time(X509_get0_notAfter(cert.get())) <= 0) {
    throw Error(id + ": expired on " + format_utc(s.not_after) +
                " (its notAfter); ask the organiser for a new identity (onav-security add-agent)");
  }
  if (X509_cmp_current_time(X509_get0_notBefore(cert.get())) > 0) {
    throw Error(id + ": not valid before " + format_utc(to_time_point(X509_get0_notBefore(cert.get()))) +
                " (its notBefore; is this machine's clock right?)");
  }
  s.name = common_name(cert.get());
  try {
    check_identity_name(s.name);
  } catch (const Error& e) {
    throw Error(id + ": its subject's CN: " + e.what());
  }
  {
    Bio bio = open(s.private_key);
    const Key key(PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr));
    if (!key) throw Error(s.private_key + ": not a PEM private key (" + openssl_error("unreadable") + ")");
    if (X509_check_private_key(cert.get(), key.get()) != 1) {
      ERR_clear_error();
      throw Error(s.private_key + ": not the key of " + id);
    }
  }
  if (!s.crl.empty()) {
    Bio bio = open(s.crl);
    const Crl crl(PEM_read_bio_X509_CRL(bio.get(), nullptr, nullptr, nullptr));
    if (!crl) throw Error(s.crl + ": not a PEM certificate revocation list (" + openssl_error("unreadable") + ")");
    if (X509_CRL_verify(crl.get(), X509_get0_pubkey(ca.get())) != 1) {
      ERR_clear_error();
      throw Error(s.crl + ": not signed by the CA in " + s.identity_ca);
    }
    X509_REVOKED* revoked = nullptr;
    if (X509_CRL_get0_by_cert(crl.get(), &revoked, cert.get()) == 1) {
      throw Error(id + ": revoked by the CA (listed in " + s.crl + ")");
    }
  }
  return s;
}

std::vector<std::pair<std::string, std::string>> security_properties(const Security& s) {
  const std::string plugins = security_plugin_dir();
  const auto file = [](const std::string& path) { return "file:" + path; };
  std::vector<std::pair<std::string, std::string>> p = {
      {"dds.sec.auth.library.path", plugins + "/libdds_security_auth.so"},
      {"dds.sec.auth.library.init", "init_authentication"},
      {"dds.sec.auth.library.finalize", "finalize_authentication"},
      {"dds.sec.crypto.library.path", plugins + "/libdds_security_crypto.so"},
      {"dds.sec.crypto.library.init", "init_crypto"},
      {"dds.sec.crypto.library.finalize", "finalize_crypto"},
      {"dds.sec.access.library.path", plugins + "/libdds_security_ac.so"},
      {"dds.sec.access.library.init", "init_access_control"},
      {"dds.sec.access.library.finalize", "finalize_access_control"},
      {"dds.sec.auth.identity_ca", file(s.identity_ca)},
      {"dds.sec.auth.identity_certificate", file(s.identity_certificate)},
      {"dds.sec.auth.private_key", file(s.private_key)},
      {"dds.sec.access.permissions_ca", file(s.identity_ca)},
      {"dds.sec.access.governance", file(s.governance)},
      {"dds.sec.access.permissions", file(s.permissions)},
  };
  if (!s.crl.empty()) p.emplace_back("org.eclipse.cyclonedds.sec.auth.crl", file(s.crl));
  return p;
}

}  // namespace onav::dds
