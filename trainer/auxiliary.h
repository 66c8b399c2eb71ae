// The six auxiliary tasks of spec/METHOD.md ("Auxiliary tasks"), each a module of its own
// whose loss reads one belief. Includes libtorch: only trainer/ sources and tests include it.
//
// A minibatch is t steps of n whole environment trajectories, rows time-major (row s * n + e).
// Window (s, j) is valid iff s + j + 1 <= t - 1 and no episode starts in (s, s + j + 1]; each
// valid term is kept independently with probability p, the kept terms are averaged and times
// beta, and an empty selection contributes 0.
#pragma once

#include <torch/torch.h>

#include <map>
#include <string>
#include <vector>

#include "trainer/config.h"

namespace onav::trainer {

// What the auxiliary losses see of one minibatch.
struct AuxBatch {
  int64_t steps = 0, envs = 0;  // t, n
  torch::Tensor visual;         // (t * n, D) phi_s: the visual embedding (gradients reach the CNN)
  torch::Tensor beliefs;        // (t * n, K, D) each belief's output after observation s
  torch::Tensor actions;        // (t * n) int64: the action taken at observation s
  torch::Tensor starts;         // (t * n) bool: observation s starts an episode
  torch::Tensor visits;         // (t * n) float: v_s, the 2.5 m voxel's visits at s (reset included)
  torch::Tensor coverage;       // (t * n) float: C_s, distinct 0.5 m cells so far
};

// The random draws of one task's loss. Undefined tensors are drawn from the generator; tests
// pass them. keep_a / keep_b: (t, n, k) bool (GID, ADP: (t, n, k) and (t, n, 1)), the
// subsample of the first and second term (CPC|A: positives, negatives; PBL: forward, reverse);
// negatives: (t * n, k) int64 rows of `visual` (CPC|A).
struct AuxDraws {
  torch::Tensor keep_a, keep_b, negatives;
};

// (t, n, k) bool: window (s, j) valid, j = 0..k-1, from starts (t, n) bool.
torch::Tensor window_valid(const torch::Tensor& starts, int64_t k);

// x (t, n, ...) at time s + offset + j for j = 0..k-1, clamped to t - 1: (t, n, k, ...).
torch::Tensor ahead(const torch::Tensor& x, int64_t offset, int64_t k);

// mean of `terms` over `keep` (bool, same shape); 0 when nothing is kept.
torch::Tensor kept_mean(const torch::Tensor& terms, const torch::Tensor& keep);

// One task. `h`: (t * n, D) its belief's outputs with the task's dropout applied.
class AuxTaskImpl : public torch::nn::Module {
 public:
  virtual torch::Tensor loss(const AuxBatch& batch, const torch::Tensor& h, AuxDraws* draws,
                             at::Generator generator) = 0;
};

// CPC|A: a query GRU from h_s fed the actions, a classifier of [x, q] (positives phi_{s+j+1},
// negatives from a permutation of all slots).
class CpcaImpl : public AuxTaskImpl {
 public:
  CpcaImpl(int64_t hidden, int num_actions, AuxTaskConfig config);
  torch::Tensor loss(const AuxBatch& batch, const torch::Tensor& h, AuxDraws* draws, at::Generator generator) override;
  // (t, n, k, D) the queries q_{s, j}
  torch::Tensor queries(const AuxBatch& batch, const torch::Tensor& h);

  torch::nn::Embedding action_embedding{nullptr};
  torch::nn::GRU query{nullptr};
  torch::nn::Sequential classifier{nullptr};
  AuxTaskConfig config;
};
TORCH_MODULE(Cpca);

// PBL: forward MLP f predicting N(phi_{s+j+1}) from q_{s,j}, reverse MLP g predicting h_{s+j+1}
// from N(phi_{s+j+1}), and the two unmasked norm terms.
class PblImpl : public AuxTaskImpl {
 public:
  PblImpl(int64_t hidden, int num_actions, AuxTaskConfig config, double phi_norm, double prediction_norm);
  torch::Tensor loss(const AuxBatch& batch, const torch::Tensor& h, AuxDraws* draws, at::Generator generator) override;

  torch::nn::Embedding action_embedding{nullptr};
  torch::nn::GRU query{nullptr};
  torch::nn::Sequential forward_model{nullptr}, reverse_model{nullptr};
  AuxTaskConfig config;
  double phi_norm, prediction_norm;
};
TORCH_MODULE(Pbl);

// GID: the actions a_s .. a_{s+k-1} from [h_s, phi_s, phi_{s+k}] through a GRU of 32.
class GidImpl : public AuxTaskImpl {
 public:
  GidImpl(int64_t hidden, int num_actions, AuxTaskConfig config);
  torch::Tensor loss(const AuxBatch& batch, const torch::Tensor& h, AuxDraws* draws, at::Generator generator) override;

  torch::nn::Embedding action_embedding{nullptr};
  torch::nn::Linear init{nullptr}, classifier{nullptr};
  torch::nn::GRU gru{nullptr};
  AuxTaskConfig config;
};
TORCH_MODULE(Gid);

// ADP: the histogram of a_s .. a_{s+k-1} from [h_s, phi_{s+k}]; KL(y || p_hat).
class AdpImpl : public AuxTaskImpl {
 public:
  AdpImpl(int64_t hidden, int num_actions, AuxTaskConfig config);
  torch::Tensor loss(const AuxBatch& batch, const torch::Tensor& h, AuxDraws* draws, at::Generator generator) override;

  torch::nn::Sequential mlp{nullptr};
  AuxTaskConfig config;
  int num_actions;
};
TORCH_MODULE(Adp);

// CP: clamp(C_{s+j+1} - C_s, 0, 9) as 10 classes from [h_s, v_s / 500] and the actions.
class CoveragePredictionImpl : public AuxTaskImpl {
 public:
  CoveragePredictionImpl(int64_t hidden, int num_actions, AuxTaskConfig config);
  torch::Tensor loss(const AuxBatch& batch, const torch::Tensor& h, AuxDraws* draws, at::Generator generator) override;

  torch::nn::Embedding action_embedding{nullptr};
  torch::nn::Linear init{nullptr}, classifier{nullptr};
  torch::nn::GRU gru{nullptr};
  AuxTaskConfig config;
};
TORCH_MODULE(CoveragePrediction);

// The enabled tasks' modules, registered under their task names (the checkpoint's
// "auxiliary.<task>"). A task the configuration leaves out has no module and no loss.
class AuxiliaryTasksImpl : public torch::nn::Module {
 public:
  AuxiliaryTasksImpl(const policy::PolicyOptions& policy, const AuxConfig& config);
  // Each enabled task's loss, by name (already times beta).
  std::map<std::string, torch::Tensor> losses(const AuxBatch& batch, at::Generator generator);
  const std::vector<std::string>& tasks() const { return names_; }
  AuxTaskImpl& task(const std::string& name);

 private:
  AuxConfig config_;
  std::vector<std::string> names_;
  std::vector<int64_t> belief_index_;
  std::vector<std::shared_ptr<AuxTaskImpl>> tasks_;
};
TORCH_MODULE(AuxiliaryTasks);

}  // namespace onav::trainer
