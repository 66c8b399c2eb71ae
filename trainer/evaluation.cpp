#include "trainer/evaluation.h"

#include <torch/torch.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "agent/policy/checkpoint.h"
#include "agent/policy/policy_agent.h"
#include "common/check.h"
#include "common/file.h"
#include "server/service/run.h"
#include "server/sim/renderer.h"
#include "server/task/dataset.h"
#include "server/task/env.h"
#include "server/task/rules.h"

namespace onav::trainer {

namespace fs = std::filesystem;

namespace {

std::string read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot read");
  std::ostringstream s;
  s << in.rdbuf();
  if (!in.good() && !in.eof()) throw Error(path.string() + ": cannot read");
  return s.str();
}

// libtorch's global generator, put back as it was when the scope ends
class GlobalGeneratorGuard {
 public:
  GlobalGeneratorGuard() : state_(at::detail::getDefaultCPUGenerator().get_state()) {}
  ~GlobalGeneratorGuard() {
    at::Generator g = at::detail::getDefaultCPUGenerator();
    g.set_state(state_);
  }
  GlobalGeneratorGuard(const GlobalGeneratorGuard&) = delete;
  GlobalGeneratorGuard& operator=(const GlobalGeneratorGuard&) = delete;

 private:
  torch::Tensor state_;
};

// eval.episodes: train with eval.max_episodes N: the split's train episodes are grouped by
// scene, so its first N would be one or two houses; instead N spread evenly over the file
// (the i-th at floor(i * n / N)), written into the evaluation's directory, where a resumed
// evaluation finds the same. Returns the episode file the run plays whole.
fs::path train_sample(const fs::path& file, const fs::path& run_dir, int max_episodes) {
  if (max_episodes < 0) return file;
  task::Dataset d = task::read_dataset(file);
  const size_t n = d.episodes.size(), want = static_cast<size_t>(max_episodes);
  if (n <= want) return file;
  std::vector<task::Episode> spread;
  for (size_t i = 0; i < want; ++i) spread.push_back(d.episodes[i * n / want]);
  d.episodes = std::move(spread);
  const fs::path sample = run_dir / "train-episodes.json.gz";
  task::write_dataset(d, sample);
  return sample;
}

}  // namespace

fs::path evaluation_episodes(const fs::path& split, const std::string& which) {
  const fs::path file = split / "objectnav" / which / (which + ".json.gz");
  if (!fs::is_regular_file(file))
    throw Error(split.string() + ": no " + which + " episodes to evaluate on (" + file.string() +
                " is missing): make the split with " + which + " scenes (onav-dataset split --" + which +
                "-scenes N), or turn evaluation off (eval.every_frames: 0)");
  return file;
}

fs::path eval_dir(const fs::path& run_dir, int64_t frames) { return run_dir / "eval" / std::to_string(frames); }

bool evaluated(const fs::path& run_dir, int64_t frames) {
  return fs::is_regular_file(eval_dir(run_dir, frames) / "results.json");
}

