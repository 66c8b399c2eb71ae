// idl/security.h: a participant's identity directory, checked before Cyclone sees it, each
// defect named; and Cyclone's own log routed and summarised (dds::route_cyclone_log). The
// directories are minted by the real onav-security (openssl).
#include "idl/security.h"

#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "common/check.h"
#include "idl/dds.h"
#include "tests/support/temp_dir.h"

#ifndef ONAV_SECURITY_BIN
#error "ONAV_SECURITY_BIN: the path of onav-security"
#endif

namespace onav {
namespace {

namespace fs = std::filesystem;

void mint(const std::string& args) {
  const std::string cmd = std::string(ONAV_SECURITY_BIN) + " " + args + " >/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

// the error load_security throws for `dir` ("" when it loads)
std::string load_error(const fs::path& dir) {
  try {
    (void)dds::load_security(dir.string());
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(SecurityTest, AnAgentsDirectoryLoadsAsItsName) {
  testing::TempDir tmp("security");
  const fs::path root = tmp.path() / "sec";
  mint("init " + root.string());
  mint("add-agent " + root.string() + " alice");
  const dds::Security s = dds::load_security((root / "agents" / "alice").string());
  EXPECT_EQ(s.name, "alice");
  EXPECT_TRUE(s.crl.empty());
  EXPECT_GT(s.not_after, std::chrono::system_clock::now() + std::chrono::hours(24 * 300));
  // the server's directory carries the revocation list
  const dds::Security server = dds::load_security((root / "server").string());
  EXPECT_EQ(server.name, "server");
  EXPECT_FALSE(server.crl.empty());
  // every file Cyclone is given exists, the plugins included
  for (const auto& [key, value] : dds::security_properties(server)) {
    if (key.find(".library.path") != std::string::npos || value.rfind("file:", 0) == 0) {
      const std::string path = value.rfind("file:", 0) == 0 ? value.substr(5) : value;
      EXPECT_TRUE(fs::exists(path)) << key << " = " << value;
    }
  }
}

TEST(SecurityTest, EachDefectIsNamed) {
  testing::TempDir tmp("security");
  const fs::path root = tmp.path() / "sec";
  const fs::path other = tmp.path() / "other";
  mint("init " + root.string());
  mint("init " + other.string());
  for (const char* a : {"alice", "bob", "dave", "other-ca", "wrong-key", "no-perms"}) {
    mint("add-agent " + root.string() + " " + a);
  }
  mint("add-agent " + root.string() + " carol --not-before 20200101000000Z --not-after 20210101000000Z");
  mint("add-agent " + root.string() + " future --not-before 20400101000000Z --not-after 20410101000000Z");
  mint("revoke " + root.string() + " dave");
  const auto agent = [&](const char* name) { return root / "agents" / name; };
  fs::copy_file(root / "server" / "crl.pem", agent("dave") / "crl.pem");
  fs::copy_file(other / "server" / "identity_ca.pem", agent("other-ca") / "identity_ca.pem",
                fs::copy_options::overwrite_existing);
  fs::copy_file(agent("bob") / "identity.key", agent("wrong-key") / "identity.key", fs::copy_options::overwrite_existing);
  fs::remove(agent("no-perms") / "permissions.p7s");

  const std::vector<std::pair<fs::path, std::string>> cases = {
      {agent("carol"), "identity.pem: expired on 2021-01-01 00:00:00 UTC"},
      {agent("future"), "identity.pem: not valid before 2040-01-01 00:00:00 UTC"},
      {agent("dave"), "identity.pem: revoked by the CA"},
      {agent("other-ca"), "identity.pem: not signed by the CA"},
      {agent("wrong-key"), "identity.key: not the key of"},
      {agent("no-perms"), "permissions.p7s: missing"},
      {tmp.path() / "nowhere", "not a directory"},
  };
  for (const auto& [dir, expected] : cases) {
    const std::string error = load_error(dir);
    EXPECT_NE(error.find(expected), std::string::npos) << dir << ": " << error;
  }
  EXPECT_EQ(load_error(agent("alice")), "");
}

TEST(SecurityTest, BadNamesAreRefused) {
  for (const char* bad : {"", "a.b", "a b", "*", "x/y", "0123456789012345678901234567890123"}) {
    EXPECT_THROW(dds::check_identity_name(bad), Error) << bad;
  }
  EXPECT_NO_THROW(dds::check_identity_name("team-7_b"));
}

// Cyclone refuses a participant whose certificate expired (bypassing load_security's own
// check): its log line reaches the sink once, the repeats are counted into the next line.
TEST(SecurityTest, CyclonesRepeatedLogLinesAreSummarised) {
  testing::TempDir tmp("security");
  const fs::path root = tmp.path() / "sec";
  mint("init " + root.string());
  mint("add-agent " + root.string() + " carol --not-before 20200101000000Z --not-after 20210101000000Z");
  dds::Security carol;
  const fs::path d = root / "agents" / "carol";
  carol.dir = d.string();
  carol.name = "carol";
  carol.identity_ca = (d / "identity_ca.pem").string();
  carol.identity_certificate = (d / "identity.pem").string();
  carol.private_key = (d / "identity.key").string();
  carol.governance = (d / "governance.p7s").string();
  carol.permissions = (d / "permissions.p7s").string();

  std::mutex mutex;
  std::vector<std::string> lines;
  dds::route_cyclone_log(
      [&](bool, const std::string& m) {
        std::lock_guard<std::mutex> lock(mutex);
        if (m.find("certificate has expired") != std::string::npos) lines.push_back(m);
      },
      0.5);
  const uint32_t domain = 10 + static_cast<uint32_t>(::getpid()) % 200;
  const auto attempt = [&] {
    try {
      dds::Participant p(domain, &carol);
      ADD_FAILURE() << "Cyclone took an expired certificate";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("DDS Security as 'carol'"), std::string::npos) << e.what();
    }
  };
  for (int i = 0; i < 3; ++i) attempt();
  {
    std::lock_guard<std::mutex> lock(mutex);
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_NE(lines[0].find("certificate has expired"), std::string::npos) << lines[0];
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  attempt();
  dds::route_cyclone_log(nullptr);
  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_NE(lines[1].find("(3 times in the last"), std::string::npos) << lines[1];
}

}  // namespace
}  // namespace onav
