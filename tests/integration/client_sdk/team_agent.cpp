// The smallest agent a team writes against the client library (agent/client/env_client.h):
// connects, plays forward until each episode ends, and says goodbye. With --expect-no-server it
// checks instead that connecting where no server runs fails with the library's clear error.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "agent/client/env_client.h"
#include "common/check.h"

int main(int argc, char** argv) {
  const unsigned domain = argc > 1 ? static_cast<unsigned>(std::atoi(argv[1])) : 0;
  const bool expect_no_server = argc > 2 && std::strcmp(argv[2], "--expect-no-server") == 0;
  onav::client::EnvClient env;
  try {
    env.connect(domain, "team-agent", expect_no_server ? 2.0 : 60.0);
    int episodes = 0;
    while (env.reset()) {
      while (!env.step(onav::Action::kMoveForward)) {
      }
      ++episodes;
    }
    env.goodbye();
    std::printf("team-agent: %d episodes\n", episodes);
    return expect_no_server ? 1 : 0;
  } catch (const onav::Error& e) {
    std::printf("team-agent: %s\n", e.what());
    return expect_no_server && std::string(e.what()).find("no server answered") != std::string::npos ? 0 : 1;
  }
}
