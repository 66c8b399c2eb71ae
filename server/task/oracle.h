// The shortest-path oracle, an Agent with privileged access: it reads the environment's
// navmesh, pose and view points, so it plays in process only (never over DDS, never in a
// submission). It exists to prove the harness right: on any playable episode it succeeds.
// The baselines (random, forward) see only observations and live in agent/baselines, used
// by onav-eval and onav-agent alike.
#pragma once

#include <memory>

#include "common/agent.h"
#include "server/task/env.h"

namespace onav::task {

// Follows the shortest path to the nearest view point with the agent's own discrete actions:
// an A* search over the poses MOVE_FORWARD / TURN_LEFT / TURN_RIGHT reach (forward moves
// predicted exactly by the environment's body), guided by the geodesic distance, then STOP
// once the distance to the goal is under the success distance. `env` is the environment the
// oracle's episodes are played in; it must outlive the oracle.
std::unique_ptr<Agent> make_oracle(const Environment* env);

}  // namespace onav::task
