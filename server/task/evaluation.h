// Episodes resolved against their scenes: where an episode's scene file is, and everything
// Environment::reset needs from the dataset (start, goal category, view points). Playing and
// recording a split is service::Run's (server/service/run.h), whichever way the agent connects.
#pragma once

#include <filesystem>

#include "server/task/dataset.h"
#include "server/task/env.h"

namespace onav::task {

// The scene file of an episode: `scenes_dir / scene_id`, or `scenes_dir / basename(scene_id)`
// when only that exists. Throws onav::Error naming the episode and both paths tried.
std::filesystem::path scene_path(const std::filesystem::path& scenes_dir, const Episode& episode);

// An episode resolved against its scene: start, goal category, every view point of every
// goal instance. Throws onav::Error naming the episode when its category is unknown or it has
// no goals.
EpisodeSpec resolve(const Dataset& dataset, const Episode& episode);

}  // namespace onav::task