namespace {

// evaluate() and evaluate_checkpoint(): into `dir`, the weights after `frames`
EvalResult evaluate_into(const std::string& checkpoint, const fs::path& split, const fs::path& dir, int64_t frames,
                         const TrainConfig& config, const Log& log, const std::atomic<bool>* stop) {
  const auto t0 = std::chrono::steady_clock::now();
  GlobalGeneratorGuard keep_generator;

  // the run: gt mode (the challenge's sensors plus semantics) with the policy's action space;
  // with predicted semantics challenge mode, the agent's segmenter giving its semantics
  const bool predicted = config.semantics == "predicted";
  service::RunOptions options;
  options.split = evaluation_episodes(split, config.eval.episodes);
  options.scenes = split / "scenes";
  options.run_dir = dir;
  options.config = task::config_for(predicted ? Mode::kChallenge : Mode::kGt);
  options.config.rules.num_actions = config.policy.num_actions;
  options.config.rules.max_steps = config.eval.max_steps;
  options.max_episodes = config.eval.max_episodes;
  fs::create_directories(options.run_dir);
  if (config.eval.episodes == "train") {
    options.split = train_sample(options.split, options.run_dir, options.max_episodes);
    options.max_episodes = -1;
  }
  service::Run run(options, log);

  // the agent over the checkpoint's weights: ground-truth or the segmenter's semantics, sampled
  // actions as the paper's (or their argmax, eval.greedy)
  policy::PolicyAgentOptions agent_options;
  agent_options.checkpoint = checkpoint;
  agent_options.semantics = predicted ? policy::Semantics::kSegmenter : policy::Semantics::kGroundTruth;
  if (predicted) agent_options.segmenter = config.segmenter;
  agent_options.head = policy::head_from_name(config.eval.head);
  agent_options.greedy = config.eval.greedy;
  agent_options.stop_threshold = config.eval.stop_threshold;
  agent_options.seed = config.seed;
  policy::PolicyAgent agent(agent_options);

  // its own renderer: the training environments' one stays as it is
  sim::Renderer renderer({}, Log::silent());
  task::Environment env(options.config, &renderer);
  service::play(&run, &agent, &env, {}, stop);
  if (stop && stop->load() && !run.complete()) {
    EvalResult r;
    r.run_dir = options.run_dir;
    r.frames = frames;
    r.complete = false;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  }
  if (!run.complete())
    throw Error(options.run_dir.string() + ": the evaluation is not complete: " +
                std::to_string(run.size() - run.available()) + " episodes are claimed by another process");
  run.write_results();

  const service::Summary s = service::summarise(run.records());
  EvalResult r;
  r.run_dir = options.run_dir;
  r.frames = frames;
  r.episodes = s.episodes;
  r.failed = s.failed;
  r.success = s.success.mean;
  r.spl = s.spl.mean;
  r.softspl = s.softspl.mean;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace

EvalResult evaluate(const std::string& checkpoint, const fs::path& split, const fs::path& run_dir, int64_t frames,
                    const TrainConfig& config, const Log& log, const std::atomic<bool>* stop) {
  return evaluate_into(checkpoint, split, eval_dir(run_dir, frames), frames, config, log, stop);
}

EvalResult evaluate_checkpoint(const std::string& checkpoint, const fs::path& split, const fs::path& dir,
                               const TrainConfig& config, const Log& log, const std::atomic<bool>* stop) {
  GlobalGeneratorGuard keep_generator;  // reading a checkpoint loads it, which reseeds it
  const int64_t frames = policy::read_checkpoint_info(checkpoint).frames;
  return evaluate_into(checkpoint, split, dir, frames, config, log, stop);
}

TrainConfig evaluation_config(const std::string& checkpoint, const std::string& config_path) {
  if (!config_path.empty()) return load_config(config_path);
  GlobalGeneratorGuard keep_generator;
  const policy::CheckpointInfo info = policy::read_checkpoint_info(checkpoint);
  // onav-train's checkpoints hold their effective configuration; others (an initial network's,
  // onav-agent --init's) hold no such object
  const nlohmann::json training = nlohmann::json::parse(info.training, nullptr, /*allow_exceptions=*/false);
  if (!training.is_object() || !training.contains("run"))
    throw Error(checkpoint + ": holds no training configuration to evaluate with: name one (--config FILE)");
  return config_from_yaml(info.training, checkpoint);
}

bool keep_best(const EvalResult& result, const std::string& checkpoint, const fs::path& run_dir) {
  const fs::path record = run_dir / "eval" / "best.json";
  if (fs::exists(record)) {
    nlohmann::json best;
    try {
      best = nlohmann::json::parse(read_bytes(record));
      if (result.spl <= best.at("spl").get<double>()) return false;
    } catch (const nlohmann::json::exception& e) {
      throw Error(record.string() + ": not a best-checkpoint record (" + e.what() + ")");
    }
  }
  write_file_atomically(run_dir / "checkpoints" / "best.ckpt", read_bytes(checkpoint), true);
  const nlohmann::json best = {{"frames", result.frames},
                               {"spl", result.spl},
                               {"success", result.success},
                               {"softspl", result.softspl},
                               {"episodes", result.episodes},
                               {"checkpoint", checkpoint},
                               {"eval_dir", result.run_dir.string()}};
  write_file_atomically(record, best.dump(2) + "\n", true);
  return true;
}

}  // namespace onav::trainer
