// onav-bench learn --curriculum SPLIT --config FILE --out RUN_DIR [--warm-start CKPT] [--frames N]
// [--resume]: learning shown. Trains with onav-train's own loop (trainer::train) on an easy
// curriculum, a split made by `onav-dataset split --single-storey --max-rooms 3
// --max-start-distance 3` (small single-storey houses, starts within 3 m of the goal), and
// prints from the run's metrics its in-run evaluations on the curriculum's val episodes: success
// against frames and wall time, the best, and whether it reached the goal of 80 % (with
// eval.episodes: train, the same on its train episodes, and no goal). Hours on a
// 2-core machine, so not a CI test; --resume continues an interrupted run, and an interrupted
// run (Ctrl-C ends it after the update in progress) still prints what it measured.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "common/check.h"
#include "common/log.h"
#include "tests/bench/bench.h"
#include "trainer/config.h"
#include "trainer/evaluation.h"
#include "trainer/trainer.h"

namespace onav::bench {

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

constexpr double kGoal = 0.80;  // issue 11: success on the curriculum's val episodes

}  // namespace

int run_curriculum(const Options& options) {
  if (options.config.empty()) throw Error("learn --curriculum: name the training configuration (--config FILE)");
  if (options.out.empty()) throw Error("learn --curriculum: name the run directory (--out RUN_DIR)");
  const trainer::TrainConfig config = trainer::load_config(options.config, options.warm_start);
  if (config.eval.every_frames <= 0) {
    throw Error(options.config + ": eval.every_frames is 0: the curriculum's success is measured by the in-run evaluations");
  }
  // eval.episodes: train measures the policy alone on its own training episodes (a diagnosis);
  // the goal is on val
  const std::string on = config.eval.episodes;
  const std::string metric = "curriculum_" + on + "_success";
  trainer::RunOptions run;
  run.out = options.out;
  run.split = options.curriculum;
  run.frames = options.frames;
  run.warm_start = options.warm_start;
  run.resume = options.resume;
  run.stop = &g_stop;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const trainer::RunSummary summary = trainer::train(config, run, Log());
  // the in-run evaluations fall on multiples of eval.every_frames; the end gets one too
  std::string final_note;
  double final_success = -1;
  if (!summary.stopped && !trainer::evaluated(options.out, summary.frames)) {
    trainer::TrainConfig effective = config;
    effective.split = options.curriculum.empty() ? config.split : options.curriculum;
    const trainer::EvalResult r = trainer::evaluate(summary.last_checkpoint, effective.split, options.out,
                                                    summary.frames, effective, Log(), &g_stop);
    if (r.complete) {
      final_success = r.success;
      final_note = "frames " + std::to_string(r.frames) + " (the end), " + std::to_string(r.episodes) +
                   " " + on + " episodes, SPL " + std::to_string(r.spl);
    }
  }

  // the evaluations, with the wall time spent up to each (rollouts, updates, evaluations)
  const std::filesystem::path metrics = std::filesystem::path(options.out) / "metrics.jsonl";
  std::ifstream in(metrics);
  if (!in) throw Error(metrics.string() + ": cannot be read");
  double wall = 0, best = -1;
  int64_t best_frames = 0;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    nlohmann::json m;
    try {
      m = nlohmann::json::parse(line);
    } catch (const nlohmann::json::exception& e) {
      throw Error(metrics.string() + ":" + std::to_string(n) + ": not JSON (" + e.what() + ")");
    }
    wall += m.value("time_rollout_s", 0.0) + m.value("time_learn_s", 0.0) + m.value("time_eval_s", 0.0);
    if (!m.contains("eval_success")) continue;
    const double success = m["eval_success"].get<double>();
    const int64_t frames = m.value("frames", int64_t{0});
    emit("learn", metric, success, "fraction",
         "frames " + std::to_string(frames) + ", wall " + std::to_string(static_cast<int64_t>(wall)) + " s, " +
             std::to_string(m.value("eval_episodes", 0)) + " " + on + " episodes, SPL " +
             std::to_string(m.value("eval_spl", 0.0)));
    if (success > best) {
      best = success;
      best_frames = frames;
    }
  }
  if (final_success >= 0) {
    emit("learn", metric, final_success, "fraction", final_note);
    if (final_success > best) {
      best = final_success;
      best_frames = summary.frames;
    }
  }
  if (best < 0) {
    std::fprintf(stderr, "onav-bench learn: %s holds no evaluation yet\n", metrics.c_str());
    return 1;
  }
  emit("learn", "curriculum_best_" + on + "_success", best, "fraction",
       "at " + std::to_string(best_frames) + " frames; " + std::to_string(summary.frames) + " frames in all");
  if (on == "val") emit("learn", "curriculum_goal_met", best >= kGoal ? 1 : 0, "bool", "best val success >= 0.80");
  return 0;
}

}  // namespace onav::bench
