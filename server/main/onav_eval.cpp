// onav-eval: an in-process evaluation of a split with a built-in agent (the shortest-path
// oracle that proves the harness right, or a baseline). Prints one line per episode, a
// summary table, and as its last line one JSON object with the scores.
//   onav-eval --agent oracle|random|forward --split FILE --scenes DIR [--mode challenge|gt]
#include <cmath>
#include <cstdio>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/check.h"
#include "server/sim/renderer.h"
#include "server/sim/scene_loader.h"
#include "server/task/dataset.h"
#include "server/task/evaluation.h"

int main(int argc, char** argv) {
  CLI::App app{"onav-eval: evaluate a built-in agent on a split, in process"};
  std::string agent_name = "oracle", mode_name = "challenge";
  std::filesystem::path split, scenes;
  int actions = 6, max_episodes = -1;
  uint64_t seed = 0;
  bool quiet = false;
  app.add_option("--agent", agent_name, "oracle, random or forward")->capture_default_str();
  app.add_option("--split", split, "an episode file (.json.gz)")->required();
  app.add_option("--scenes", scenes, "the directory scene ids are relative to")->required();
  app.add_option("--mode", mode_name, "challenge or gt")->capture_default_str();
  app.add_option("--actions", actions, "4 or 6")->capture_default_str();
  app.add_option("--max-episodes", max_episodes, "stop after this many (all when < 0)");
  app.add_option("--seed", seed, "the random agent's seed")->capture_default_str();
  app.add_flag("--quiet", quiet, "no per-episode lines");
  CLI11_PARSE(app, argc, argv);

  try {
    const std::optional<onav::task::Mode> mode = onav::task::mode_from_name(mode_name);
    if (!mode || *mode == onav::task::Mode::kTrain) {
      throw onav::Error("--mode: \"" + mode_name + "\" is not challenge or gt");
    }
    onav::task::TaskConfig config = onav::task::config_for(*mode);
    config.rules.num_actions = actions;
    onav::task::check(config);
    const onav::task::Dataset dataset = onav::task::read_dataset(split);
    for (const std::string& problem : onav::task::validate(dataset)) {
      std::fprintf(stderr, "onav-eval: %s\n", problem.c_str());
    }
    std::unique_ptr<onav::task::InProcessAgent> agent = onav::task::make_agent(agent_name, seed);
    onav::sim::Renderer renderer;
    onav::sim::SceneCache cache;
    size_t done = 0;
    double success = 0;
    const size_t total = max_episodes >= 0 ? std::min<size_t>(dataset.episodes.size(), static_cast<size_t>(max_episodes))
                                           : dataset.episodes.size();
    const std::vector<onav::task::EpisodeResult> results = onav::task::evaluate(
        dataset, scenes, config, agent.get(), &renderer, &cache, {max_episodes},
        [&](const onav::task::EpisodeResult& r) {
          ++done;
          success += r.metrics.success;
          if (quiet) return;
          if (!r.error.empty()) {
            std::fprintf(stderr, "[%zu/%zu] %s: error: %s\n", done, total, r.episode_id.c_str(), r.error.c_str());
            return;
          }
          std::fprintf(stderr, "[%zu/%zu] %s %-16s success %.0f spl %.3f softspl %.3f d %.2f steps %d %s (mean success %.3f)\n",
                       done, total, r.episode_id.c_str(), r.category.c_str(), r.metrics.success, r.metrics.spl,
                       r.metrics.softspl, r.metrics.distance_to_goal, r.metrics.steps,
                       std::string(onav::task::failure_mode_name(r.failure)).c_str(), success / static_cast<double>(done));
        });
    const onav::task::Summary s = onav::task::summarise(results);
    std::printf("%-18s %8s %8s %8s\n", "category", "episodes", "success", "spl");
    for (const auto& [category, st] : s.success_by_category) {
      std::printf("%-18s %8zu %8.3f %8.3f\n", category.c_str(), st.n, st.mean, s.spl_by_category.at(category).mean);
    }
    std::printf("%-18s %8zu %8.3f %8.3f   (softspl %.3f, errors %zu)\n", "all", s.episodes, s.success.mean,
                s.spl.mean, s.softspl.mean, s.errors);
    nlohmann::json failures = nlohmann::json::object();
    for (const auto& [k, v] : s.failure_modes) failures[k] = v;
    const nlohmann::json line = {{"agent", agent->name()},       {"mode", mode_name},
                                 {"episodes", s.episodes},       {"errors", s.errors},
                                 {"success", s.success.mean},    {"spl", s.spl.mean},
                                 {"softspl", s.softspl.mean},    {"distance_to_goal", s.distance_to_goal.mean},
                                 {"success_ci95", s.success.ci95}, {"spl_ci95", s.spl.ci95},
                                 {"failure_modes", failures}};
    std::printf("%s\n", line.dump().c_str());
    return 0;
  } catch (const onav::Error& e) {
    std::fprintf(stderr, "onav-eval: %s\n", e.what());
    return 1;
  }
}
