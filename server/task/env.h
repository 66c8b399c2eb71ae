// One ObjectNav environment (DESIGN.md, "The data flow of one step"): the shared, immutable
// scene and a small per-episode state. reset() places the agent at an episode's start; step()
// applies an action (body, turn, tilt), renders the sensors, and updates the metrics exactly as
// spec/CHALLENGE.md defines them. One Environment belongs to one thread (it owns a navmesh
// query, an ODE body and uses one renderer).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <Eigen/Core>

#include "server/sim/body.h"
#include "server/sim/navmesh.h"
#include "server/sim/pose.h"
#include "server/sim/renderer.h"
#include "server/sim/scene.h"
#include "server/task/rules.h"

namespace onav::task {

// An episode resolved against its scene: everything reset() needs.
struct EpisodeSpec {
  std::string episode_id;
  std::string scene_id;
  sim::AgentPose start;                     // world frame; rotation a yaw about +y
  int goal_category = 0;                    // task category id, 0..20
  std::vector<uint32_t> goal_object_ids;    // every instance of the category in the scene
  std::vector<Eigen::Vector3f> view_points; // of all of them, world frame
};

// What the agent perceives after a reset or a step. Rows top to bottom.
struct Observation {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;          // (height x width x 3)
  std::vector<float> depth;          // (height x width) (clip(z, min, max) - min) / (max - min),
                                     // 0 where no geometry was hit
  std::vector<int32_t> semantic;     // (height x width) mpcat40 id per pixel (0 = void or no
                                     // geometry); empty unless the mode allows semantics
  std::array<float, 3> gps = {0, 0, 0};  // 2-D: [forward, right, 0] ([-p.z, p.x]); 3-D: [x, y, z]
  int gps_size = 2;                  // 2 or 3
  float compass = 0;                 // radians in [-pi, pi], positive to the left of the start
  int64_t objectgoal = 0;            // the task category id
};

// One step of an episode's trace (after the action).
struct TraceStep {
  int step = 0;                      // 1-based
  Action action = Action::kStop;
  Eigen::Vector3f position = Eigen::Vector3f::Zero();  // world frame, metres
  float yaw = 0;                     // radians
  float pitch = 0;                   // radians
  bool collided = false;
  float distance_to_goal = 0;        // metres (+inf when unreachable)
  float sge = 0;                     // fraction of the frame's pixels of the goal category
                                     // (ground truth, in every mode; in modes without
                                     // semantics from every second row and column)
  int voxel_visits = 0;              // steps spent in the current 2.5 m voxel, this one included
  int voxels = 0;                    // distinct 2.5 m voxels visited so far
  int cells = 0;                     // distinct 0.5 m cells visited so far (x-z cells, one
                                     // layer per 2.5 m of height, episode frame)
};

// The metrics of an episode (spec/CHALLENGE.md, "Episode end and metrics").
struct EpisodeMetrics {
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
  float max_sge = 0;
  int anomalies = 0;           // moves whose end could not be snapped to the navmesh, ...
};

// The result of one step.
struct StepResult {
  bool done = false;           // STOP was called or the step limit reached
  bool collided = false;
  float reward_success = 0;    // 1 when this step ended the episode successfully
};

class Environment {
 public:
  // `renderer` must outlive the environment and be used from this thread only.
  Environment(const TaskConfig& config, sim::Renderer* renderer);
  ~Environment();
  Environment(const Environment&) = delete;
  Environment& operator=(const Environment&) = delete;

  const TaskConfig& config() const { return config_; }

  // Starts an episode: snaps the start onto the navmesh (an anomaly when it is off by more
  // than 0.2 m), computes d0, renders the first observation. Throws onav::Error naming the
  // episode when its category is out of range or it has no view points.
  const Observation& reset(std::shared_ptr<const sim::Scene> scene, const EpisodeSpec& episode);

  // Applies an action. Throws onav::Error for an action outside the action space or a step
  // after the episode ended (the state does not change).
  StepResult step(Action action);

  const Observation& observation() const { return obs_; }
  // The metrics so far (final once done()).
  const EpisodeMetrics& metrics() const { return metrics_; }
  const std::vector<TraceStep>& trace() const { return trace_; }
  bool done() const { return done_; }
  const sim::AgentPose& pose() const { return pose_; }
  float pitch() const { return pitch_; }
  const EpisodeSpec& episode() const { return episode_; }
  const sim::Scene& scene() const { return *scene_; }
  const sim::NavQuery& nav() const { return *nav_; }

  // Privileged, for the oracle only (never reachable by an agent): where MOVE_FORWARD would
  // take the body from `pose` under this episode's rules. Changes nothing.
  sim::MoveResult predict_forward(const sim::AgentPose& pose) const;

 private:
  void observe();
  void update_distance(bool moved);
  void visit();

  TaskConfig config_;
  sim::Renderer* renderer_;
  std::shared_ptr<const sim::Scene> scene_;
  std::unique_ptr<sim::NavQuery> nav_;
  sim::NavGoals goals_;                            // the view points, snapped once
  std::shared_ptr<const sim::BodyWorld> body_world_;
  std::unique_ptr<sim::Body> body_;
  EpisodeSpec episode_;
  sim::AgentPose pose_;
  float pitch_ = 0;
  bool done_ = true;
  int goal_mpcat40_ = 0;
  EpisodeMetrics metrics_;
  std::vector<TraceStep> trace_;
  Observation obs_;
  sim::Frame frame_;
  std::unordered_map<int64_t, int> voxel_visits_;  // 2.5 m voxel -> steps spent in it
  std::unordered_set<int64_t> cells_;              // 0.5 m cells visited
  int current_voxel_visits_ = 0;
  float sge_ = 0;
};

// The challenge's sensors as pure functions (spec/CHALLENGE.md, "Agent and sensors").
// gps: p = rotate(q_start^-1, pos - start_pos); 2-D [-p.z, p.x], 3-D [p.x, p.y, p.z].
std::array<float, 3> gps(const sim::AgentPose& start, const Eigen::Vector3f& position, bool three_d);
// compass: h = rotate(q_agent^-1 * q_start, [0, 0, -1]); atan2(h.x, -h.z).
float compass(const sim::AgentPose& start, const Eigen::Quaternionf& rotation);
// depth: planar z (metres, 0 = no geometry) to the challenge's normalised value.
float normalise_depth(float z, float min_depth, float max_depth);
// SPL and soft SPL from their parts.
float spl(float success, float d0, float path_length);
float softspl(float distance_to_goal, float d0, float path_length);

}  // namespace onav::task
