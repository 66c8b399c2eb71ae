// PPO's pieces as spec/METHOD.md writes them ("PPO", "Tethered policy update"), on tensors.
// Includes libtorch: only trainer/ sources and tests include it.
#pragma once

#include <torch/torch.h>

namespace onav::trainer {

// Advantages of one head over a rollout of T steps and N environments:
//   delta_s = r_s + gamma m_{s+1} V_{s+1} - V_s,  A_s = delta_s + gamma lambda c_s m_{s+1} A_{s+1}
// rewards (T, N); values (T + 1, N) (row T: the bootstrap); masks (T + 1, N), 0 where
// observation s starts an episode (so m_{s+1} = 0 after a terminal step, a timeout included);
// c (T, N) the truncated importance weights, or undefined for 1. Returns (T, N).
torch::Tensor advantages(const torch::Tensor& rewards, const torch::Tensor& values, const torch::Tensor& masks,
                         const torch::Tensor& c, double gamma, double lambda);

// The tethered update's weights c_s = clip(pi_k_old(a_s) / pi_b_old(a_s), 0.01, 1) from the
// log-probabilities of the executed actions.
torch::Tensor truncated_ratio(const torch::Tensor& log_p_k_old, const torch::Tensor& log_p_b_old);

// L_V = 0.5 mean(max((V - R)^2, (V_c - R)^2)), V_c = V_old + clamp(V - V_old, -clip, clip).
torch::Tensor clipped_value_loss(const torch::Tensor& values, const torch::Tensor& old_values,
                                 const torch::Tensor& returns, double clip);

// L_pi = -mean(min(rho A, clamp(rho, 1 - clip, 1 + clip) A)), rho = exp(log_p - log_p_old).
// For a head that is not the behaviour head, log_p_old is the behaviour head's.
torch::Tensor clipped_policy_loss(const torch::Tensor& log_p, const torch::Tensor& log_p_old,
                                  const torch::Tensor& advantages, double clip);

// Every head's advantages and returns (T, N, heads) with behaviour head b: head k's rewards,
// values and, for k != b, the weights c = truncated_ratio(log_p_k_old, log_p_b_old); R = A + V.
// rewards (T, N, heads), values (T + 1, N, heads), masks (T + 1, N), log_probs (T, N, heads)
// of the executed actions under each head's old policy.
struct Returns {
  torch::Tensor advantages, returns;  // (T, N, heads)
};
Returns head_returns(const torch::Tensor& rewards, const torch::Tensor& values, const torch::Tensor& masks,
                     const torch::Tensor& log_probs, int behaviour, double gamma, double lambda);

// The policy, value and entropy terms of a minibatch of M rows over every head with behaviour
// head b: each head's ratio is against the behaviour head's old log-probability; with two
// heads, before the switch (b = 0) both heads' policy and value losses are averaged, after it
// (b = 1) only head 1's count; the entropy is averaged over the heads throughout.
struct HeadLosses {
  torch::Tensor policy, value, entropy;  // scalars
};
// logits / values: per head (M, A) / (M, 1) or (M); actions (M); old_log_probs, old_values,
// advantages, returns (M, heads).
HeadLosses head_losses(const std::vector<torch::Tensor>& logits, const std::vector<torch::Tensor>& values,
                       const torch::Tensor& actions, const torch::Tensor& old_log_probs,
                       const torch::Tensor& old_values, const torch::Tensor& advantages,
                       const torch::Tensor& returns, int behaviour, double clip, double value_clip);

}  // namespace onav::trainer

namespace onav::trainer {

// Behaviour cloning's terms (spec: trainer/config.h's BcConfig): policy = the mean over heads of
// the weighted cross-entropy -sum(w log pi_k(label)) / sum(w); value = 0; entropy as
// head_losses'. logits per head (M, A); labels (M) i64; weights (M) f32.
HeadLosses cloning_losses(const std::vector<torch::Tensor>& logits, const torch::Tensor& labels,
                          const torch::Tensor& weights);

}  // namespace onav::trainer
