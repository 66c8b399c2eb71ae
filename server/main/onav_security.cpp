// onav-security: the organiser's identities for a secure evaluation (docs/SECURITY.md), minted
// with Debian's openssl command.
//   onav-security init DIR [--days N]        the CA, the domain's governance, the server's identity
//   onav-security add-agent DIR NAME [--days N | --not-before T --not-after T]
//                                            an agent's identity and permissions: DIR/agents/NAME,
//                                            the directory to hand that team (no CA key in it)
//   onav-security revoke DIR NAME            revokes NAME's certificate: the CA's list of revoked
//                                            certificates, copied to DIR/server/crl.pem (a
//                                            server started after this refuses NAME)
// DIR/ca holds the CA's key: keep it off every machine an agent runs on.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "common/check.h"
#include "common/duration.h"
#include "common/file.h"
#include "idl/security.h"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using onav::Error;

// the rules every participant's permissions and the governance apply to
constexpr int kMinDomain = 0;
constexpr int kMaxDomain = 230;
constexpr const char* kService = "objectnav";  // rpc::Options::service of onav-server/-agent

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// runs `openssl args...`; throws naming `step` and openssl's own words when it fails
void openssl(const std::string& step, const std::vector<std::string>& args) {
  const fs::path log = fs::temp_directory_path() / ("onav-security-" + std::to_string(::getpid()) + ".log");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  std::vector<std::string> argv_s = {"openssl"};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, "openssl", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    throw Error(step + ": cannot run openssl (" + std::strerror(rc) + "; scripts/setup installs it)");
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  const std::string said = read_text(log);
  fs::remove(log);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw Error(step + ": openssl failed: " + said);
  }
}

// "YYYY-MM-DDTHH:MM:SS" (permissions) from openssl's "YYYYMMDDHHMMSSZ"
std::string iso_from_openssl(const std::string& t) {
  if (t.size() != 15 || t.back() != 'Z') throw Error("time '" + t + "': use YYYYMMDDHHMMSSZ (UTC)");
  for (size_t i = 0; i < 14; ++i) {
    if (t[i] < '0' || t[i] > '9') throw Error("time '" + t + "': use YYYYMMDDHHMMSSZ (UTC)");
  }
  return t.substr(0, 4) + "-" + t.substr(4, 2) + "-" + t.substr(6, 2) + "T" + t.substr(8, 2) + ":" +
         t.substr(10, 2) + ":" + t.substr(12, 2);
}

std::string openssl_time(std::chrono::system_clock::time_point t) {
  return onav::format_utc(std::chrono::system_clock::to_time_t(t), "%Y%m%d%H%M%SZ");
}

struct Validity {
  std::string not_before;  // YYYYMMDDHHMMSSZ
  std::string not_after;
};

Validity validity_for_days(int days) {
  const auto now = std::chrono::system_clock::now();
  return {openssl_time(now - std::chrono::minutes(5)), openssl_time(now + std::chrono::hours(24) * days)};
}

std::string domains_xml() {
  return "<domains><id_range><min>" + std::to_string(kMinDomain) + "</min><max>" + std::to_string(kMaxDomain) +
         "</max></id_range></domains>";
}

// Discovery, liveliness and the topics' data encrypted (AES-GCM); submessages signed (GMAC), so
// nobody outside can inject or replay the protocol's heartbeats and acknowledgements; only
// authenticated participants join; every topic's readers and writers are access-controlled.
std::string governance_xml() {
  return R"(<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      )" + domains_xml() + R"(
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>SIGN</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
)";
}

// One grant: `name` may publish `pub_topic` in `pub_partition` and subscribe to `sub_topic` in
// `sub_partition` (patterns, as fnmatch), nothing else.
std::string permissions_xml(const std::string& name, const Validity& v, const std::string& pub_topic,
                            const std::string& pub_partition, const std::string& sub_topic,
                            const std::string& sub_partition) {
  return R"(<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170801/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name=")" + name + R"(">
      <subject_name>CN=)" + name + R"(</subject_name>
      <validity><not_before>)" + iso_from_openssl(v.not_before) + "</not_before><not_after>" +
         iso_from_openssl(v.not_after) + R"(</not_after></validity>
      <allow_rule>
        )" + domains_xml() + R"(
        <publish><topics><topic>)" + pub_topic + "</topic></topics><partitions><partition>" + pub_partition +
         R"(</partition></partitions></publish>
        <subscribe><topics><topic>)" + sub_topic + "</topic></topics><partitions><partition>" + sub_partition +
         R"(</partition></partitions></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
)";
}

