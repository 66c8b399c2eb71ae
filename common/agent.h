// What plays an episode: an agent sees only an observation (common/vocabulary.h), like any
// submission, and answers each with an action. The same interface plays over DDS (onav-agent,
// through agent/client) and in process (service::play, the trainer's evaluation); the baselines
// (agent/baselines), the paper's policy (agent/policy/policy_agent.h) and, in process only, the
// privileged oracle (server/task/oracle.h) implement it.
#pragma once

#include <cstdint>
#include <string>

#include "common/vocabulary.h"

namespace onav {

class Agent {
 public:
  virtual ~Agent() = default;
  virtual std::string name() const = 0;
  // Called once the session is open, before the first episode starts. Throws onav::Error when
  // the agent cannot play the session (the message names what does not fit), so that a
  // refusal costs no episode.
  virtual void begin(const SessionInfo& /*session*/) {}
  // Called after each reset, before the first act().
  virtual void reset(const SessionInfo& session, const EpisodeInfo& episode, const Observation& first) = 0;
  // The next action, within the session's action space.
  virtual Action act(const Observation& observation) = 0;
};

// The seed of one episode: the run's seed xor FNV-1a 64 of the episode's opaque handle (the same
// on every platform and in every mode; "<scene_id>/<episode_id>" when a caller gives no handle),
// so an episode replays exactly whichever episodes ran before it.
uint64_t episode_seed(uint64_t seed, const EpisodeInfo& episode);

}  // namespace onav
