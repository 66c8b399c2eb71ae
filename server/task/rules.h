// The rules of an ObjectNav episode (spec/CHALLENGE.md) and the configuration of each mode
// (onav::Mode, common/vocabulary.h).
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "common/vocabulary.h"

namespace onav::task {

// How MOVE_FORWARD moves the agent.
enum class Motion {
  kHabitat,  // habitat-sim's: the navmesh alone (try_step_no_sliding, or moveAlongSurface with
             // sliding); the agent stands at the navmesh polygon's height; the ODE body only
             // measures where it would intersect the scene (TraceStep::intersects)
  kPhysics,  // onav's: each 2 cm on the navmesh and the ODE cylinder clear of the scene; the
             // agent stands on the scene's surface (training and research; not in challenge
             // or gt mode)
};

// How distance_to_goal is computed.
enum class Geodesic {
  kHabitat,  // habitat-sim 0.1.7's (NavQuery::habitat_geodesic_distance): its Detour limits and
             // +inf cases, recomputed when not allclose(prev, cur, atol=1e-4)
  kExact,    // onav's better search (NavQuery::geodesic_distance): larger limits, unsnappable
             // view points dropped, recomputed when the agent moved more than 1e-4 m (not in
             // challenge mode)
};

// The names a configuration or results.json uses: "habitat" / "physics", "habitat" / "exact";
// parse_* throw onav::Error naming the value and the choices.
std::string_view motion_name(Motion m);
std::string_view geodesic_name(Geodesic g);
Motion parse_motion(std::string_view name);
Geodesic parse_geodesic(std::string_view name);

struct Rules {
  int max_steps = 500;                 // every action, STOP included, is a step
  float success_distance = 0.1f;       // metres to the nearest view point, strictly less
  int num_actions = 6;                 // 4 (ids 0..3) or 6
  float forward_step = 0.25f;          // metres
  float turn_angle = 0.52359878f;      // radians (30 deg)
  float tilt_angle = 0.52359878f;      // radians (30 deg); habitat put no limit on the pitch
  bool sliding = false;                // the challenge: off
  Motion motion = Motion::kHabitat;    // the challenge's
  Geodesic geodesic = Geodesic::kHabitat;  // the challenge's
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

// The configuration of a mode: challenge 640x480 no semantics 2-D gps sliding off, habitat
// motion and geodesic; gt the same plus semantics; train 320x240, semantics, 3-D gps, sliding
// off (a training option), habitat motion, the exact geodesic (as the trainer had it).
TaskConfig config_for(Mode mode);

// What an agent is told of a session in this configuration (hello's reply; in process, the
// same): sensors and rules; `session`, `server` and `num_episodes` are left for the caller.
// Semantics are never announced in challenge mode.
SessionInfo session_info(const TaskConfig& config);

// Throws onav::Error naming the field when a configuration is out of range (num_actions not 4
// or 6, non-positive sizes, semantics in challenge mode, sliding in challenge mode, physics
// motion in challenge or gt mode, the exact geodesic in challenge mode, ...).
void check(const TaskConfig& config);

}  // namespace onav::task
