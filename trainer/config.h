// The trainer's configuration (spec/METHOD.md): a YAML file, which may extend another
// (`extends: base.yaml`, relative to the file). Every key is required once the chain is
// merged (trainer/configs/base.yaml names them all); an unknown key, a missing one or a bad
// value throws onav::Error naming the file, the key and the reason, before any work.
// No libtorch and no yaml-cpp type here.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "agent/policy/policy.h"

namespace onav::trainer {

// How a 3-D position falls into exploration voxels / coverage cells: floor (the default) or
// truncation toward zero (the release: the cells around the origin are twice as wide).
enum class VoxelRounding { kFloor, kTruncate };

struct RewardConfig {
  bool shaped = true;             // false: sparse (success only, no slack, no exploration)
  double slack = -1e-4;           // paid on every step, the last one included
  bool exploration = true;        // the visit-count bonus
  double exploration_scale = 0.25;
  double exploration_decay = 0.995;  // bonus at step t: scale * decay^(t + 1) / v
  double success = 2.5;
  // habitat's ObjectNav reward measure, beyond the paper: distance * (distance_to_goal before
  // the action - after it), metres; 0 = off (the paper's reward). Head 0 only, shaped only.
  double distance = 0;
  double voxel_size = 2.5;        // metres, 3-D cubes of the exploration reward
  double cell_size = 0.5;         // metres, 3-D cells of the mini coverage
  VoxelRounding rounding = VoxelRounding::kFloor;
};

// One auxiliary task's settings (the table of spec/METHOD.md).
struct AuxTaskConfig {
  int k = 0;              // window length
  double beta = 0;        // loss weight
  double p = 0;           // subsampling probability
};

struct AuxConfig {
  // tasks whose loss counts; every other belief is a "dummy" task (its belief stays, its loss
  // is zero), as the release ran ablations
  std::vector<std::string> tasks = policy::all_beliefs();
  AuxTaskConfig cpca_short{4, 0.05, 0.2};
  AuxTaskConfig cpca_long{32, 0.05, 0.2};
  AuxTaskConfig pbl{8, 0.15, 0.2};
  AuxTaskConfig gid{4, 0.1, 0.2};
  AuxTaskConfig adp{6, 0.25, 0.2};
  AuxTaskConfig coverage{16, 0.025, 0.4};
  double dropout = 0.1;   // the fresh dropout on the beliefs the tasks read
  double pbl_phi_norm = 0.002, pbl_prediction_norm = 0.02;  // PBL's unmasked norm terms

  const AuxTaskConfig& task(const std::string& name) const;
  bool enabled(const std::string& name) const;
};

struct PpoConfig {
  int envs = 4;                  // environments of this process
  int rollout = 128;             // steps per environment per update
  int epochs = 4;
  int minibatches = 2;           // split by environment
  double lr = 2.5e-4;
  double adam_eps = 1e-5;
  double clip = 0.2;             // on the ratio
  double value_clip = 0.2;       // V_c = V_old + clamp(V - V_old, -c, c)
  double value_coef = 0.5;       // L_V enters as value_coef * L_V
  double entropy_coef = -1;      // < 0: the paper's, 0.01 (4 actions) or 0.0075 (6)
  double attention_entropy_coef = 0.075;
  double gamma = 0.99, lambda = 0.95;
  double max_grad_norm = 0.5;
  // PIRLNav's schedule for RL after behaviour cloning, in frames since run.warm_start: the
  // critic alone learns for critic_warmup_frames (every other parameter's learning rate is 0),
  // then the others' rate ramps linearly to lr over actor_ramp_frames. 0 and 0: no schedule.
  int64_t critic_warmup_frames = 0;
  int64_t actor_ramp_frames = 0;

