// The trainer's rewards and coverage counts (spec/METHOD.md, "Rewards"), from the 3-D
// episode-frame gps alone. Plain C++.
//
// The environment keeps its own counts (task::TraceStep: 2.5 m voxels by floor, 0.5 m cells in
// x-z with one layer per 2.5 m of height, both counted from the first step): the method needs
// 3-D cells, the reset position counted as a visit and a configurable rounding, so the trainer
// counts here and the environment's numbers stay the challenge's metrics.
#pragma once

#include <array>
#include <cstdint>
#include <unordered_map>
#include <unordered_set>

#include "trainer/config.h"

namespace onav::trainer {

// One episode's visits: 2.5 m voxel counts and distinct 0.5 m cells (3-D cubes).
class EpisodeCoverage {
 public:
  explicit EpisodeCoverage(const RewardConfig& config) : config_(config) {}
  // The reset position: the first visit of its voxel and cell.
  void reset(const std::array<float, 3>& gps);
  // A position after a step; returns v, the visits of its voxel so far, this one included.
  int visit(const std::array<float, 3>& gps);

  int voxel_visits() const { return voxel_visits_; }  // v of the last position
  int cells() const { return static_cast<int>(cells_.size()); }  // C: distinct cells so far
  int voxels() const { return static_cast<int>(voxels_.size()); }

 private:
  int64_t key(const std::array<float, 3>& gps, double size) const;
  RewardConfig config_;
  std::unordered_map<int64_t, int> voxels_;
  std::unordered_set<int64_t> cells_;
  int voxel_visits_ = 0;
};

// The reward of action t (1-based) for each head, and its parts.
struct StepReward {
  float act = 0;          // head 0 (or the single head): slack + exploration + success
  float tether = 0;       // head 1: success only
  float slack = 0, exploration = 0, success = 0, distance = 0;  // the parts of `act`
};

// v: the voxel's visits after the action (reset included); success: STOP within the success
// distance; before, after: distance_to_goal before and after the action, metres (the distance
// term is 0 where either is +inf).
StepReward step_reward(const RewardConfig& config, int t, int v, bool success, float before = 0, float after = 0);

}  // namespace onav::trainer