struct Layout {
  fs::path root;
  fs::path ca() const { return root / "ca"; }
  fs::path ca_key() const { return ca() / "ca.key"; }
  fs::path ca_cert() const { return ca() / "ca.pem"; }
  fs::path config() const { return ca() / "openssl.cnf"; }
  fs::path crl() const { return ca() / "crl.pem"; }
  fs::path governance() const { return root / "governance.p7s"; }
  fs::path server() const { return root / "server"; }
  fs::path agent(const std::string& name) const { return root / "agents" / name; }
};

std::string ca_config(const Layout& l) {
  return "[ ca ]\ndefault_ca = onav\n\n[ onav ]\ndir = " + l.ca().string() +
         "\ndatabase = $dir/index.txt\nnew_certs_dir = $dir/issued\nserial = $dir/serial\n"
         "crlnumber = $dir/crlnumber\ncertificate = $dir/ca.pem\nprivate_key = $dir/ca.key\n"
         "default_md = sha256\ndefault_days = 365\ndefault_crl_days = 3650\npolicy = policy_cn\n"
         "unique_subject = no\ncopy_extensions = none\nx509_extensions = identity\n\n"
         "[ policy_cn ]\ncommonName = supplied\n\n"
         "[ identity ]\nbasicConstraints = CA:FALSE\nkeyUsage = digitalSignature\n";
}

void sign_document(const Layout& l, const fs::path& xml, const fs::path& p7s) {
  openssl("signing " + xml.string(), {"smime", "-sign", "-text", "-in", xml.string(), "-out", p7s.string(),
                                      "-signer", l.ca_cert().string(), "-inkey", l.ca_key().string()});
}

// a participant's directory: key, certificate signed by the CA, permissions, the CA and the
// governance beside them (what the participant needs and nothing of the CA's own)
void mint_participant(const Layout& l, const fs::path& dir, const std::string& name, const Validity& v,
                      const std::string& permissions) {
  fs::create_directories(dir);
  const fs::path key = dir / "identity.key";
  const fs::path csr = dir / "identity.csr";
  openssl("the key of " + name, {"genpkey", "-algorithm", "EC", "-pkeyopt", "ec_paramgen_curve:prime256v1",
                                 "-out", key.string()});
  fs::permissions(key, fs::perms::owner_read | fs::perms::owner_write);
  openssl("the request of " + name,
          {"req", "-new", "-key", key.string(), "-subj", "/CN=" + name, "-out", csr.string()});
  openssl("the certificate of " + name,
          {"ca", "-batch", "-notext", "-config", l.config().string(), "-in", csr.string(), "-out",
           (dir / "identity.pem").string(), "-startdate", v.not_before, "-enddate", v.not_after});
  fs::remove(csr);
  onav::write_file_atomically(dir / "permissions.xml", permissions);
  sign_document(l, dir / "permissions.xml", dir / "permissions.p7s");
  fs::copy_file(l.ca_cert(), dir / "identity_ca.pem", fs::copy_options::overwrite_existing);
  fs::copy_file(l.governance(), dir / "governance.p7s", fs::copy_options::overwrite_existing);
}

void write_crl(const Layout& l) {
  openssl("the revocation list", {"ca", "-gencrl", "-config", l.config().string(), "-out", l.crl().string()});
  fs::copy_file(l.crl(), l.server() / "crl.pem", fs::copy_options::overwrite_existing);
}

void init(const Layout& l, int days) {
  if (fs::exists(l.ca())) {
    throw Error(l.ca().string() + ": exists already (a CA is minted once; add agents with add-agent)");
  }
  fs::create_directories(l.ca() / "issued");
  fs::permissions(l.ca(), fs::perms::owner_all);
  onav::write_file_atomically(l.config(), ca_config(l));
  onav::write_file_atomically(l.ca() / "index.txt", "");
  onav::write_file_atomically(l.ca() / "serial", "1000\n");
  onav::write_file_atomically(l.ca() / "crlnumber", "1000\n");
  openssl("the CA's key", {"genpkey", "-algorithm", "EC", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-out",
                           l.ca_key().string()});
  fs::permissions(l.ca_key(), fs::perms::owner_read | fs::perms::owner_write);
  openssl("the CA's certificate", {"req", "-x509", "-new", "-key", l.ca_key().string(), "-subj",
                                   "/O=onav/CN=onav evaluation CA", "-days", std::to_string(days), "-out",
                                   l.ca_cert().string()});
  onav::write_file_atomically(l.root / "governance.xml", governance_xml());
  sign_document(l, l.root / "governance.xml", l.governance());
  const std::string service = kService;
  const Validity v = validity_for_days(days);
  mint_participant(l, l.server(), "server", v,
                   permissions_xml("server", v, "onav_" + service + "_reply", "onav." + service + ".*",
                                   "onav_" + service + "_request", "onav." + service + ".request.*"));
  write_crl(l);
}

