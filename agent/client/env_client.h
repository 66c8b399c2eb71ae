// The client every agent links to talk to onav-server over DDS (docs/PROTOCOL.md), in the
// shape of the challenge's remote environment:
//
//   onav::client::EnvClient env;
//   env.connect(domain, "my-agent", 30);        // hello: the session, sensors and rules
//   while (env.reset()) {                        // false once the server has no episode left
//     bool done = false;
//     while (!done) done = env.step(policy(env.observation()));
//     report(env.metrics());
//   }
//   env.goodbye();
//
// Every call waits up to ClientOptions::call_timeout_s for its reply (re-sending on the same
// sequence number meanwhile) and throws onav::Error when none comes, or when the server
// refuses the call (the message names the call, the status and the server's reason). After
// connect() every request goes to the server that answered hello.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "agent/client/observation.h"

namespace onav::client {

struct ClientOptions {
  double call_timeout_s = 60;       // per call (a first reset in a scene loads it)
  double retry_interval_s = 1.0;    // re-send an unanswered request this often
  double liveliness_lease_s = 2.0;  // the server notices a dead agent about this long after
  bool wait_when_full = false;      // connect: on STATUS_SERVER_FULL say hello again every 0.5 s
                                    // until its timeout (the server's sessions free up)
  std::string security_dir;         // DDS Security as this identity (a directory of
                                    // onav-security add-agent, checked at connect); empty: none
};

class EnvClient {
 public:
  explicit EnvClient(ClientOptions options = {});
  // Says goodbye if the session is still open (errors ignored).
  ~EnvClient();
  EnvClient(const EnvClient&) = delete;
  EnvClient& operator=(const EnvClient&) = delete;

  // Joins DDS `domain` (Cyclone's configuration: CYCLONEDDS_URI, else onav's loopback
  // default) and opens a session as `agent`. Throws onav::Error "no server answered on
  // domain N within T s (...)" when no server answers within `timeout_s`, or the server's
  // refusal (STATUS_SERVER_FULL, STATUS_VERSION_MISMATCH).
  const SessionInfo& connect(uint32_t domain, const std::string& agent, double timeout_s);

  // The episodes the server can still serve (not recorded, not being run).
  size_t num_episodes();
  // Starts the next episode: true with its first observation, false when none is left.
  bool reset();
  // Takes an action (within the session's action space; the server refuses others); true when
  // it ended the episode (STOP or the step limit), with the episode's metrics then in metrics().
  bool step(Action action);
  // Whether the current episode has ended (asks the server).
  bool episode_over();
  // Closes the session; an episode in flight is recorded as failed ("agent left").
  void goodbye();
  // Closes the session saying why this agent cannot play it (Agent::begin's error: the mode,
  // the action space). A server none of whose agents has started an episode ends its run with
  // the reason (exit 4) instead of waiting for agents that would refuse too.
  void refuse(const std::string& reason);

  bool connected() const;
  const SessionInfo& session() const;
  const EpisodeInfo& episode() const;
  // The latest observation (reset's or step's): views of the reply's buffers, which the next
  // call reuses (so a step loop copies and allocates nothing).
  const Observation& observation() const;
  // The metrics of the last ended episode (from the reply that ended it; asks the server when
  // this client has none). Throws onav::Error when no episode has ended in this session.
  const Metrics& metrics();

  // The transport's counters: requests re-sent, replies dropped.
  uint64_t resent() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace onav::client
