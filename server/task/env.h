// One ObjectNav environment (DESIGN.md, "The data flow of one step"): the shared, immutable
// scene and a small per-episode state, in stages as MuJoCo steps (STYLE.md): reset() places the
// agent at an episode's start; step() applies an action (body, turn, tilt) and updates the
// metrics and the trace exactly as spec/CHALLENGE.md defines them; observe() renders the
// sensors. A caller may step many environments and then render them together, or plan without
// rendering at all. After the first episode in a scene, reset / step / observe allocate
// nothing. One Environment belongs to one thread (it owns a navmesh query, an ODE body and uses
// one renderer).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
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

// One step of an episode's trace (after the action).
struct TraceStep {
  int step = 0;                      // 1-based
  Action action = Action::kStop;
  Eigen::Vector3f position = Eigen::Vector3f::Zero();  // world frame, metres
  float yaw = 0;                     // radians
  float pitch = 0;                   // radians
  bool collided = false;
  bool intersects = false;           // the body (BodyParams' cylinder on the scene's surface
                                     // under the agent) intersects the scene's geometry
  float distance_to_goal = 0;        // metres (+inf when unreachable)
  float sge = 0;                     // fraction of the frame's pixels of the goal category
                                     // (ground truth, in every mode; in modes without
                                     // semantics from every second row and column); set by
                                     // the observe() after the step, 0 when none followed
  int voxel_visits = 0;              // steps spent in the current 2.5 m voxel, this one included
  int voxels = 0;                    // distinct 2.5 m voxels visited so far
  int cells = 0;                     // distinct 0.5 m cells visited so far (x-z cells, one
                                     // layer per 2.5 m of height, episode frame)
};

// The metrics of an episode are onav::Metrics (common/vocabulary.h); the observation is
// onav::Observation, whose images view this environment's frame buffers.

// The result of one step.
struct StepResult {
  bool done = false;           // STOP was called or the step limit reached
  bool collided = false;
  float reward_success = 0;    // 1 when this step ended the episode successfully
};

// Visit counts of integer 3-D cells, for at most a few thousand cells: an open-addressing
// table sized once, so counting allocates nothing in the step loop (an episode of 500 steps
// visits at most 501 cells).
class CellCounts {
 public:
  explicit CellCounts(size_t max_cells = 1024);
  void clear();
  // Adds `n` to the cell's count (0 registers it unvisited) and returns the new count.
  int add(int64_t key, int n = 1);
  size_t size() const { return size_; }

 private:
  std::vector<int64_t> keys_;
  std::vector<int> counts_;
  size_t size_ = 0;
};

class Environment {
 public:
  // `renderer` must outlive the environment and be used from this thread only.
  Environment(const TaskConfig& config, sim::Renderer* renderer);
  ~Environment();
  Environment(const Environment&) = delete;
  Environment& operator=(const Environment&) = delete;

  const TaskConfig& config() const { return config_; }

  // Starts an episode: under habitat motion at the file's start exactly, under physics on the
  // scene's surface under it (an anomaly when the start lies more than 0.2 m from the
  // navmesh's point there), computes d0. Renders nothing: call observe() for the first observation.
  // Throws onav::Error naming the episode when it cannot be played: its category is out of
  // range, it has no view points, its start is not near the navmesh, or no view point is
  // reachable (the environment then has no episode: done() is true).
  void reset(std::shared_ptr<const sim::Scene> scene, const EpisodeSpec& episode);

  // Applies an action: moves the body, updates the metrics and appends to the trace. Renders
  // nothing. Throws onav::Error for an action outside the action space or a step after the
  // episode ended (the state does not change).
  StepResult step(Action action);

  // Renders the sensors at the current pose and returns the observation (its images view this
  // environment's buffers, valid until the next observe()); updates the last trace step's SGE
  // and max_sge. Call after reset() and after each step() whose observation is wanted.
  const Observation& observe();

  // The last observe()'s observation.
  const Observation& observation() const { return obs_; }
  // The metrics so far (final once done()).
  const Metrics& metrics() const { return metrics_; }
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
  // Privileged, for the oracle only: distance_to_goal from `position` as this episode's rules
  // compute it (Rules::geodesic), metres, +inf when unreachable. Changes nothing.
  float distance_from(const Eigen::Vector3f& position) const;

 private:
  void update_distance(bool moved);
  void visit();
  // whether the body standing where the agent is intersects the scene's geometry
  bool body_intersects() const;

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
  Metrics metrics_;
  std::vector<TraceStep> trace_;
  Observation obs_;                 // views of the buffers below
  std::vector<uint8_t> rgb_;
  std::vector<float> depth_;
  std::vector<int32_t> semantic_;
  sim::Frame frame_;
  CellCounts voxel_visits_;         // 2.5 m voxel -> steps spent in it
  CellCounts cells_;                // 0.5 m cells visited (counts unused)
  int current_voxel_visits_ = 0;
  float sge_ = 0;
  Eigen::Vector3f distance_position_ = Eigen::Vector3f::Zero();  // where distance_to_goal was
                                                                 // last computed
  bool intersects_ = false;         // body_intersects() at the current position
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