void add_agent(const Layout& l, const std::string& name, const Validity& v) {
  onav::dds::check_identity_name(name);
  if (name == "server") throw Error("identity name 'server' is the server's");
  if (!fs::exists(l.ca_key())) throw Error(l.ca_key().string() + ": missing (run onav-security init " + l.root.string() + " first)");
  if (fs::exists(l.agent(name))) throw Error(l.agent(name).string() + ": exists already (revoke it, or choose another name)");
  const std::string service = kService;
  mint_participant(l, l.agent(name), name, v,
                   permissions_xml(name, v, "onav_" + service + "_request", "onav." + service + ".request." + name + ".*",
                                   "onav_" + service + "_reply", "onav." + service + "." + name + ".*"));
}

void revoke(const Layout& l, const std::string& name) {
  onav::dds::check_identity_name(name);
  const fs::path cert = l.agent(name) / "identity.pem";
  if (!fs::exists(cert)) throw Error(cert.string() + ": missing (no agent '" + name + "' in " + l.root.string() + ")");
  openssl("revoking " + name, {"ca", "-config", l.config().string(), "-revoke", cert.string()});
  write_crl(l);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("onav-security: the CA, identities and permissions of a secure evaluation (docs/SECURITY.md)");
  app.require_subcommand(1);
  std::string dir, name, not_before, not_after;
  int days = 365;

  CLI::App* init_cmd = app.add_subcommand("init", "mint the CA, the governance and the server's identity in DIR");
  init_cmd->add_option("dir", dir, "the directory (DIR/server: the server's --security)")->required();
  init_cmd->add_option("--days", days, "validity of the CA and the server's identity")->capture_default_str()->check(CLI::Range(1, 36500));

  CLI::App* add_cmd = app.add_subcommand("add-agent", "mint an agent's identity and permissions in DIR/agents/NAME");
  add_cmd->add_option("dir", dir, "the directory of onav-security init")->required();
  add_cmd->add_option("name", name, "the agent's name (its client keys begin with it): [A-Za-z0-9_-], 1-32")->required();
  CLI::Option* days_opt = add_cmd->add_option("--days", days, "validity from now")->capture_default_str()->check(CLI::Range(1, 36500));
  CLI::Option* nb = add_cmd->add_option("--not-before", not_before, "start of validity, YYYYMMDDHHMMSSZ (UTC)");
  CLI::Option* na = add_cmd->add_option("--not-after", not_after, "end of validity, YYYYMMDDHHMMSSZ (UTC)");
  nb->needs(na);
  na->needs(nb);
  days_opt->excludes(nb);

  CLI::App* revoke_cmd = app.add_subcommand("revoke", "revoke an agent: the CA's revocation list, copied to DIR/server/crl.pem");
  revoke_cmd->add_option("dir", dir, "the directory of onav-security init")->required();
  revoke_cmd->add_option("name", name, "the agent's name")->required();
  CLI11_PARSE(app, argc, argv);

  try {
    const Layout layout{fs::absolute(dir)};
    if (init_cmd->parsed()) {
      init(layout, days);
      std::printf("onav-security: CA, governance and the server's identity in %s (keep %s to yourself)\n",
                  layout.root.c_str(), layout.ca().c_str());
    } else if (add_cmd->parsed()) {
      Validity v = validity_for_days(days);
      if (!not_before.empty()) {
        (void)iso_from_openssl(not_before);
        (void)iso_from_openssl(not_after);
        v = {not_before, not_after};
      }
      add_agent(layout, name, v);
      std::printf("onav-security: agent '%s' in %s (valid %s to %s)\n", name.c_str(), layout.agent(name).c_str(),
                  v.not_before.c_str(), v.not_after.c_str());
    } else if (revoke_cmd->parsed()) {
      revoke(layout, name);
      std::printf("onav-security: '%s' revoked; restart the server to apply %s\n", name.c_str(),
                  (layout.server() / "crl.pem").c_str());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "onav-security: %s\n", e.what());
    return 1;
  }
  return 0;
}
