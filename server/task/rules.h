// The rules of an ObjectNav episode (spec/CHALLENGE.md) and the three modes of DESIGN.md:
//   challenge: scoring submissions (no semantics, 2-D gps, sliding off)
//   gt:        the paper's "with ground-truth segmentation" evaluations (+ semantics)
//   train:     the trainer, in process (semantics, 3-D gps, sliding configurable, 240x320)
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace onav::task {

enum class Action : int {
  kStop = 0,
  kMoveForward = 1,
  kTurnLeft = 2,
  kTurnRight = 3,
  kLookUp = 4,
  kLookDown = 5,
};
std::string_view action_name(Action action);  // "STOP", "MOVE_FORWARD", ...

enum class Mode { kChallenge, kGt, kTrain };
std::string_view mode_name(Mode mode);        // "challenge", "gt", "train"
// nullopt for anything but the three names.
std::optional<Mode> mode_from_name(std::string_view name);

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

// Throws onav::Error naming the field when a configuration is out of range (num_actions not 4
// or 6, non-positive sizes, semantics in challenge mode, sliding in challenge mode, ...).
void check(const TaskConfig& config);

}  // namespace onav::task
