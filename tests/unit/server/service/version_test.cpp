// The version a binary reports (results.json's server_version) is the commit it was built from:
// cmake/version.cmake writes it at every build, so a commit made after CMake configured the
// build directory still reaches the next build's binaries.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "server/service/run.h"

namespace onav::service {
namespace {

// `git describe` of the source tree as the build ran it, or "" outside a git checkout
std::string git_describe() {
  const std::string command = "git -C '" + std::string(ONAV_SOURCE_DIR) + "' describe --always --dirty --tags 2>/dev/null";
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return "";
  std::string out;
  char buffer[256];
  while (fgets(buffer, sizeof buffer, pipe)) out += buffer;
  if (pclose(pipe) != 0) return "";
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

TEST(VersionTest, NamesTheCommitTheBinaryWasBuiltFrom) {
  const std::string described = git_describe();
  if (described.empty()) GTEST_SKIP() << ONAV_SOURCE_DIR << " is not a git checkout: the version is the project's alone";
  EXPECT_EQ(std::string(version()), std::string(ONAV_PROJECT_VERSION) + "-g" + described);
}

}  // namespace
}  // namespace onav::service
