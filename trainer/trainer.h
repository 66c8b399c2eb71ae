// The training loop (spec/METHOD.md): rollouts of the environments with batched acting, the
// returns of each head (GAE; the tethered update's importance-weighted returns), PPO epochs
// over minibatches of whole environment trajectories with the auxiliary losses, Adam, and
// the run directory: RUN_DIR/config.yaml, RUN_DIR/metrics.jsonl (one JSON object per update),
// RUN_DIR/checkpoints/ckpt.<update>.ckpt, the evaluations on val (RUN_DIR/eval/<frames>/, ordinary
// run directories, and RUN_DIR/checkpoints/best.ckpt: trainer/evaluation.h) and TensorBoard's
// event files (RUN_DIR/events.out.tfevents.*: trainer/events.h). No libtorch type here.
//
// A trainer checkpoint is a policy checkpoint (agent/policy/checkpoint.h: onav-agent plays it
// as it is) with three more top-level entries: `auxiliary` (the auxiliary tasks' modules),
// `trainer` (the update count, every generator's state, the beliefs and masks of the
// environments, the environments' episodes and actions so far, counters) and `config_yaml`
// (the effective configuration). Its optimiser state covers the policy and the auxiliary
// modules, in that order.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include "common/log.h"
#include "trainer/config.h"

namespace onav::trainer {

struct RunOptions {
  std::string out;               // the run directory
  std::string split;             // overrides the configuration's run.split when not empty
  int64_t frames = -1;           // overrides run.frames when >= 0
  int threads = -1;              // overrides run.threads when > 0
  std::string warm_start;        // overrides run.warm_start when not empty
  bool resume = false;           // continue from the run directory's latest checkpoint
  bool progress = true;          // the progress line on stderr
  const std::atomic<bool>* stop = nullptr;  // set (by a signal handler) to end after this update
  // DD-PPO (trainer/distributed.h): this process is worker `rank` of `world_size`, joined at
  // `master` (HOST:PORT, rank 0 listens). Every worker names the same configuration and run
  // directory; rank 0 alone writes it (checkpoints, metrics, evaluations); a resumed run
  // continues exactly on rank 0, the other workers' environments start afresh.
  int rank = 0, world_size = 1;
  std::string master = "127.0.0.1:29500";
};

// What a run did.
struct RunSummary {
  int64_t updates = 0, frames = 0;   // at the end, counted from the run's start
  std::string last_checkpoint;       // path of the checkpoint written last
  std::string weights_sha256;        // of the policy at the end
  double frames_per_second = 0;      // of this process's work (resumed runs: since the resume)
  bool stopped = false;              // ended by `stop`
};

// Trains. Throws onav::Error on bad input (a split without train episodes, a run directory
// that already holds a run when not resuming, a checkpoint that does not fit the configuration).
RunSummary train(const TrainConfig& config, const RunOptions& options, const Log& log);

// Writes the policy of a trainer checkpoint alone (weights, architecture, configuration,
// frames): what onav-agent needs. Of a segmenter checkpoint, the segmenter without its
// optimiser state (what onav-agent --segmenter needs). With `auxiliary`, a policy's auxiliary
// modules too (still no optimiser state): a later stage warm-started from the export keeps
// them instead of starting them afresh; throws onav::Error naming the checkpoint when it holds
// none (an export, a configuration without auxiliary tasks) or is a segmenter's. The export
// keeps the checkpoint's play rule (agent/policy/checkpoint.h, PlayRule), or records
// `stop_threshold` (> 0) with how it was `chosen`, so that onav-agent plays it by that rule.
void export_checkpoint(const std::string& checkpoint, const std::string& out, bool auxiliary = false,
                       double stop_threshold = 0, const std::string& chosen = "");

// The latest RUN_DIR/checkpoints/ckpt.<update>.ckpt, "" when none.
std::string latest_checkpoint(const std::string& run_dir);

}  // namespace onav::trainer
