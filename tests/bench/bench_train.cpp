// onav-bench train: the whole training loop of onav-train's default configuration (6 actions,
// tethered, the six auxiliary tasks; 4 train-mode environments x 128 steps at 240x320, acting
// batched, 4 epochs x 2 minibatches of PPO) on a generated split, through trainer::train as
// onav-train runs it (2 libtorch threads, evaluation off), with each update's time split into
// the environments (stepping + rendering), acting and learning as the trainer measures it
// (RUN_DIR/metrics.jsonl), the update's arithmetic rate against a libtorch GEMM at the same
// thread count in the same run, and the peak resident memory. Run it with
// OMP_WAIT_POLICY=passive in the environment, as ctest and onav-agent do.
#include <sys/resource.h>
#include <torch/torch.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "agent/policy/policy.h"
#include "agent/policy/threads.h"
#include "common/check.h"
#include "server/sim/renderer.h"
#include "server/task/episode_generator.h"
#include "tests/bench/bench.h"
#include "trainer/config.h"
#include "trainer/trainer.h"

namespace onav::bench {

namespace {

namespace fs = std::filesystem;

// a folder removed when the suite ends
struct ScratchDir {
  fs::path path;
  ScratchDir() : path(fs::temp_directory_path() / ("onav-bench-train-" + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

}  // namespace

int run_train(const Options& options) {
  trainer::TrainConfig config;  // the defaults (base-6.yaml) with the tethered head (tether-6.yaml)
  config.policy.tethered = true;
  config.seed = options.seed;
  config.checkpoint_every = 1000000;  // one checkpoint, when the run ends (outside the timings)
  config.eval.every_frames = 0;
  const int64_t per_update = static_cast<int64_t>(config.ppo.envs) * config.ppo.rollout;
  const int warmup = options.quick ? 0 : 1, measured = options.quick ? 1 : 3;
  config.frames = per_update * (warmup + measured);
  policy::configure_cpu_threads(config.threads);
  if (!policy::openmp_waits_passively())
    std::fprintf(stderr, "onav-bench train: OMP_WAIT_POLICY=passive is not set; the figures include spinning\n");
  const std::string setup = std::to_string(config.threads) + " threads";

  // the machine's GEMM rate at the same thread count
  double peak = 0;
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor a = torch::rand({1024, 1024}), b = torch::rand({1024, 1024});
    torch::Tensor c;
    peak = 2.0 * 1024 * 1024 * 1024 * rate([&] { c = torch::mm(a, b); }, options.quick ? 1.0 : 3.0) / 1e9;
  }
  emit("train", "gemm_gflops_per_s", peak, "GFLOP/s", "torch::mm 1024x1024 float, " + setup);

  // a small generated split: two houses, coarse view points (the episodes' quality does not
  // change the cost of a step)
  ScratchDir scratch;
  {
    std::fprintf(stderr, "onav-bench train: generating a split of 2 train houses\n");
    sim::Renderer renderer({}, Log::silent());
    task::SplitOptions split;
    split.train_scenes = 2;
    split.val_scenes = 0;
    split.test_scenes = 0;
    split.episodes_per_scene = 20;
    split.seed = options.seed;
    split.view_points.grid = 0.25f;
    split.view_points.render_width = 64;
    split.view_points.render_height = 48;
    task::generate_split(scratch.path / "split", split, &renderer);
  }
  config.split = (scratch.path / "split").string();

  std::fprintf(stderr, "onav-bench train: %d update(s) of %d envs x %d steps at %dx%d (%d warm-up)\n",
               warmup + measured, config.ppo.envs, config.ppo.rollout, config.policy.height,
               config.policy.width, warmup);
  trainer::RunOptions run;
  run.out = (scratch.path / "run").string();
  run.progress = false;
  const trainer::RunSummary summary = trainer::train(config, run, Log::silent());
  ONAV_CHECK(summary.updates == warmup + measured);

  // the trainer's own time split of the measured updates
  double env = 0, act = 0, learn = 0, rollout = 0;
  {
    std::ifstream metrics(fs::path(run.out) / "metrics.jsonl");
    int line_no = 0;
    for (std::string line; std::getline(metrics, line);) {
      if (line.empty() || line_no++ < warmup) continue;
      const nlohmann::json m = nlohmann::json::parse(line);
      env += m.at("time_env_s").get<double>() + m.at("time_render_s").get<double>();
      act += m.at("time_act_s").get<double>();
      rollout += m.at("time_rollout_s").get<double>();
      learn += m.at("time_learn_s").get<double>();
    }
  }
  const double total = rollout + learn, frames = static_cast<double>(per_update) * measured;
  const std::string shape = std::to_string(config.ppo.envs) + " envs x " + std::to_string(config.ppo.rollout) +
                            " steps, " + std::to_string(config.policy.height) + "x" +
                            std::to_string(config.policy.width) + ", " + setup +
                            (options.quick ? ", the first update (cold)" : ", after one warm-up update");
  emit("train", "train_frames_per_s", frames / total, "frames/s", "rollout + update: " + shape);
  emit("train", "update_s", total / measured, "s", "one rollout + one PPO update");
  emit("train", "env_fraction", env / total, "ratio", "stepping + rendering the environments");
  emit("train", "act_fraction", act / total, "ratio", "the batched forward that acts (and the bootstrap)");
  emit("train", "learn_fraction", learn / total, "ratio", "returns + PPO epochs + auxiliary losses + Adam");
  emit("train", "other_fraction", (rollout - env - act) / total, "ratio", "the rollout's copies and bookkeeping");

  // the update's arithmetic: each epoch runs every frame forward and backward (about twice the
  // forward's multiply-accumulates), the network's layers only (the auxiliary tasks' small
  // heads, norms and activations left out: a lower bound)
  const double update_flop = config.ppo.epochs * static_cast<double>(per_update) * 3.0 * 2.0 * policy_macs(config.policy);
  const double learn_rate = update_flop * measured / learn / 1e9;
  emit("train", "learn_gflops_per_s", learn_rate, "GFLOP/s",
       "network forward + backward over " + std::to_string(config.ppo.epochs) + " epochs, per second of learning");
  emit("train", "learn_vs_gemm_peak", learn_rate / peak, "ratio", "learn_gflops_per_s / gemm_gflops_per_s");

  rusage usage{};
  ::getrusage(RUSAGE_SELF, &usage);
  emit("train", "peak_rss_mb", static_cast<double>(usage.ru_maxrss) / 1024.0, "MB", "the whole process (ru_maxrss)");
  return 0;
}

}  // namespace onav::bench
