#include "trainer/rewards.h"

#include <cmath>

#include "common/check.h"

namespace onav::trainer {

int64_t EpisodeCoverage::key(const std::array<float, 3>& gps, double size) const {
  // 21 bits a coordinate, offset so that negative indices pack too
  int64_t k = 0;
  for (const float x : gps) {
    const double q = static_cast<double>(x) / size;
    const int64_t i = static_cast<int64_t>(config_.rounding == VoxelRounding::kFloor ? std::floor(q) : std::trunc(q));
    ONAV_CHECK(i > -(1 << 20) && i < (1 << 20));
    k = (k << 21) | (i + (1 << 20));
  }
  return k;
}

void EpisodeCoverage::reset(const std::array<float, 3>& gps) {
  voxels_.clear();
  cells_.clear();
  voxel_visits_ = ++voxels_[key(gps, config_.voxel_size)];
  cells_.insert(key(gps, config_.cell_size));
}

int EpisodeCoverage::visit(const std::array<float, 3>& gps) {
  voxel_visits_ = ++voxels_[key(gps, config_.voxel_size)];
  cells_.insert(key(gps, config_.cell_size));
  return voxel_visits_;
}

StepReward step_reward(const RewardConfig& c, int t, int v, bool success, float before, float after) {
  ONAV_CHECK(t >= 1 && v >= 1);
  StepReward r;
  r.success = success ? static_cast<float>(c.success) : 0.0f;
  if (c.shaped) {
    r.slack = static_cast<float>(c.slack);
    if (c.exploration)
      r.exploration = static_cast<float>(c.exploration_scale * std::pow(c.exploration_decay, t + 1) / v);
    if (c.distance != 0 && std::isfinite(before) && std::isfinite(after))
      r.distance = static_cast<float>(c.distance * (static_cast<double>(before) - after));
  }
  r.act = r.slack + r.exploration + r.success + r.distance;
  r.tether = r.success;
  return r;
}

}  // namespace onav::trainer
