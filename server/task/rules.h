// The rules of an ObjectNav episode (spec/CHALLENGE.md) and the configuration of each mode
// (onav::Mode, common/vocabulary.h).
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "common/vocabulary.h"

namespace onav::task {

struct Rules {
  int max_steps = 500;                 // every action, STOP included, is a step
  float success_distance = 0.1f;       // metres to the nearest view point, strictly less
  int num_actions = 6;                 // 4 (ids 0..3) or 6
  float forward_step = 0.25f;          // metres
  float turn_angle = 0.52359878f;      // radians (30 deg)
  float tilt_angle = 0.52359878f;      // radians (30 deg); habitat put no limit on the pitch
  bool sliding = false;                // the challenge: off
};

struct SensorSpec {
  int width = 640, height = 480;       // pixels
  float hfov = 1.37881011f;            // radians (79 deg)
  float min_depth = 0.5f, max_depth = 5.0f;  // metres; depth = (clip(z) - min) / (max - min)
  bool gps_3d = false;                 // [x, y, z] in the episode frame, else [-z, x]
  bool semantics = false;              // ground-truth categories per pixel
};

struct TaskConfig {
  Mode mode = Mode::kChallenge;
  Rules rules;
  SensorSpec sensors;
};

// The configuration of a mode: challenge 640x480 no semantics 2-D gps sliding off; gt the
// same plus semantics; train 320x240, semantics, 3-D gps, sliding off (a training option).
TaskConfig config_for(Mode mode);

// What an agent is told of a session in this configuration (hello's reply; in process, the
// same): sensors and rules; `session`, `server` and `num_episodes` are left for the caller.
// Semantics are never announced in challenge mode.
SessionInfo session_info(const TaskConfig& config);

// Throws onav::Error naming the field when a configuration is out of range (num_actions not 4
// or 6, non-positive sizes, semantics in challenge mode, sliding in challenge mode, ...).
void check(const TaskConfig& config);

}  // namespace onav::task
