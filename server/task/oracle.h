// In-process agents for evaluating the harness itself: the shortest-path oracle (privileged:
// it reads the environment's navmesh and view points, so it is never exposed to agents in
// challenge mode; it exists to prove the harness right), and the random and forward
// baselines. Agents that play over DDS live in agent/.
#pragma once

#include <cstdint>
#include <memory>
#include <random>
#include <string>

#include "server/task/env.h"

namespace onav::task {

class InProcessAgent {
 public:
  virtual ~InProcessAgent() = default;
  virtual std::string name() const = 0;
  // Called after Environment::reset.
  virtual void reset(const Environment& env) = 0;
  virtual Action act(const Environment& env) = 0;
};

// Follows the shortest path to the nearest view point with the agent's own discrete actions:
// an A* search over the poses MOVE_FORWARD / TURN_LEFT / TURN_RIGHT reach (forward moves
// predicted exactly by the environment's body), guided by the geodesic distance, then STOP
// once the distance to the goal is under the success distance.
std::unique_ptr<InProcessAgent> make_oracle();
// Uniform over MOVE_FORWARD / TURN_LEFT / TURN_RIGHT (and the tilts with 6 actions), STOP with
// the given probability per step; seeded from `seed` and the episode id.
std::unique_ptr<InProcessAgent> make_random(uint64_t seed, float stop_probability = 0.01f);
// Always MOVE_FORWARD (turns left after a collision), never STOP.
std::unique_ptr<InProcessAgent> make_forward();

// "oracle", "random", "forward"; throws onav::Error for anything else, listing the names.
std::unique_ptr<InProcessAgent> make_agent(const std::string& name, uint64_t seed);

}  // namespace onav::task
