// The policy network in libtorch (spec/METHOD.md, "Network"). Included only by agent/policy
// .cpp files and tests: everything else goes through agent/policy/policy.h.
//
// Module names are the checkpoint's: running_stats, semantic_embedding, visual.{backbone,
// compression, fc}, goal_embedding, belief_<task> (or belief_single), query, head_act and
// head_tether (each .actor and .critic).
#pragma once

#include <torch/torch.h>

#include <functional>
#include <string>
#include <vector>

#include "agent/policy/policy.h"

namespace onav::policy {

// Running mean and variance of the four channels [r, g, b, d] (Welford, batched), counted in
// images: a batch of N frames adds N to the count, whatever their size (spec/METHOD.md).
// Buffers: mean (4), var (4), count (scalar, initially 1e4). PolicyNet updates them in its
// training-mode forward only, from the batch, before normalising it; acting (eval) uses them
// frozen.
class RunningMeanVarImpl : public torch::nn::Module {
 public:
  // Combines one worker's batch statistics with the other workers' before they are folded in
  // (distributed training): `batch` is (2, C) float64 [mean; var] to be averaged in place over
  // the workers, `images` the batch's image count to be summed in place. Unset: one worker.
  using Merge = std::function<void(torch::Tensor* batch, double* images)>;

  explicit RunningMeanVarImpl(int64_t channels);
  // x: (N, C, H, W); returns (x - mean) / sqrt(max(var, 1e-2)).
  torch::Tensor forward(const torch::Tensor& x);
  // folds x's per-channel statistics (over N, H and W) into the running ones, counting N.
  void update(const torch::Tensor& x);
  // folds a batch's per-channel mean and (biased) variance, taken over `images` images.
  void fold(const torch::Tensor& batch_mean, const torch::Tensor& batch_var, double images);

  torch::Tensor mean, var, count;
  Merge merge;
};
TORCH_MODULE(RunningMeanVar);

// ResNet basic block with GroupNorm, convolutions without bias.
class BasicBlockImpl : public torch::nn::Module {
 public:
  BasicBlockImpl(int64_t in, int64_t out, int64_t stride, int64_t groups);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Conv2d conv1_{nullptr}, conv2_{nullptr}, down_conv_{nullptr};
  torch::nn::GroupNorm norm1_{nullptr}, norm2_{nullptr}, down_norm_{nullptr};
};
TORCH_MODULE(BasicBlock);

// The half-width ResNet-18: stem 7x7/2 + max-pool 3x3/2, layers [2, 2, 2, 2] of 32/64/128/256.
class ResNetImpl : public torch::nn::Module {
 public:
  ResNetImpl(int64_t in_channels, int64_t base, int64_t groups);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Conv2d stem_conv_{nullptr};
  torch::nn::GroupNorm stem_norm_{nullptr};
  torch::nn::Sequential layers_[4];
};
TORCH_MODULE(ResNet);

// Pre-pool, backbone, compression (conv 3x3 256->128 + GroupNorm(1) + ReLU) and the linear
// embedding: (N, 8, H, W) -> (N, belief_size).
class VisualEncoderImpl : public torch::nn::Module {
 public:
  explicit VisualEncoderImpl(const PolicyOptions& options);
  torch::Tensor forward(const torch::Tensor& x);
  // the same from the pre-pooled input (N, 8, H', W') (PolicyNet pools while it builds it)
  torch::Tensor forward_pooled(const torch::Tensor& x);

