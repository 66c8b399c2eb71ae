// In-process evaluation of a split: resolve each episode against its scene, play it with an
// InProcessAgent, score it, classify its failure, and summarise the split (means with 95 %
// confidence intervals, per category and per scene, failure-mode counts).
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "server/sim/scene_loader.h"
#include "server/task/dataset.h"
#include "server/task/env.h"
#include "server/task/failure.h"
#include "server/task/oracle.h"

namespace onav::task {

// The scene file of an episode: `scenes_dir / scene_id`, or `scenes_dir / basename(scene_id)`
// when only that exists. Throws onav::Error naming the episode and both paths tried.
std::filesystem::path scene_path(const std::filesystem::path& scenes_dir, const Episode& episode);

// An episode resolved against its scene: start, goal category, every view point of every
// goal instance. Throws onav::Error naming the episode when its category is unknown or it has
// no goals.
EpisodeSpec resolve(const Dataset& dataset, const Episode& episode);

struct EpisodeResult {
  std::string episode_id, scene_id, category;
  EpisodeMetrics metrics;
  FailureMode failure = FailureMode::kSuccess;
  float action_entropy = 0;        // mean rolling-window (10) action entropy, nats
  std::string error;               // non-empty when the episode could not be played
};

// Mean and 95 % confidence half-width (normal approximation, 1.96 * s / sqrt(n)).
struct Stat {
  double mean = 0, ci95 = 0;
  size_t n = 0;
};
Stat stat_of(const std::vector<double>& values);

struct Summary {
  size_t episodes = 0;             // scored episodes (errors excluded)
  size_t errors = 0;
  Stat success, spl, softspl, distance_to_goal;  // distance over finite values
  std::map<std::string, Stat> success_by_category, spl_by_category;
  std::map<std::string, Stat> success_by_scene, spl_by_scene;
  std::map<std::string, size_t> failure_modes;
};
Summary summarise(const std::vector<EpisodeResult>& results);

struct EvalOptions {
  int max_episodes = -1;           // all when < 0
};

// Plays every episode of `dataset` in order. An episode that cannot be played (missing
// scene, no goals, unreachable goal) is recorded with its error and the run goes on.
// `progress` gets each result as it ends.
std::vector<EpisodeResult> evaluate(const Dataset& dataset, const std::filesystem::path& scenes_dir,
                                    const TaskConfig& config, InProcessAgent* agent,
                                    sim::Renderer* renderer, sim::SceneCache* scenes,
                                    const EvalOptions& options = {},
                                    const std::function<void(const EpisodeResult&)>& progress = {});

}  // namespace onav::task
