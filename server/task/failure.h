// Failure analysis of an episode from its trace, with the rules of the paper's appendix
// (spec/METHOD.md, "Analysis tools of the paper"), and the rolling-window action entropy.
#pragma once

#include <span>
#include <string_view>
#include <vector>

#include "server/task/env.h"

namespace onav::task {

enum class FailureMode {
  kSuccess,     // not a failure
  kPlateau,     // > 50 collisions before visiting 2 new voxels
  kLoop,        // > 250 steps, expected fraction of the episode in the current voxel > 0.15,
                // < 50 collisions
  kDetection,   // max SGE seen in [0.02, 0.1]
  kCommitment,  // within the first 200 steps, SGE > 0.1 and goal distance < 1.0 at one step
  kLastMile,    // STOP called with SGE > 0 and distance < 1 m
  kOpen,        // coverage > 10 voxels and < 10 collisions
  kQuit,        // none of the above and < 250 steps
  kExplore,     // the default
};
std::string_view failure_mode_name(FailureMode mode);  // "success", "plateau", "last_mile", ...

struct FailureThresholds {
  int plateau_collisions = 50;
  int plateau_new_voxels = 2;
  int loop_min_steps = 250;
  float loop_voxel_fraction = 0.15f;
  int loop_max_collisions = 50;
  float detection_min_sge = 0.02f, detection_max_sge = 0.1f;
  int commitment_steps = 200;
  float commitment_sge = 0.1f;
  float commitment_distance = 1.0f;
  float last_mile_distance = 1.0f;
  int open_min_voxels = 10;
  int open_max_collisions = 10;
  int quit_max_steps = 250;
};

// The first rule that holds, in the table's order; kSuccess when metrics.success > 0,
// whatever the trace. `trace` is the whole episode's (Environment::trace()), `metrics` its
// metrics; aborts (ONAV_CHECK) when trace.size() != metrics.steps. The rules, precisely
// (T = metrics.steps, C = metrics.collisions; thresholds by their default values):
//  - plateau: a "new voxel" step is one whose TraceStep::voxels exceeds every count before it
//    (the start voxel, visited at reset, counts 1 and is not new). In some stretch of
//    consecutive steps holding fewer than plateau_new_voxels (2) new-voxel steps, more than
//    plateau_collisions (50) steps have collided. The longest such stretches lie strictly
//    between the start, or a new-voxel step, and the 2nd new-voxel step after it, or the end
//    of the trace: 50 collisions is not plateau, 51 is.
//  - loop: T > loop_min_steps (250), C < loop_max_collisions (50), and
//    sum over voxels v of (n_v / T)^2 > loop_voxel_fraction (0.15), that is, the mean over the
//    steps t of the fraction of the episode spent in t's voxel. n_v counts the steps whose
//    TraceStep::position lies in v = floor(position / 2.5 m), per axis (x, y, z), world frame:
//    the grid differs from the coverage's episode-frame one, but only has to be consistent
//    within one episode.
//  - detection: max over the trace of TraceStep::sge in [detection_min_sge (0.02),
//    detection_max_sge (0.1)], both ends included (0 for an empty trace).
//  - commitment: at some step among the first commitment_steps (200, step 200 included),
//    sge > commitment_sge (0.1) and distance_to_goal < commitment_distance (1.0 m), both at
//    that one step.
//  - last mile: metrics.called_stop, and at the trace's last step sge > 0 and
//    distance_to_goal < last_mile_distance (1 m).
//  - open: metrics.coverage_voxels > open_min_voxels (10) and C < open_max_collisions (10).
//  - quit: T < quit_max_steps (250).
//  - explore: otherwise.
FailureMode classify_failure(const Metrics& metrics, std::span<const TraceStep> trace,
                             const FailureThresholds& thresholds = {});

// The entropy (nats) of the actions in each window of `window` consecutive steps:
// -sum_a p_a log p_a, p_a = (steps of action a in the window) / window. One value per window
// start, trace.size() - window + 1 of them; empty when the trace is shorter than the window.
// Aborts (ONAV_CHECK) when window < 1.
std::vector<float> rolling_action_entropy(std::span<const TraceStep> trace, int window = 10);
// The mean of rolling_action_entropy (0 when empty).
float mean_action_entropy(std::span<const TraceStep> trace, int window = 10);

}  // namespace onav::task
