// What onav-agent plays: an agent sees only what the server sends (agent/client/observation.h),
// like any submission, and answers each observation with an action. The baselines
// (agent/baselines) and the paper's policy (agent/policy/policy_agent.h) implement it.
#pragma once

#include <cstdint>
#include <string>

#include "agent/client/observation.h"

namespace onav::agent {

class Agent {
 public:
  virtual ~Agent() = default;
  virtual std::string name() const = 0;
  // Called once the session is open, before the first episode starts. Throws onav::Error when
  // the agent cannot play the session (the message names what does not fit), so that a
  // refusal costs no episode.
  virtual void begin(const client::SessionInfo& /*session*/) {}
  // Called after each reset, before the first act().
  virtual void reset(const client::SessionInfo& session, const client::EpisodeInfo& episode,
                     const client::Observation& first) = 0;
  // The next action id, 0..session.num_actions - 1.
  virtual int act(const client::Observation& observation) = 0;
};

// The seed of one episode: the run's seed xor FNV-1a 64 of "<scene_id>/<episode_id>" (the same
// on every platform), so an episode replays exactly whichever episodes ran before it.
inline uint64_t episode_seed(uint64_t seed, const client::EpisodeInfo& episode) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (const unsigned char c : episode.scene_id + "/" + episode.episode_id) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return seed ^ h;
}

}  // namespace onav::agent
