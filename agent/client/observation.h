// What an agent receives from onav-server, as plain structs (no DDS type): the session's
// sensors and rules, the episode, each observation and an ended episode's metrics. Units SI
// (metres, radians); images row-major, rows top to bottom. docs/PROTOCOL.md has the wire form.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace onav::client {

enum class Mode { kChallenge, kGt, kTrain };

// The session, from hello: what the agent will see and the rules it plays by.
struct SessionInfo {
  std::string session;  // the server's id for this session
  std::string server;   // the server's id ("<host>:<pid>")
  uint32_t protocol_version = 0;
  Mode mode = Mode::kChallenge;        // challenge: no semantics; gt: ground-truth semantics
  int num_actions = 6;                 // 4 (ids 0..3: STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT) or
                                       // 6 (+ LOOK_UP, LOOK_DOWN)
  int width = 0, height = 0;           // pixels of rgb, depth and semantic
  float hfov = 0;                      // radians
  float min_depth = 0, max_depth = 0;  // metres; depth = (clip(z) - min) / (max - min)
  int gps_size = 2;                    // 2 ([forward, right]) or 3
  bool semantics = false;              // whether observations carry `semantic`
  int max_steps = 0;                   // every action, STOP included, is a step
  float success_distance = 0;          // metres
  size_t num_episodes = 0;             // available when the session opened
};

// The episode that reset() started.
struct EpisodeInfo {
  std::string episode_id;
  std::string scene_id;
  std::string object_category;  // the goal's name ("chair")
  int index = 0;                // 0-based, in this session's order
};

// One observation (server/task/env.h's, as the mode allows).
struct Observation {
  int width = 0, height = 0;             // pixels
  std::vector<uint8_t> rgb;              // (height x width x 3)
  std::vector<float> depth;              // (height x width) normalised to [0, 1], 0 = no geometry
  std::vector<int32_t> semantic;         // (height x width) mpcat40 ids; empty unless
                                         // SessionInfo::semantics
  std::array<float, 3> gps = {0, 0, 0};  // episode frame, metres; gps_size of them are used:
                                         // 2-D [forward, right] from the start, 3-D [x, y, z]
  int gps_size = 2;
  float compass = 0;       // radians in [-pi, pi], positive to the left of the start
  int64_t objectgoal = 0;  // the goal's category id, 0..20
  int step = 0;            // actions taken so far in the episode
};

// The metrics of an ended episode (spec/CHALLENGE.md).
struct Metrics {
  float distance_to_goal = 0;  // metres, at the end; +inf when no view point is reachable
  float success = 0;           // 0 or 1
  float spl = 0;
  float softspl = 0;
  float d0 = 0;           // metres, the distance at reset
  int steps = 0;          // STOP included
  float path_length = 0;  // metres
  int collisions = 0;
  int coverage_voxels = 0;  // distinct 2.5 m voxels visited
  int coverage_cells = 0;   // distinct 0.5 m cells visited
  bool called_stop = false;
  float max_sge = 0;
  int anomalies = 0;
};

}  // namespace onav::client
