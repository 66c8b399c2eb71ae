#include "server/task/env.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/categories.h"
#include "common/check.h"
#include "common/random.h"
#include "server/sim/body.h"
#include "server/sim/navmesh.h"

namespace onav::task {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kVoxelSize = 2.5f;   // exploration voxels (spec/METHOD.md, rewards)
constexpr float kCellSize = 0.5f;    // "mini coverage" cells
constexpr float kMovedEpsilon = 1e-4f;
constexpr float kStartSnapTolerance = 0.2f;
constexpr int64_t kEmpty = INT64_MIN;  // no cell key is negative (cell_key keeps 63 bits)

// a key for a 3-D integer cell: 21 bits per axis, offset to be non-negative
int64_t cell_key(int64_t x, int64_t y, int64_t z) {
  constexpr int64_t kOffset = 1 << 20, kMask = (1 << 21) - 1;
  return ((x + kOffset) & kMask) | (((y + kOffset) & kMask) << 21) | (((z + kOffset) & kMask) << 42);
}

}  // namespace

CellCounts::CellCounts(size_t max_cells) {
  // a power of two at least twice the cells, so probes stay short
  size_t capacity = 16;
  while (capacity < 2 * max_cells) capacity *= 2;
  keys_.assign(capacity, kEmpty);
  counts_.assign(capacity, 0);
}

void CellCounts::clear() {
  std::fill(keys_.begin(), keys_.end(), kEmpty);
  size_ = 0;
}

int CellCounts::add(int64_t key, int n) {
  ONAV_CHECK(key != kEmpty);
  if (2 * (size_ + 1) > keys_.size()) {
    // more cells than sized for (a longer episode than the rules allow today): grow
    std::vector<int64_t> keys = std::move(keys_);
    std::vector<int> counts = std::move(counts_);
    keys_.assign(2 * keys.size(), kEmpty);
    counts_.assign(2 * keys.size(), 0);
    size_ = 0;
    for (size_t i = 0; i < keys.size(); ++i) {
      if (keys[i] != kEmpty) add(keys[i], counts[i]);
    }
  }
  const size_t mask = keys_.size() - 1;
  // splitmix64's finaliser spreads the packed cell coordinates over the table
  const uint64_t h = splitmix64_mix(static_cast<uint64_t>(key));
  for (size_t i = h & mask;; i = (i + 1) & mask) {
    if (keys_[i] == key) return counts_[i] += n;
    if (keys_[i] == kEmpty) {
      keys_[i] = key;
      ++size_;
      return counts_[i] = n;
    }
  }
}

std::array<float, 3> gps(const sim::AgentPose& start, const Eigen::Vector3f& position, bool three_d) {
  const Eigen::Vector3f p = start.rotation.conjugate() * (position - start.position);
  if (three_d) return {p.x(), p.y(), p.z()};
  return {-p.z(), p.x(), 0.0f};
}

float compass(const sim::AgentPose& start, const Eigen::Quaternionf& rotation) {
  const Eigen::Vector3f h = (rotation.conjugate() * start.rotation) * Eigen::Vector3f(0, 0, -1);
  return std::atan2(h.x(), -h.z());
}

float normalise_depth(float z, float min_depth, float max_depth) {
  if (z <= 0) return 0;  // no geometry
  return (std::clamp(z, min_depth, max_depth) - min_depth) / (max_depth - min_depth);
}

float spl(float success, float d0, float path_length) {
  if (success <= 0) return 0;
  const float denominator = std::max(d0, path_length);
  return denominator > 0 ? success * d0 / denominator : success;
}

float softspl(float distance_to_goal, float d0, float path_length) {
  if (!std::isfinite(d0) || !std::isfinite(distance_to_goal)) return 0;
  if (d0 <= 0) return distance_to_goal <= 0 ? 1.0f : 0.0f;
  const float progress = std::max(0.0f, 1.0f - distance_to_goal / d0);
  return progress * d0 / std::max(d0, path_length);
}

Environment::Environment(const TaskConfig& config, sim::Renderer* renderer)
    : config_(config),
      renderer_(renderer),
      voxel_visits_(static_cast<size_t>(config.rules.max_steps) + 1),
      cells_(static_cast<size_t>(config.rules.max_steps) + 1) {
  check(config_);
  ONAV_CHECK(renderer_ != nullptr);
  trace_.reserve(static_cast<size_t>(config_.rules.max_steps));
  const size_t n = static_cast<size_t>(config_.sensors.width) * static_cast<size_t>(config_.sensors.height);
  rgb_.resize(3 * n);
  depth_.resize(n);
  if (config_.sensors.semantics) semantic_.resize(n);
}

