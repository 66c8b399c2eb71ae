#include "server/task/evaluation.h"

#include <cmath>

#include "common/check.h"
#include "common/categories.h"

namespace onav::task {

namespace fs = std::filesystem;

fs::path scene_path(const fs::path& scenes_dir, const Episode& episode) {
  const fs::path full = scenes_dir / episode.scene_id;
  if (fs::exists(full)) return full;
  const fs::path base = scenes_dir / fs::path(episode.scene_id).filename();
  if (fs::exists(base)) return base;
  throw Error("episode " + episode.episode_id + ": scene " + episode.scene_id + " not found (tried " +
              full.string() + " and " + base.string() + ")");
}

EpisodeSpec resolve(const Dataset& dataset, const Episode& episode) {
  EpisodeSpec spec;
  spec.episode_id = episode.episode_id;
  spec.scene_id = episode.scene_id;
  spec.start.position = episode.start_position;
  spec.start.rotation = episode.start_rotation;
  const auto task_id = dataset.category_to_task_category_id.find(episode.object_category);
  if (task_id == dataset.category_to_task_category_id.end()) {
    throw Error("episode " + episode.episode_id + ": category \"" + episode.object_category +
                "\" is not in category_to_task_category_id");
  }
  spec.goal_category = task_id->second;
  // the file's task ids must mean the challenge's categories
  if (onav::goal_category_name(spec.goal_category) != episode.object_category) {
    throw Error("episode " + episode.episode_id + ": category \"" + episode.object_category +
                "\" has task id " + std::to_string(spec.goal_category) + ", which is \"" +
                std::string(onav::goal_category_name(spec.goal_category)) + "\" in the challenge");
  }
  const std::vector<GoalObject>& goals = goals_of(dataset, episode);
  if (goals.empty()) {
    throw Error("episode " + episode.episode_id + ": no goals " + goals_key(episode.scene_id, episode.object_category));
  }
  for (const GoalObject& g : goals) {
    spec.goal_object_ids.push_back(g.object_id);
    for (const ViewPoint& v : g.view_points) spec.view_points.push_back(v.position);
  }
  return spec;
}

}  // namespace onav::task
