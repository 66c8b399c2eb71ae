#include "trainer/ppo.h"

#include "common/check.h"

namespace onav::trainer {

torch::Tensor advantages(const torch::Tensor& rewards, const torch::Tensor& values, const torch::Tensor& masks,
                         const torch::Tensor& c, double gamma, double lambda) {
  const int64_t t = rewards.size(0);
  ONAV_CHECK(values.size(0) == t + 1 && masks.size(0) == t + 1);
  torch::NoGradGuard no_grad;
  const torch::Tensor r = rewards.to(torch::kFloat64), v = values.to(torch::kFloat64), m = masks.to(torch::kFloat64);
  const torch::Tensor w = c.defined() ? c.to(torch::kFloat64) : torch::ones_like(r);
  torch::Tensor out = torch::zeros_like(r);
  torch::Tensor next = torch::zeros_like(r[0]);
  for (int64_t s = t - 1; s >= 0; --s) {
    const torch::Tensor delta = r[s] + gamma * m[s + 1] * v[s + 1] - v[s];
    next = delta + gamma * lambda * w[s] * m[s + 1] * next;
    out[s] = next;
  }
  return out.to(rewards.scalar_type());
}

torch::Tensor truncated_ratio(const torch::Tensor& log_p_k_old, const torch::Tensor& log_p_b_old) {
  return torch::exp(log_p_k_old - log_p_b_old).clamp(0.01, 1.0);
}

torch::Tensor clipped_value_loss(const torch::Tensor& values, const torch::Tensor& old_values,
                                 const torch::Tensor& returns, double clip) {
  const torch::Tensor clipped = old_values + (values - old_values).clamp(-clip, clip);
  return 0.5 * torch::max((values - returns).square(), (clipped - returns).square()).mean();
}

torch::Tensor clipped_policy_loss(const torch::Tensor& log_p, const torch::Tensor& log_p_old,
                                  const torch::Tensor& advantages, double clip) {
  const torch::Tensor ratio = torch::exp(log_p - log_p_old);
  return -torch::min(ratio * advantages, ratio.clamp(1.0 - clip, 1.0 + clip) * advantages).mean();
}

Returns head_returns(const torch::Tensor& rewards, const torch::Tensor& values, const torch::Tensor& masks,
                     const torch::Tensor& log_probs, int b, double gamma, double lambda) {
  const int64_t heads = rewards.size(2);
  ONAV_CHECK(b >= 0 && b < heads);
  std::vector<torch::Tensor> adv, ret;
  const torch::Tensor log_b = log_probs.select(2, b);
  for (int64_t k = 0; k < heads; ++k) {
    const torch::Tensor c = k == b ? torch::Tensor() : truncated_ratio(log_probs.select(2, k), log_b);
    const torch::Tensor v = values.select(2, k);
    adv.push_back(advantages(rewards.select(2, k), v, masks, c, gamma, lambda));
    ret.push_back(adv.back() + v.slice(0, 0, rewards.size(0)));
  }
  return {torch::stack(adv, 2), torch::stack(ret, 2)};
}

HeadLosses head_losses(const std::vector<torch::Tensor>& logits, const std::vector<torch::Tensor>& values,
                       const torch::Tensor& actions, const torch::Tensor& old_log_probs,
                       const torch::Tensor& old_values, const torch::Tensor& advantages,
                       const torch::Tensor& returns, int b, double clip, double value_clip) {
  const int64_t heads = static_cast<int64_t>(logits.size());
  ONAV_CHECK(b >= 0 && b < heads);
  const torch::Tensor old_b = old_log_probs.select(1, b);
  HeadLosses out{torch::zeros({}), torch::zeros({}), torch::zeros({})};
  int counted = 0;
  for (int64_t k = 0; k < heads; ++k) {
    const torch::Tensor log_p = torch::log_softmax(logits[static_cast<size_t>(k)], -1);
    out.entropy = out.entropy + (-(log_p.exp() * log_p).sum(-1)).mean();
    if (b == 1 && k == 0) continue;  // after the switch only the tethered head learns from PPO
    const torch::Tensor lp = log_p.gather(-1, actions.unsqueeze(-1)).squeeze(-1);
    out.policy = out.policy + clipped_policy_loss(lp, old_b, advantages.select(1, k), clip);
    out.value = out.value + clipped_value_loss(values[static_cast<size_t>(k)].reshape({-1}), old_values.select(1, k),
                                               returns.select(1, k), value_clip);
    ++counted;
  }
  out.policy = out.policy / counted;
  out.value = out.value / counted;
  out.entropy = out.entropy / static_cast<double>(heads);
  return out;
}

}  // namespace onav::trainer

namespace onav::trainer {

HeadLosses cloning_losses(const std::vector<torch::Tensor>& logits, const torch::Tensor& labels,
                          const torch::Tensor& weights) {
  ONAV_CHECK(!logits.empty());
  HeadLosses out{torch::zeros({}), torch::zeros({}), torch::zeros({})};
  const torch::Tensor w = weights.reshape({-1});
  for (const torch::Tensor& l : logits) {
    const torch::Tensor log_p = torch::log_softmax(l, -1);
    const torch::Tensor lp = log_p.gather(-1, labels.reshape({-1, 1})).squeeze(-1);
    out.policy = out.policy - (w * lp).sum() / w.sum();
    out.entropy = out.entropy + (-(log_p.exp() * log_p).sum(-1)).mean();
  }
  out.policy = out.policy / static_cast<double>(logits.size());
  out.entropy = out.entropy / static_cast<double>(logits.size());
  return out;
}

}  // namespace onav::trainer
