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

Stat stat_of(const std::vector<double>& values) {
  Stat s;
  s.n = values.size();
  if (values.empty()) return s;
  double sum = 0;
  for (double v : values) sum += v;
  s.mean = sum / static_cast<double>(s.n);
  if (s.n > 1) {
    double ss = 0;
    for (double v : values) ss += (v - s.mean) * (v - s.mean);
    s.ci95 = 1.96 * std::sqrt(ss / static_cast<double>(s.n - 1)) / std::sqrt(static_cast<double>(s.n));
  }
  return s;
}

Summary summarise(const std::vector<EpisodeResult>& results) {
  Summary sum;
  std::vector<double> success, spl, softspl, dtg;
  std::map<std::string, std::vector<double>> sc, pc, ss, ps;
  for (const EpisodeResult& r : results) {
    if (!r.error.empty()) {
      ++sum.errors;
      ++sum.failure_modes["error"];
      continue;
    }
    ++sum.episodes;
    success.push_back(r.metrics.success);
    spl.push_back(r.metrics.spl);
    softspl.push_back(r.metrics.softspl);
    if (std::isfinite(r.metrics.distance_to_goal)) dtg.push_back(r.metrics.distance_to_goal);
    sc[r.category].push_back(r.metrics.success);
    pc[r.category].push_back(r.metrics.spl);
    ss[r.scene_id].push_back(r.metrics.success);
    ps[r.scene_id].push_back(r.metrics.spl);
    ++sum.failure_modes[std::string(failure_mode_name(r.failure))];
  }
  sum.success = stat_of(success);
  sum.spl = stat_of(spl);
  sum.softspl = stat_of(softspl);
  sum.distance_to_goal = stat_of(dtg);
  for (auto& [k, v] : sc) sum.success_by_category[k] = stat_of(v);
  for (auto& [k, v] : pc) sum.spl_by_category[k] = stat_of(v);
  for (auto& [k, v] : ss) sum.success_by_scene[k] = stat_of(v);
  for (auto& [k, v] : ps) sum.spl_by_scene[k] = stat_of(v);
  return sum;
}

std::vector<EpisodeResult> evaluate(const Dataset& dataset, const fs::path& scenes_dir,
                                    const TaskConfig& config, InProcessAgent* agent,
                                    sim::Renderer* renderer, sim::SceneCache* scenes,
                                    const EvalOptions& options,
                                    const std::function<void(const EpisodeResult&)>& progress) {
  std::vector<EpisodeResult> results;
  Environment env(config, renderer);
  for (const Episode& episode : dataset.episodes) {
    if (options.max_episodes >= 0 && static_cast<int>(results.size()) >= options.max_episodes) break;
    EpisodeResult r;
    r.episode_id = episode.episode_id;
    r.scene_id = episode.scene_id;
    r.category = episode.object_category;
    try {
      const EpisodeSpec spec = resolve(dataset, episode);
      env.reset(scenes->get(scene_path(scenes_dir, episode)), spec);
      agent->reset(env);
      while (!env.done()) env.step(agent->act(env));
      r.metrics = env.metrics();
      r.failure = classify_failure(r.metrics, env.trace());
      r.action_entropy = mean_action_entropy(env.trace());
    } catch (const Error& e) {
      r.error = e.what();
    }
    results.push_back(r);
    if (progress) progress(results.back());
  }
  return results;
}

}  // namespace onav::task
