// trainer/ppo.cpp: GAE, value clipping, the clipped ratio, the tethered update's ratio
// replacement and importance-weighted returns, against numbers computed by hand.
#include "trainer/ppo.h"

#include <gtest/gtest.h>

#include <cmath>

namespace onav::trainer {
namespace {

torch::Tensor col(std::vector<float> v) { return torch::tensor(v).view({-1, 1}); }

TEST(Ppo, GaeByHandWithATerminalStepInside) {
  // T = 3, one environment; observation 2 starts a new episode (step 1 was terminal, or a
  // timeout: the same), gamma 0.9, lambda 0.5
  const torch::Tensor r = col({1, 0, 2}), v = col({0.5f, 1.0f, -1.0f, 3.0f}), m = col({1, 1, 0, 1});
  const torch::Tensor a = advantages(r, v, m, torch::Tensor(), 0.9, 0.5);
  // A_2 = 2 + 0.9 * 3 + 1 = 5.7; A_1 = 0 - 1 (no bootstrap, no carry) = -1;
  // A_0 = 1 + 0.9 * 1 - 0.5 + 0.45 * (-1) = 0.95
  EXPECT_NEAR(a[2].item<float>(), 5.7f, 1e-6);
  EXPECT_NEAR(a[1].item<float>(), -1.0f, 1e-6);
  EXPECT_NEAR(a[0].item<float>(), 0.95f, 1e-6);
  // importance weights enter the carry: c_0 = 0.5 gives A_0 = 1.4 + 0.45 * 0.5 * (-1)
  const torch::Tensor w = advantages(r, v, m, col({0.5f, 1, 1}), 0.9, 0.5);
  EXPECT_NEAR(w[0].item<float>(), 1.175f, 1e-6);
  EXPECT_NEAR(w[2].item<float>(), 5.7f, 1e-6);
}

TEST(Ppo, ValueClippingByHand) {
  // V_c = [0.7, 0.3]; max((V - R)^2, (V_c - R)^2) = [1.69, 0.09]; 0.5 * mean = 0.445
  const torch::Tensor l = clipped_value_loss(torch::tensor({1.0f, 0.0f}), torch::tensor({0.5f, 0.5f}),
                                             torch::tensor({2.0f, 0.0f}), 0.2);
  EXPECT_NEAR(l.item<float>(), 0.445f, 1e-6);
}

TEST(Ppo, ClippedRatioByHand) {
  // ratios 2 and 0.5, advantages 1 and -1: min(2, 1.2) = 1.2, min(-0.5, -0.8) = -0.8
  const torch::Tensor l = clipped_policy_loss(torch::log(torch::tensor({0.5f, 0.2f})),
                                              torch::log(torch::tensor({0.25f, 0.4f})), torch::tensor({1.0f, -1.0f}), 0.2);
  EXPECT_NEAR(l.item<float>(), -0.2f, 1e-6);
}

TEST(Ppo, TruncatedImportanceWeights) {
  const torch::Tensor c = truncated_ratio(torch::log(torch::tensor({0.3f, 0.9f, 0.001f})),
                                          torch::log(torch::tensor({0.6f, 0.3f, 0.5f})));
  EXPECT_NEAR(c[0].item<float>(), 0.5f, 1e-6);
  EXPECT_NEAR(c[1].item<float>(), 1.0f, 1e-6);   // clipped at 1
  EXPECT_NEAR(c[2].item<float>(), 0.01f, 1e-6);  // clipped at 0.01
}

TEST(Ppo, TetheredReturnsWeighTheHeadThatDidNotAct) {
  // two heads, T = 2, one environment, behaviour head 0; head 1's old probability of the
  // executed actions is half head 0's at step 0 (c_0 = 0.5) and twice at step 1 (c_1 = 1)
  const torch::Tensor rewards = torch::tensor({1.0f, 0.0f, 0.0f, 2.5f}).view({2, 1, 2});
  const torch::Tensor values = torch::tensor({0.1f, 0.2f, 0.3f, 0.4f, 1.0f, 2.0f}).view({3, 1, 2});
  const torch::Tensor masks = torch::ones({3, 1});
  const torch::Tensor log_probs = torch::log(torch::tensor({0.4f, 0.2f, 0.25f, 0.5f})).view({2, 1, 2});
  const Returns r = head_returns(rewards, values, masks, log_probs, 0, 0.9, 0.5);
  // head 0 (c = 1): A_1 = 0 + 0.9 * 1 - 0.3 = 0.6; A_0 = 1 + 0.9 * 0.3 - 0.1 + 0.45 * 0.6 = 1.44
  EXPECT_NEAR(r.advantages[1][0][0].item<float>(), 0.6f, 1e-6);
  EXPECT_NEAR(r.advantages[0][0][0].item<float>(), 1.44f, 1e-6);
  // head 1: A_1 = 2.5 + 0.9 * 2 - 0.4 = 3.9; A_0 = 0 + 0.9 * 0.4 - 0.2 + 0.45 * c_0 (0.5) * 3.9
  EXPECT_NEAR(r.advantages[1][0][1].item<float>(), 3.9f, 1e-5);
  EXPECT_NEAR(r.advantages[0][0][1].item<float>(), 0.16f + 0.45f * 0.5f * 3.9f, 1e-5);
  // R = A + V
  EXPECT_NEAR(r.returns[0][0][1].item<float>(), 0.16f + 0.45f * 0.5f * 3.9f + 0.2f, 1e-5);
}

TEST(Ppo, TheTetheredRatioIsAgainstTheBehaviourHead) {
  // one row, two actions, action 1 executed; old probabilities of action 1: head 0 0.5, head 1 0.25
  const std::vector<torch::Tensor> logits = {torch::log(torch::tensor({{0.5f, 0.5f}})),
                                             torch::log(torch::tensor({{0.4f, 0.6f}}))};
  const std::vector<torch::Tensor> values = {torch::tensor({{0.0f}}), torch::tensor({{0.0f}})};
  const torch::Tensor actions = torch::tensor({1}, torch::kInt64);
  const torch::Tensor old_lp = torch::log(torch::tensor({{0.5f, 0.25f}}));
  const torch::Tensor zeros = torch::zeros({1, 2}), adv = torch::tensor({{1.0f, 1.0f}});
  // b = 0: head 0's ratio 1 -> -1; head 1's ratio 0.6 / 0.5 (not / 0.25) = 1.2 -> -1.2; averaged
  HeadLosses l = head_losses(logits, values, actions, old_lp, zeros, adv, zeros, 0, 0.3, 0.2);
  EXPECT_NEAR(l.policy.item<float>(), -(1.0f + 1.2f) / 2, 1e-6);
  // b = 1: only head 1 counts, its ratio against its own old 0.25: 2.4, clipped at 1.3
  l = head_losses(logits, values, actions, old_lp, zeros, adv, zeros, 1, 0.3, 0.2);
  EXPECT_NEAR(l.policy.item<float>(), -1.3f, 1e-6);
  // the entropy is both heads' mean throughout
  const float h0 = std::log(2.0f), h1 = -(0.4f * std::log(0.4f) + 0.6f * std::log(0.6f));
  EXPECT_NEAR(l.entropy.item<float>(), (h0 + h1) / 2, 1e-6);
}

TEST(Ppo, CloningLossIsTheWeightedCrossEntropyOfEveryHead) {
  // two rows, two heads: head 0 gives the labels 0.5 and 0.25, head 1 0.8 and 0.5
  const std::vector<torch::Tensor> logits = {torch::log(torch::tensor({{0.5f, 0.5f}, {0.75f, 0.25f}})),
                                             torch::log(torch::tensor({{0.2f, 0.8f}, {0.5f, 0.5f}}))};
  const torch::Tensor labels = torch::tensor({1, 1}, torch::kInt64);
  // the second row an inflection weighted 3
  const torch::Tensor weights = torch::tensor({1.0f, 3.0f});
  const HeadLosses l = cloning_losses(logits, labels, weights);
  const float head0 = -(std::log(0.5f) + 3 * std::log(0.25f)) / 4, head1 = -(std::log(0.8f) + 3 * std::log(0.5f)) / 4;
  EXPECT_NEAR(l.policy.item<float>(), (head0 + head1) / 2, 1e-6);
  EXPECT_EQ(l.value.item<float>(), 0.0f);
  // its gradient raises the label's probability
  torch::Tensor x = torch::zeros({1, 3}, torch::requires_grad());
  cloning_losses({x}, torch::tensor({2}, torch::kInt64), torch::ones({1})).policy.backward();
  EXPECT_LT(x.grad()[0][2].item<float>(), 0.0f);
  EXPECT_GT(x.grad()[0][0].item<float>(), 0.0f);
}

}  // namespace
}  // namespace onav::trainer