Environment::~Environment() {
  // the body refers to the body world, which refers to the scene
  body_.reset();
  body_world_.reset();
}

void Environment::reset(std::shared_ptr<const sim::Scene> scene, const EpisodeSpec& episode) {
  ONAV_CHECK(scene != nullptr);
  done_ = true;  // no episode until this one is known to be playable
  const std::string what = "episode " + episode.episode_id;
  if (episode.goal_category < 0 || episode.goal_category >= onav::kNumGoalCategories) {
    throw Error(what + ": goal category " + std::to_string(episode.goal_category) +
                " outside 0.." + std::to_string(onav::kNumGoalCategories - 1));
  }
  if (episode.view_points.empty()) {
    throw Error(what + ": the goal (" + std::string(onav::goal_category_name(episode.goal_category)) +
                ") has no view points in scene " + episode.scene_id);
  }

  // per-scene machinery, rebuilt only when the scene changes
  if (scene != scene_) {
    body_.reset();
    body_world_.reset();
    nav_ = std::make_unique<sim::NavQuery>(scene->navmesh());
    body_world_ = std::make_shared<sim::BodyWorld>(*scene);
    body_ = std::make_unique<sim::Body>(*body_world_);
    scene_ = std::move(scene);
  }

  episode_ = episode;
  metrics_ = Metrics{};
  trace_.clear();
  voxel_visits_.clear();
  cells_.clear();
  pitch_ = 0;

  // The start, turned about +y only. Under habitat's motion it is the file's point exactly, as
  // habitat placed its agent (its files hold navmesh points, and so do onav's); the body model
  // (physics) stands on the scene's surface under it. Either way it must lie near the navmesh,
  // and one more than 0.2 m off the navmesh's own point there is an anomaly.
  pose_.rotation = sim::yaw_rotation(sim::yaw_of(episode.start.rotation));
  const std::optional<Eigen::Vector3f> snapped = nav_->snap(episode.start.position, 0.5f, 1.0f);
  const std::optional<Eigen::Vector3f> on_nav =
      snapped ? nav_->navmesh_point(*snapped) : std::nullopt;
  if (!snapped || !on_nav) {
    throw Error(what + ": the start (" + std::to_string(episode.start.position.x()) + ", " +
                std::to_string(episode.start.position.y()) + ", " +
                std::to_string(episode.start.position.z()) + ") is not near the navmesh of " +
                episode.scene_id);
  }
  if ((*on_nav - episode.start.position).norm() > kStartSnapTolerance) ++metrics_.anomalies;
  pose_.position = config_.rules.motion == Motion::kHabitat ? episode.start.position : *snapped;
  episode_.start = pose_;
  goal_mpcat40_ = onav::goal_category_mpcat40(episode.goal_category);
  goals_ = nav_->prepare_goals(episode_.view_points);

  // d0: the live geodesic distance, not the file's
  update_distance(true);
  metrics_.d0 = metrics_.distance_to_goal;
  if (!std::isfinite(metrics_.d0)) {
    throw Error(what + ": no view point of its goal (" +
                std::string(onav::goal_category_name(episode.goal_category)) +
                ") is reachable from the start in scene " + episode.scene_id);
  }
  metrics_.softspl = softspl(metrics_.distance_to_goal, metrics_.d0, 0);
  intersects_ = body_intersects();
  done_ = false;

  // the start counts as visited for coverage, with no steps spent yet
  const std::array<float, 3> p = gps(episode_.start, pose_.position, true);
  voxel_visits_.add(cell_key(static_cast<int64_t>(std::floor(p[0] / kVoxelSize)),
                             static_cast<int64_t>(std::floor(p[1] / kVoxelSize)),
                             static_cast<int64_t>(std::floor(p[2] / kVoxelSize))),
                    0);
  cells_.add(cell_key(static_cast<int64_t>(std::floor(p[0] / kCellSize)),
                      static_cast<int64_t>(std::floor(p[1] / kVoxelSize)),
                      static_cast<int64_t>(std::floor(p[2] / kCellSize))));
  metrics_.coverage_voxels = static_cast<int>(voxel_visits_.size());
  metrics_.coverage_cells = static_cast<int>(cells_.size());
  current_voxel_visits_ = 0;
  sge_ = 0;
}

