#include "server/task/failure.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "common/check.h"

namespace onav::task {
namespace {

// the edge of the voxels of the loop rule, as the environment's coverage voxels (metres)
constexpr float kVoxelSize = 2.5f;
// the action ids of rules.h, kStop..kLookDown
constexpr int kNumActionIds = 6;

// > plateau_collisions collisions in a stretch of the trace that visits fewer than
// plateau_new_voxels new voxels.
bool is_plateau(std::span<const TraceStep> trace, const FailureThresholds& t) {
  ONAV_CHECK(t.plateau_new_voxels >= 1);
  const int n = static_cast<int>(trace.size());

  // collisions before each step, and the steps that visit a new voxel (the start voxel, visited
  // at reset, is not new)
  std::vector<int> collisions_before(trace.size() + 1, 0);
  std::vector<int> bounds = {-1};
  int voxels = 1;
  for (int i = 0; i < n; ++i) {
    collisions_before[i + 1] = collisions_before[i] + (trace[i].collided ? 1 : 0);
    if (trace[i].voxels > voxels) bounds.push_back(i);
    voxels = std::max(voxels, trace[i].voxels);
  }
  const int events = static_cast<int>(bounds.size()) - 1;
  bounds.push_back(n);

  // the longest stretches with fewer than k new voxels lie strictly between one event (or the
  // start) and the k-th event after it (or the end)
  const int k = t.plateau_new_voxels;
  for (int i = 0; i <= events; ++i) {
    const int first = bounds[i] + 1;
    const int end = bounds[std::min(i + k, events + 1)];
    if (collisions_before[end] - collisions_before[first] > t.plateau_collisions) return true;
  }
  return false;
}

// the mean over the steps of the fraction of the episode spent in that step's voxel, that is
// sum over voxels of (n_v / T)^2
double expected_voxel_fraction(std::span<const TraceStep> trace) {
  if (trace.empty()) return 0;
  std::vector<std::array<int32_t, 3>> voxels;
  voxels.reserve(trace.size());
  for (const TraceStep& s : trace) {
    ONAV_CHECK_MSG(s.position.allFinite(), "trace step " + std::to_string(s.step));
    std::array<int32_t, 3> v;
    for (int a = 0; a < 3; ++a) {
      v[a] = static_cast<int32_t>(std::floor(s.position[a] / kVoxelSize));
    }
    voxels.push_back(v);
  }

  // count the runs of equal voxels
  std::sort(voxels.begin(), voxels.end());
  double sum_squares = 0;
  for (size_t i = 0; i < voxels.size();) {
    size_t j = i;
    while (j < voxels.size() && voxels[j] == voxels[i]) ++j;
    const double count = static_cast<double>(j - i);
    sum_squares += count * count;
    i = j;
  }
  const double total = static_cast<double>(trace.size());
  return sum_squares / (total * total);
}

float max_sge(std::span<const TraceStep> trace) {
  float m = 0;
  for (const TraceStep& s : trace) m = std::max(m, s.sge);
  return m;
}

bool is_commitment(std::span<const TraceStep> trace, const FailureThresholds& t) {
  const size_t n = std::min(trace.size(), static_cast<size_t>(std::max(t.commitment_steps, 0)));
  for (size_t i = 0; i < n; ++i) {
    if (trace[i].sge > t.commitment_sge && trace[i].distance_to_goal < t.commitment_distance) {
      return true;
    }
  }
  return false;
}

}  // namespace

std::string_view failure_mode_name(FailureMode mode) {
  switch (mode) {
    case FailureMode::kSuccess: return "success";
    case FailureMode::kPlateau: return "plateau";
    case FailureMode::kLoop: return "loop";
    case FailureMode::kDetection: return "detection";
    case FailureMode::kCommitment: return "commitment";
    case FailureMode::kLastMile: return "last_mile";
    case FailureMode::kOpen: return "open";
    case FailureMode::kQuit: return "quit";
    case FailureMode::kExplore: return "explore";
  }
  check_failed(__FILE__, __LINE__, "a FailureMode",
               "failure mode " + std::to_string(static_cast<int>(mode)));
}

FailureMode classify_failure(const Metrics& metrics, std::span<const TraceStep> trace,
                             const FailureThresholds& thresholds) {
  const FailureThresholds& t = thresholds;
  ONAV_CHECK_MSG(trace.size() == static_cast<size_t>(metrics.steps),
                 "trace of " + std::to_string(trace.size()) + " steps, metrics of " +
                     std::to_string(metrics.steps));
  if (metrics.success > 0) return FailureMode::kSuccess;

  // the table's rules, in its order
  if (is_plateau(trace, t)) return FailureMode::kPlateau;
  if (metrics.steps > t.loop_min_steps && metrics.collisions < t.loop_max_collisions &&
      expected_voxel_fraction(trace) > t.loop_voxel_fraction) {
    return FailureMode::kLoop;
  }
  const float sge = max_sge(trace);
  if (sge >= t.detection_min_sge && sge <= t.detection_max_sge) return FailureMode::kDetection;
  if (is_commitment(trace, t)) return FailureMode::kCommitment;
  if (metrics.called_stop && !trace.empty() && trace.back().sge > 0 &&
      trace.back().distance_to_goal < t.last_mile_distance) {
    return FailureMode::kLastMile;
  }
  if (metrics.coverage_voxels > t.open_min_voxels && metrics.collisions < t.open_max_collisions) {
    return FailureMode::kOpen;
  }
  if (metrics.steps < t.quit_max_steps) return FailureMode::kQuit;
  return FailureMode::kExplore;
}

std::vector<float> rolling_action_entropy(std::span<const TraceStep> trace, int window) {
  ONAV_CHECK(window >= 1);
  const size_t w = static_cast<size_t>(window);
  std::vector<float> entropies;
  if (trace.size() < w) return entropies;
  entropies.reserve(trace.size() - w + 1);

  const auto id = [&](size_t i) {
    const int a = static_cast<int>(trace[i].action);
    ONAV_CHECK_MSG(a >= 0 && a < kNumActionIds, "trace step " + std::to_string(trace[i].step));
    return a;
  };

  // slide a histogram over the trace: add step i, drop step i - w
  std::array<int, kNumActionIds> counts{};
  for (size_t i = 0; i < trace.size(); ++i) {
    ++counts[id(i)];
    if (i >= w) --counts[id(i - w)];
    if (i + 1 < w) continue;
    double h = 0;
    for (int c : counts) {
      if (c == 0) continue;
      const double p = static_cast<double>(c) / static_cast<double>(w);
      h -= p * std::log(p);
    }
    entropies.push_back(static_cast<float>(h));
  }
  return entropies;
}

float mean_action_entropy(std::span<const TraceStep> trace, int window) {
  const std::vector<float> entropies = rolling_action_entropy(trace, window);
  if (entropies.empty()) return 0;
  double sum = 0;
  for (float h : entropies) sum += h;
  return static_cast<float>(sum / static_cast<double>(entropies.size()));
}

}  // namespace onav::task
