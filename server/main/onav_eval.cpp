// onav-eval: an in-process evaluation of a split with a built-in agent (the shortest-path
// oracle that proves the harness right, or a baseline), through the same service::Run as
// onav-server: with --out it writes the same run directory (journal, traces with --trace,
// results.json) and resumes one left by either. Prints one line per episode, the results table,
// and as its last line one JSON object with the scores.
//   onav-eval --agent oracle|random|forward --split FILE --scenes DIR [--mode challenge|gt]
//             [--out RUN_DIR] [--trace] [--actions 4|6] [--max-episodes N] [--seed S] [--quiet]
#include <unistd.h>

#include <cmath>
#include <cstdio>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "agent/baselines/baselines.h"
#include "common/check.h"
#include "server/service/run.h"
#include "server/sim/renderer.h"
#include "server/task/oracle.h"

namespace {

namespace fs = std::filesystem;

// a run directory that exists for one command only (onav-eval without --out)
struct TemporaryDirectory {
  fs::path path;
  TemporaryDirectory() {
    path = fs::temp_directory_path() / ("onav-eval-" + std::to_string(::getpid()));
    fs::remove_all(path);
  }
  ~TemporaryDirectory() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"onav-eval: evaluate a built-in agent on a split, in process"};
  std::string agent_name = "oracle", mode_name = "challenge";
  fs::path split, scenes, out;
  int actions = 6, max_episodes = -1;
  uint64_t seed = 0;
  float stop_probability = 0.01f;
  bool quiet = false, trace = false;
  app.add_option("--agent", agent_name, "oracle, random or forward")->capture_default_str();
  app.add_option("--split", split, "an episode file (.json.gz)")->required();
  app.add_option("--scenes", scenes, "the directory scene ids are relative to")->required();
  app.add_option("--mode", mode_name, "challenge or gt")->capture_default_str();
  app.add_option("--out", out, "the run directory (journal, results.json, traces); resumed when it holds a run");
  app.add_flag("--trace", trace, "write RUN_DIR/traces/<episode>.jsonl (needs --out)");
  app.add_option("--actions", actions, "4 or 6")->capture_default_str();
  app.add_option("--max-episodes", max_episodes, "the first N episodes of the split (all when < 0)");
  app.add_option("--seed", seed, "the random agent's seed")->capture_default_str();
  app.add_option("--stop-probability", stop_probability, "the random agent's STOP probability per step")
      ->capture_default_str();
  app.add_flag("--quiet", quiet, "no per-episode lines");
  CLI11_PARSE(app, argc, argv);

  try {
    const std::optional<onav::Mode> mode = onav::mode_from_name(mode_name);
    if (!mode || *mode == onav::Mode::kTrain) {
      throw onav::Error("--mode: \"" + mode_name + "\" is not challenge or gt");
    }
    if (trace && out.empty()) throw onav::Error("--trace needs --out RUN_DIR (the traces go there)");
    if (agent_name != "oracle" && agent_name != "random" && agent_name != "forward") {
      throw onav::Error("--agent: \"" + agent_name + "\" is not one of oracle, random, forward");
    }
    std::optional<TemporaryDirectory> temporary;
    if (out.empty()) out = temporary.emplace().path;

    onav::service::RunOptions options;
    options.split = split;
    options.scenes = scenes;
    options.run_dir = out;
    options.config = onav::task::config_for(*mode);
    options.config.rules.num_actions = actions;
    options.trace = trace;
    options.max_episodes = max_episodes;
    onav::service::Run run(options);

    onav::sim::Renderer renderer;
    onav::task::Environment env(options.config, &renderer);
    std::unique_ptr<onav::Agent> agent =
        agent_name == "oracle" ? onav::task::make_oracle(&env)
                               : onav::agent::make_baseline(agent_name, seed, stop_probability);
    double success = 0;
    size_t played = 0;
    onav::service::play(&run, agent.get(), &env,
                        [&](const onav::service::EpisodeRecord& r, size_t done, size_t total) {
                          ++played;
                          success += r.failed ? 0.0 : r.metrics.success;
                          if (quiet) return;
                          if (r.failed) {
                            std::fprintf(stderr, "[%zu/%zu] %s: %s: %s\n", done, total, r.episode_id.c_str(),
                                         r.failure_mode.c_str(), r.reason.c_str());
                            return;
                          }
                          std::fprintf(stderr,
                                       "[%zu/%zu] %s %-16s success %.0f spl %.3f softspl %.3f d %.2f steps %d %s "
                                       "(mean success %.3f)\n",
                                       done, total, r.episode_id.c_str(), r.category.c_str(), r.metrics.success,
                                       r.metrics.spl, r.metrics.softspl, r.metrics.distance_to_goal, r.metrics.steps,
                                       r.failure_mode.c_str(), success / static_cast<double>(played));
                        });
    if (!run.complete()) {
      throw onav::Error("the run is not complete: " + std::to_string(run.size() - run.available()) +
                        " episodes are claimed by another process sharing " + out.string());
    }
    run.write_results();
    std::fputs(onav::service::results_table(out).c_str(), stdout);

    const onav::service::Summary s = onav::service::summarise(run.records());
    const auto ci = [](double v) { return std::isnan(v) ? nlohmann::json() : nlohmann::json(v); };
    const nlohmann::json line = {{"agent", agent->name()},
                                 {"mode", mode_name},
                                 {"episodes", s.episodes},
                                 {"failed", s.failed},
                                 {"unplayable", s.unplayable},
                                 {"success", s.success.mean},
                                 {"spl", s.spl.mean},
                                 {"softspl", s.softspl.mean},
                                 {"distance_to_goal", s.distance_to_goal.mean},
                                 {"success_ci95", ci(s.success.ci95)},
                                 {"spl_ci95", ci(s.spl.ci95)},
                                 {"failure_modes", s.failure_modes}};
    std::printf("%s\n", line.dump().c_str());
    return 0;
  } catch (const onav::Error& e) {
    std::fprintf(stderr, "onav-eval: %s\n", e.what());
    return 1;
  }
}