StepResult Environment::step(Action action) {
  const int a = static_cast<int>(action);
  if (done_) throw Error("episode " + episode_.episode_id + ": a step after the episode ended");
  if (a < 0 || a >= config_.rules.num_actions) {
    throw Error("action " + std::to_string(a) + " is outside the action space (0.." +
                std::to_string(config_.rules.num_actions - 1) + ")");
  }
  const Rules& rules = config_.rules;
  StepResult result;
  bool moved = false;
  switch (action) {
    case Action::kStop:
      metrics_.called_stop = true;
      done_ = true;
      break;
    case Action::kMoveForward: {
      const sim::MoveResult m = predict_forward(pose_);
      const float displacement = (m.pose.position - pose_.position).norm();
      metrics_.path_length += displacement;
      moved = displacement > kMovedEpsilon;
      result.collided = m.collided;
      metrics_.collisions += m.collided ? 1 : 0;
      const bool displaced = m.pose.position != pose_.position;
      pose_ = m.pose;
      // the body is measured where it moved to (unchanged when the agent did not move)
      if (displaced) intersects_ = body_intersects();
      break;
    }
    case Action::kTurnLeft:
      pose_.rotation = (pose_.rotation * sim::yaw_rotation(rules.turn_angle)).normalized();
      break;
    case Action::kTurnRight:
      pose_.rotation = (pose_.rotation * sim::yaw_rotation(-rules.turn_angle)).normalized();
      break;
    case Action::kLookUp:
      pitch_ += rules.tilt_angle;
      break;
    case Action::kLookDown:
      pitch_ -= rules.tilt_angle;
      break;
  }
  ++metrics_.steps;
  if (metrics_.steps >= rules.max_steps) done_ = true;

  update_distance(moved);
  visit();
  if (done_) {
    metrics_.success = metrics_.called_stop && metrics_.distance_to_goal < rules.success_distance ? 1.0f : 0.0f;
    result.reward_success = metrics_.success;
  }
  metrics_.spl = spl(metrics_.success, metrics_.d0, metrics_.path_length);
  metrics_.softspl = softspl(metrics_.distance_to_goal, metrics_.d0, metrics_.path_length);

  TraceStep& t = trace_.emplace_back();
  t.step = metrics_.steps;
  t.action = action;
  t.position = pose_.position;
  t.yaw = sim::yaw_of(pose_.rotation);
  t.pitch = pitch_;
  t.collided = result.collided;
  t.intersects = intersects_;
  metrics_.body_intersections += intersects_ ? 1 : 0;
  t.distance_to_goal = metrics_.distance_to_goal;
  t.sge = 0;  // observe() fills it in
  t.voxel_visits = current_voxel_visits_;
  t.voxels = metrics_.coverage_voxels;
  t.cells = metrics_.coverage_cells;
  result.done = done_;
  return result;
}

sim::MoveResult Environment::predict_forward(const sim::AgentPose& pose) const {
  ONAV_CHECK(body_ != nullptr);
  const Rules& rules = config_.rules;
  // physics: the body swept against the scene, unless it starts inside geometry (then the
  // navmesh alone moves it, so an overlapping start is never frozen)
  if (rules.motion == Motion::kPhysics && !body_->overlaps(pose.position)) {
    return body_->move_forward(pose, rules.forward_step, rules.sliding, *nav_);
  }
  // habitat's step_filter: the asked end along the body's -z, filtered by the navmesh
  sim::MoveResult m;
  m.pose = pose;
  const Eigen::Vector3f asked = pose.rotation * Eigen::Vector3f(0, 0, -rules.forward_step);
  m.pose.position = nav_->try_step(pose.position, pose.position + asked, rules.sliding);
  if (rules.motion == Motion::kPhysics) {
    // the physics agent stands on the scene's surface
    if (const std::optional<Eigen::Vector3f> floor = nav_->snap(m.pose.position, 1e-3f, 1.0f)) {
      m.pose.position.y() = floor->y();
    }
  }
  // collided: habitat's rule on squared 3-D distances
  const Eigen::Vector3f moved = m.pose.position - pose.position;
  m.moved = moved.norm();
  m.collided = moved.squaredNorm() + 1e-5f < asked.squaredNorm();
  return m;
}

float Environment::distance_from(const Eigen::Vector3f& position) const {
  return config_.rules.geodesic == Geodesic::kHabitat
             ? nav_->habitat_geodesic_distance(position, goals_)
             : nav_->geodesic_distance(position, goals_);
}

bool Environment::body_intersects() const {
  // the body stands on the scene's surface: under habitat motion the agent's point is the
  // navmesh's, up to a cell height above it
  Eigen::Vector3f floor = pose_.position;
  if (config_.rules.motion == Motion::kHabitat) {
    if (const std::optional<Eigen::Vector3f> s = nav_->snap(floor, 1e-3f, 1.0f)) floor.y() = s->y();
  }
  return body_->overlaps(floor);
}

