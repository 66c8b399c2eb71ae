// The paper's evaluation protocol during training (spec/METHOD.md, "Evaluation protocol of the
// paper"): a checkpoint plays the split's val episodes in gt mode with sampled actions, in
// process, through service::Run and service::play with a policy::PolicyAgent, so the
// evaluation's directory is an ordinary run directory (journal, claims, results.json: what
// onav-server --print-results and onav-eval read, and what either resumes), and the checkpoint
// of the best SPL so far is kept as RUN_DIR/checkpoints/best.ckpt. Plain C++ (no libtorch).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

#include "common/log.h"
#include "trainer/config.h"

namespace onav::trainer {

// The episodes an evaluation plays (eval.episodes: "val" or "train") of a split directory
// written by `onav-dataset split`: SPLIT/objectnav/<which>/<which>.json.gz. Throws onav::Error
// naming the missing file and the ways out (a split with such scenes, or eval.every_frames: 0).
std::filesystem::path evaluation_episodes(const std::filesystem::path& split, const std::string& which);

// RUN_DIR/eval/<frames>: the run directory of the evaluation of the weights after `frames`.
std::filesystem::path eval_dir(const std::filesystem::path& run_dir, int64_t frames);

// One evaluation's scores (service::summarise over its records: an episode cut short or
// unplayable scores 0 and stays in the denominator).
struct EvalResult {
  std::filesystem::path run_dir;  // RUN_DIR/eval/<frames>
  int64_t frames = 0;             // of the weights evaluated
  size_t episodes = 0, failed = 0;
  double success = 0, spl = 0, softspl = 0;  // means over the episodes, in [0, 1]
  double seconds = 0;             // wall time of this call
  bool complete = true;           // false: stopped by `stop` before every episode was played
};

// Plays `checkpoint` (a policy or trainer checkpoint) on `split`'s val episodes (or its train
// episodes, config.eval.episodes; the first config.eval.max_episodes, spread over the train
// file) in gt mode (with run.semantics: predicted, in challenge mode with
// the configuration's segmenter giving the semantics), the action space and head of the configuration,
// sampled from config.seed's per-episode streams, with config.eval.max_steps; into
// eval_dir(run_dir, frames), resuming what a run stopped there left, then writes results.json.
// Leaves libtorch's global generator as it found it (loading a checkpoint reseeds it), so a
// training run continues exactly whether or not it evaluated. Throws onav::Error (no val
// episodes, a checkpoint that does not load, a journal that cannot be written). `stop`, when
// set (SIGINT, SIGTERM), ends it after the episode in flight: complete is false, results.json
// is not written, and a later call resumes the directory.
EvalResult evaluate(const std::string& checkpoint, const std::filesystem::path& split,
                    const std::filesystem::path& run_dir, int64_t frames, const TrainConfig& config,
                    const Log& log, const std::atomic<bool>* stop = nullptr);

// evaluate() into `dir` itself instead of RUN_DIR/eval/<frames> (onav-train eval): a
// checkpoint's evaluation of its own, an ordinary run directory that a stopped call resumes.
// The result's frames are the checkpoint's.
EvalResult evaluate_checkpoint(const std::string& checkpoint, const std::filesystem::path& split,
                               const std::filesystem::path& dir, const TrainConfig& config, const Log& log,
                               const std::atomic<bool>* stop = nullptr);

// The configuration onav-train eval plays a checkpoint with: the file `config_path` names when
// it is not empty, else the checkpoint's own (the effective training configuration every
// trainer checkpoint and every export holds). Throws onav::Error naming the checkpoint when it
// does not load or holds no configuration and none is named.
TrainConfig evaluation_config(const std::string& checkpoint, const std::string& config_path);

// Keeps RUN_DIR/checkpoints/best.ckpt: when `result` is the first evaluation or its SPL beats
// the best so far (RUN_DIR/eval/best.json: frames, spl, success, checkpoint), copies
// `checkpoint` there atomically and rewrites best.json. Returns whether it did. Throws
// onav::Error when a file cannot be read or written.
bool keep_best(const EvalResult& result, const std::string& checkpoint, const std::filesystem::path& run_dir);

// Whether eval_dir(run_dir, frames) holds a finished evaluation (its results.json).
bool evaluated(const std::filesystem::path& run_dir, int64_t frames);

}  // namespace onav::trainer
