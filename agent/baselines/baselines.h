// Baseline agents (common/agent.h): they see only observations, so the same two play over DDS
// (onav-agent --baseline) and in process (onav-eval --agent).
//   random:  uniform over the non-STOP actions of the session's action space, STOP with a
//            small probability per step; seeded from the seed and the episode id, so a run
//            replays exactly.
//   forward: MOVE_FORWARD, TURN_LEFT after a collision. The protocol sends no collision flag,
//            so a collision is read from the gps: a MOVE_FORWARD that moved the agent less
//            than 80 % of the forward step (0.25 m) was blocked (sliding is off in every
//            served mode, so a blocked move stops at the contact). Never calls STOP.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "common/agent.h"

namespace onav::agent {

std::unique_ptr<Agent> make_random(uint64_t seed, float stop_probability = 0.01f);
std::unique_ptr<Agent> make_forward(float forward_step = 0.25f);

// "random" or "forward"; throws onav::Error for anything else, naming the choices.
std::unique_ptr<Agent> make_baseline(const std::string& name, uint64_t seed, float stop_probability);

}  // namespace onav::agent