void Environment::update_distance(bool moved) {
  if (config_.rules.geodesic == Geodesic::kHabitat) {
    // habitat-lab's DistanceToGoal: recomputed unless np.allclose(prev, cur, atol=1e-4)
    // (numpy's rtol 1e-5 on cur), against where it was last computed
    bool close = metrics_.steps > 0;  // reset computes it
    for (int k = 0; k < 3 && close; ++k) {
      const float cur = pose_.position[k];
      close = std::abs(distance_position_[k] - cur) <= 1e-4f + 1e-5f * std::abs(cur);
    }
    if (close) return;
    distance_position_ = pose_.position;
    metrics_.distance_to_goal = nav_->habitat_geodesic_distance(pose_.position, goals_);
    return;
  }
  // exact: recomputed only when the agent moved
  if (!moved) return;
  metrics_.distance_to_goal = nav_->geodesic_distance(pose_.position, goals_);
}

void Environment::visit() {
  const std::array<float, 3> p = gps(episode_.start, pose_.position, true);
  const int64_t vy = static_cast<int64_t>(std::floor(p[1] / kVoxelSize));
  const int64_t voxel = cell_key(static_cast<int64_t>(std::floor(p[0] / kVoxelSize)), vy,
                                 static_cast<int64_t>(std::floor(p[2] / kVoxelSize)));
  current_voxel_visits_ = voxel_visits_.add(voxel);
  cells_.add(cell_key(static_cast<int64_t>(std::floor(p[0] / kCellSize)), vy,
                         static_cast<int64_t>(std::floor(p[2] / kCellSize))));
  metrics_.coverage_voxels = static_cast<int>(voxel_visits_.size());
  metrics_.coverage_cells = static_cast<int>(cells_.size());
}

const Observation& Environment::observe() {
  ONAV_CHECK(scene_ != nullptr);
  const SensorSpec& s = config_.sensors;
  sim::CameraSpec camera;
  camera.width = s.width;
  camera.height = s.height;
  camera.hfov = s.hfov;
  camera.depth_min = s.min_depth;  // the sensor's normalised depth, from the renderer
  camera.depth_max = s.max_depth;
  // categories are always rendered (the renderer's, per pixel: no lookup here): the trace
  // keeps the ground truth's SGE in every mode
  renderer_->render(*scene_, sim::camera_pose(pose_, pitch_), camera,
                    sim::kRgb | sim::kDepth | sim::kCategories, &frame_);
  const size_t n = static_cast<size_t>(s.width) * static_cast<size_t>(s.height);
  obs_.width = s.width;
  obs_.height = s.height;
  // the renderer refills the buffers it gets back, so swapping allocates nothing
  std::swap(rgb_, frame_.rgb);
  std::swap(depth_, frame_.depth);
  std::swap(semantic_, frame_.categories);
  ONAV_CHECK(rgb_.size() == 3 * n && depth_.size() == n && semantic_.size() == n);
  const int32_t* categories = semantic_.data();
  size_t goal_pixels = 0;
  if (s.semantics) {
    for (size_t i = 0; i < n; ++i) goal_pixels += categories[i] == goal_mpcat40_;
    sge_ = static_cast<float>(goal_pixels) / static_cast<float>(n);
  } else {
    // no semantics to send: the trace's SGE from every second row and column (the fraction of
    // a 480x640 frame to within a few pixels' worth)
    size_t sampled = 0;
    const size_t w = static_cast<size_t>(s.width), h = static_cast<size_t>(s.height);
    for (size_t y = 0; y < h; y += 2) {
      const int32_t* row = categories + y * w;
      for (size_t x = 0; x < w; x += 2) goal_pixels += row[x] == goal_mpcat40_;
      sampled += (w + 1) / 2;
    }
    sge_ = static_cast<float>(goal_pixels) / static_cast<float>(sampled);
  }
  metrics_.max_sge = std::max(metrics_.max_sge, sge_);
  if (!trace_.empty()) trace_.back().sge = sge_;
  obs_.rgb = rgb_;
  obs_.depth = depth_;
  obs_.semantic = s.semantics ? std::span<const int32_t>(semantic_) : std::span<const int32_t>();
  obs_.gps = gps(episode_.start, pose_.position, s.gps_3d);
  obs_.gps_size = s.gps_3d ? 3 : 2;
  obs_.compass = compass(episode_.start, pose_.rotation);
  obs_.objectgoal = episode_.goal_category;
  obs_.step = metrics_.steps;
  return obs_;
}

}  // namespace onav::task