  double entropy(int num_actions) const {
    return entropy_coef >= 0 ? entropy_coef : (num_actions == 4 ? 0.01 : 0.0075);
  }
};

struct TetherConfig {
  int64_t switch_frames = 100000000;  // the behaviour head becomes 1 from this frame count
};

// Behaviour cloning from onav's A* oracle (server/task/oracle.h) instead of PPO: the rollout
// executes the oracle's action with probability teacher_forcing (1: teacher forcing; below 1:
// DAgger, the policy's own sampled action otherwise), and the oracle labels every step, so the
// policy learns to recover from its own mistakes. The loss is the cross-entropy of every head
// on the oracle's action, a step whose label differs from the previous step's (an inflection,
// the episode's first step included) weighted inflection_weight, plus the auxiliary losses and
// the attention entropy term; ppo.epochs, ppo.minibatches, ppo.lr and ppo.max_grad_norm apply.
// Values are not trained (bc-then-ppo's critic warm-up does that).
struct BcConfig {
  bool enabled = false;
  double teacher_forcing = 1.0;   // in [0, 1]
  double inflection_weight = 1.0; // >= 1 (1: every step alike)
  // the label of an episode's first N steps is TURN_LEFT while no goal pixel has been in view
  // (12: a full turn at 30 degrees), then the oracle's: the shortest-path oracle knows where
  // the goal is before it is seen, which no policy can imitate from its frames; 0: off
  int look_around = 0;
  // beyond the paper: the policy's own actions in a DAgger rollout follow eval.stop_threshold's
  // rule (STOP whenever its probability is at least this, else a sample of the other actions),
  // so the states it learns from are those the deployed rule reaches: a sampled STOP of small
  // probability no longer cuts an episode short before its later states are labelled; 0: sampled
  double stop_threshold = 0;
  // a file written by `onav-train demos`: the environments replay its episodes (drawn from it)
  // and the label is the recorded action, each step checked against the recorded pose; needs
  // teacher_forcing 1. Empty: the live oracle labels.
  std::string demos;
};

// The paper's evaluation protocol during training (spec/METHOD.md): the current weights play
// the split's val episodes (SPLIT/objectnav/val/val.json.gz) in gt mode with sampled actions,
// into RUN_DIR/eval/<frames>/ (an ordinary run directory); RUN_DIR/checkpoints/best.ckpt is
// the checkpoint of the best SPL so far (trainer/evaluation.h).
struct EvalConfig {
  int64_t every_frames = 4000000;  // frames between evaluations (and one when the run ends); 0: never
  int max_episodes = -1;           // the split's first N val episodes (all when < 0)
  int max_steps = 500;             // the challenge's step limit (lower only to test)
  std::string head = "auto";       // the head that plays (PolicyAgent: auto, act, tether)
  bool greedy = false;             // argmax actions instead of the paper's sampled ones
  // beyond the paper: STOP whenever its probability is at least this, else a sample of the
  // other actions (policy::PolicyAgentOptions::stop_threshold); 0: the paper's sampling
  double stop_threshold = 0;
  // the split's episodes played: "val" (the protocol), or "train" (SPLIT/objectnav/train: the
  // policy alone on episodes it trained on, which tells underfitting from overfitting; such an
  // evaluation keeps no best.ckpt)
  std::string episodes = "val";
};

struct TrainConfig {
  std::string source;            // the file it was read from (not a key)

  // run
  uint64_t seed = 0;
  int64_t frames = 125000000;    // environment frames to train for (all workers)
  int checkpoint_every = 1000;   // updates
  std::string split;             // a directory written by `onav-dataset split`
  // "ground_truth" (the renderer's) or "predicted": the frozen segmenter `segmenter` on each
  // training frame gives the semantic input and SGE (the paper's "+RedNet fine-tune")
  std::string semantics = "ground_truth";
  std::string segmenter;         // a segmenter checkpoint (onav-train segmenter); predicted only
  std::string warm_start;        // a checkpoint to start from (weights, optimiser, frames); "" none
  int threads = 2;               // libtorch's CPU threads
  int max_episode_steps = 500;

  policy::PolicyOptions policy;  // the network; height / width are the rendered frame's
  RewardConfig reward;
  AuxConfig aux;
  PpoConfig ppo;
  TetherConfig tether;
  BcConfig bc;
  EvalConfig eval;
};

// Reads a configuration and everything it extends. Throws onav::Error naming the file and
// key on any problem.
// warm_start, when not empty, replaces run.warm_start before the checks (onav-train run
// --warm-start), so that a configuration that needs one (bc-then-ppo.yaml) can take it there.
TrainConfig load_config(const std::string& path, const std::string& warm_start = "");

// Checks a configuration built in code (load_config's checks, on a configuration changed after
// it was read: onav-train eval's options). Throws onav::Error "SOURCE: key 'K': reason".
void check(const TrainConfig& config, const std::string& source);

// The effective configuration as YAML (what RUN_DIR/config.yaml holds: read back by
// load_config, it gives the same configuration) and as JSON (the checkpoint's "training").
std::string to_yaml(const TrainConfig& config);
std::string to_json(const TrainConfig& config);
// The configuration from the YAML text to_yaml wrote (a checkpoint's or a run's); `source`
// names it in errors.
TrainConfig config_from_yaml(const std::string& text, const std::string& source);

// The keys whose values differ between two configurations, each as "key: A vs B" (the values
// as YAML writes them), in the table's order.
std::vector<std::string> differences(const TrainConfig& a, const TrainConfig& b);

}  // namespace onav::trainer