 private:
  ResNet backbone_{nullptr};
  torch::nn::Sequential compression_{nullptr};
  torch::nn::Linear fc_{nullptr};
};
TORCH_MODULE(VisualEncoder);

// Actor (orthogonal, gain 0.01) and critic (orthogonal, gain 1) on the fused belief.
class ActorCriticImpl : public torch::nn::Module {
 public:
  ActorCriticImpl(int64_t in, int64_t num_actions);
  torch::nn::Linear actor{nullptr}, critic{nullptr};
};
TORCH_MODULE(ActorCritic);

// One step of observations, batch N. Frames are H x W as the options say.
struct PolicyInput {
  torch::Tensor rgb;       // (N, H, W, 3) uint8 (or float 0..255)
  torch::Tensor depth;     // (N, H, W, 1) or (N, H, W) float, normalised to [0, 1] (the
                           // network multiplies it by PolicyOptions::depth_scale)
  torch::Tensor semantic;  // (N, H, W) int64 mpcat40 ids - 1 (-1 = void), or uint8 mpcat40
                           // ids (0 = void); undefined: all void
  torch::Tensor goal;      // (N) int64 goal category 0..20
  torch::Tensor gps;       // (N, 3) float metres, episode frame (2-D gps: height zeroed)
  torch::Tensor compass;   // (N, 1) float radians
  torch::Tensor sge;       // (N, 1) float in [0, 1]; ignored without SGE
};

struct PolicyOutput {
  std::vector<torch::Tensor> logits;  // per head: (N, A)
  std::vector<torch::Tensor> values;  // per head: (N, 1)
  torch::Tensor hidden;               // (N, K, hidden) the new beliefs (= the belief outputs);
                                      // of a sequence, each step's (rows as the input's)
  torch::Tensor fused;                // (N, hidden) the fused belief, after dropout
  torch::Tensor visual;               // (N, belief_size) the visual embedding
  torch::Tensor attention;            // (N, K) attention weights; undefined without attention
  torch::Tensor attention_entropy;    // (N) entropy of the weights; zeros without attention
};

struct ActResult {
  torch::Tensor actions;        // (N) int64
  torch::Tensor log_probs;      // (N) of the chosen actions under the acting head
  torch::Tensor probabilities;  // (N, A) the acting head's distribution
  torch::Tensor values;         // (N, 1) the acting head's value
  torch::Tensor hidden;         // (N, K, hidden)
};

class PolicyNetImpl : public torch::nn::Module {
 public:
  explicit PolicyNetImpl(PolicyOptions options);

  // One step. hidden: (N, K, hidden_size); masks: (N, 1) float, 0 where an episode starts
  // (the beliefs are zeroed there before the step). In training mode this updates the running
  // statistics from the batch first (spec/METHOD.md), then applies dropout.
  PolicyOutput forward(const PolicyInput& input, const torch::Tensor& hidden, const torch::Tensor& masks);

  // `steps` consecutive steps of N environments at once (the PPO update's replay): the input's
  // and the masks' rows are time-major (row s * N + e is environment e's step s), hidden is
  // (N, K, hidden_size) before step 0. The CNN runs once on all rows; each GRU runs over the
  // spans between episode starts. Every output has one row per input row; out.hidden's last N
  // rows are the beliefs after the last step.
  PolicyOutput forward_sequence(const PolicyInput& input, const torch::Tensor& hidden, const torch::Tensor& masks,
                                int64_t steps);

  // Acts with head `head` (0, or 1 when tethered): samples from the distribution with
  // `generator` or, when greedy, takes its argmax. Runs without gradients; the module's mode
  // (train / eval) decides dropout, so call eval() first to act as at test time.
  ActResult act(const PolicyInput& input, const torch::Tensor& hidden, const torch::Tensor& masks, bool greedy,
                int head, at::Generator generator);

  // Zero beliefs for a batch of n.
  torch::Tensor initial_hidden(int64_t n) const;

  // (N, 4, H, W) float: [r, g, b, d] with rgb / 255, before normalisation (for update()).
  torch::Tensor rgbd(const PolicyInput& input) const;

  const PolicyOptions& options() const { return options_; }
  int num_heads() const { return options_.tethered ? 2 : 1; }

  RunningMeanVar running_stats{nullptr};

 private:
  PolicyOptions options_;
  torch::nn::Embedding semantic_embedding_{nullptr}, goal_embedding_{nullptr};
  VisualEncoder visual_{nullptr};
  std::vector<torch::nn::GRU> beliefs_;
  torch::nn::Linear query_{nullptr};
  std::vector<ActorCritic> heads_;
};
TORCH_MODULE(PolicyNet);

// A network with the options, its weights drawn from `seed` (the same seed, the same weights).
PolicyNet make_policy_net(const PolicyOptions& options, uint64_t seed);

// Trainable parameters (requires_grad) of a module and its children.
int64_t count_trainable(const torch::nn::Module& module);

// Warm-starts a goal-mask network from one without (PolicyOptions::goal_mask false in `from`,
// true in `to`, every other option equal): every tensor is copied, and the stem's new input
// channel starts at zero, so `to` computes what `from` did until it learns to use the mask.
// Throws onav::Error naming the difference when the options are not so.
void widen_to_goal_mask(PolicyNetImpl& from, PolicyNetImpl& to);

}  // namespace onav::policy
