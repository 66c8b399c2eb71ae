// The words the server, the wire and every agent share (spec/CHALLENGE.md): the actions, the
// modes, an episode's metrics, the session and episode an agent is told about, and one
// observation. Each is one plain type, used on both sides of the IDL; idl/messages converts
// each to and from its wire form in exactly one place. Adding a metric is two edits: the field
// in `Metrics` below and its wire field (idl/objectnav.idl + idl/messages.cpp's two functions).
// Units SI (metres, radians); images row-major, rows top to bottom.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace onav {

// The challenge's action ids (4 actions: 0..3; 6 actions: 0..5).
enum class Action : int {
  kStop = 0,
  kMoveForward = 1,
  kTurnLeft = 2,
  kTurnRight = 3,
  kLookUp = 4,
  kLookDown = 5,
};
inline constexpr int kMaxActions = 6;
std::string_view action_name(Action action);  // "STOP", "MOVE_FORWARD", ...; "?" outside 0..5
// nullopt for anything but the six names.
std::optional<Action> action_from_name(std::string_view name);
// Whether `id` names an action of an action space of `num_actions` (4 or 6).
inline bool valid_action(int id, int num_actions) { return id >= 0 && id < num_actions; }
// "0..5 (0 STOP, 1 MOVE_FORWARD, ...)": an action space in words, for refusals.
std::string action_space(int num_actions);

//   challenge: scoring submissions (no semantics, 2-D gps, sliding off)
//   gt:        the paper's "with ground-truth segmentation" evaluations (+ semantics)
//   train:     the trainer, in process (semantics, 3-D gps, sliding configurable, 240x320)
enum class Mode { kChallenge, kGt, kTrain };
std::string_view mode_name(Mode mode);  // "challenge", "gt", "train"
// nullopt for anything but the three names.
std::optional<Mode> mode_from_name(std::string_view name);

// The metrics of an episode (spec/CHALLENGE.md, "Episode end and metrics").
struct Metrics {
  float distance_to_goal = 0;  // metres, at the end; +inf when no view point is reachable
  float success = 0;           // 1 iff STOP was called with distance_to_goal < success_distance
  float spl = 0;               // success * d0 / max(d0, path_length)
  float softspl = 0;           // max(0, 1 - d / d0) * d0 / max(d0, path_length)
  float d0 = 0;                // distance_to_goal at reset (live, not the file's)
  int steps = 0;               // actions taken, STOP included
  float path_length = 0;       // metres, sum of the displacements of the agent's positions
  int collisions = 0;
  int coverage_voxels = 0;     // distinct 2.5 m voxels visited (episode frame, floor)
  int coverage_cells = 0;      // distinct 0.5 m cells visited (x-z, episode frame, floor)
  bool called_stop = false;
  float max_sge = 0;           // the largest SGE of the episode's observations
  int anomalies = 0;           // moves whose end could not be snapped to the navmesh, ...
  int body_intersections = 0;  // steps after which the agent's body (the 0.88 x 0.18 m cylinder
                               // above the 0.2 m step height) intersects the scene's geometry:
                               // where habitat's navmesh-only motion lets it pass through
                               // furniture (0 under the physics motion but for a start inside)
};

// The session, from hello: what the agent will see and the rules it plays by.
struct SessionInfo {
  std::string session;  // the server's id for this session ("in-process" when played in process)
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

// The episode a reset started. In challenge mode an agent is told only `handle` and `index`
// (spec/CHALLENGE.md, "What the agent may know": an agent that knows its scene can use a map);
// gt and train modes also name the episode, its scene and its goal.
struct EpisodeInfo {
  std::string episode_id;       // empty in challenge mode
  std::string scene_id;         // empty in challenge mode
  std::string object_category;  // the goal's name ("chair"); empty in challenge mode
  int index = 0;                // 0-based, in this session's order
  std::string handle;           // opaque and the same for an episode whenever its split is run
                                // (16 hex digits): what agents seed from (episode_seed)
};

// One observation: the header (sizes, gps, compass, goal, step) and views of the images, which
// belong to whoever produced the observation (the environment's frame buffers, the client's
// reply buffers) and stay valid until its next reset or step. Copy the data to keep it.
struct Observation {
  int width = 0, height = 0;             // pixels
  std::span<const uint8_t> rgb;          // (height x width x 3)
  std::span<const float> depth;          // (height x width) normalised to [0, 1], 0 = no geometry
  std::span<const int32_t> semantic;     // (height x width) mpcat40 ids (0 = void); empty unless
                                         // the mode sends semantics
  std::array<float, 3> gps = {0, 0, 0};  // episode frame, metres; gps_size of them are used:
                                         // 2-D [forward, right] from the start ([-p.z, p.x]),
                                         // 3-D [x, y, z]
  int gps_size = 2;
  float compass = 0;       // radians in [-pi, pi], positive to the left of the start
  int64_t objectgoal = 0;  // the goal's category id, 0..20
  int step = 0;            // actions taken so far in the episode
};

}  // namespace onav
