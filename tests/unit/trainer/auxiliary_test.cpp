// trainer/auxiliary.cpp: each auxiliary loss on a small constructed batch against the same
// loss computed term by term in plain loops (windows, targets, subsamples), with an episode
// that starts 2 steps into the rollout and empty subsamples; and where CPC|A's gradient goes.
#include "trainer/auxiliary.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "agent/policy/policy_net.h"

namespace onav::trainer {
namespace {

constexpr int64_t kT = 5, kN = 2, kD = 3, kA = 4;

// t = 5 steps of 2 environments; environment 1's second episode starts at step 2
AuxBatch batch() {
  torch::manual_seed(3);
  AuxBatch b;
  b.steps = kT;
  b.envs = kN;
  b.visual = torch::randn({kT * kN, kD});
  b.beliefs = torch::randn({kT * kN, 1, kD});
  b.actions = torch::tensor({0, 1, 2, 3, 1, 1, 3, 0, 2, 2}, torch::kInt64);
  b.starts = torch::zeros({kT * kN}, torch::kBool);
  b.starts[0] = true, b.starts[1] = true, b.starts[2 * kN + 1] = true;
  b.visits = torch::tensor({1, 1, 2, 1, 3, 1, 1, 2, 2, 3}, torch::kFloat32);
  b.coverage = torch::tensor({1, 1, 2, 2, 2, 1, 3, 2, 5, 3}, torch::kFloat32);
  return b;
}

// the method's rule, written out: window (s, j) of environment e is valid iff s + j + 1 <= t - 1
// and no episode starts in (s, s + j + 1]
bool valid(const AuxBatch& b, int64_t s, int64_t e, int64_t j) {
  if (s + j + 1 > b.steps - 1) return false;
  for (int64_t u = s + 1; u <= s + j + 1; ++u)
    if (b.starts[u * b.envs + e].item<bool>()) return false;
  return true;
}

torch::Tensor row(const torch::Tensor& x, int64_t s, int64_t e) { return x[s * kN + e]; }
int64_t action(const AuxBatch& b, int64_t s, int64_t e) { return b.actions[s * kN + e].item<int64_t>(); }

// a GRU run on one sequence of embedded actions from h: the output after each input
std::vector<torch::Tensor> run_gru(torch::nn::GRU& gru, torch::nn::Embedding& emb, torch::Tensor h,
                                   const std::vector<int64_t>& actions) {
  std::vector<torch::Tensor> out;
  for (const int64_t a : actions) {
    const torch::Tensor x = emb(torch::tensor({a}, torch::kInt64)).view({1, 1, -1});
    h = std::get<1>(gru->forward(x, h.view({1, 1, -1})));
    out.push_back(h.view({-1}));
  }
  return out;
}

float softplus(float x) { return std::log1p(std::exp(x)); }

TEST(Auxiliary, WindowsStopAtEpisodeStartsAndTheRolloutsEnd) {
  const AuxBatch b = batch();
  const torch::Tensor v = window_valid(b.starts.view({kT, kN}), 2);
  int count = 0;
  for (int64_t s = 0; s < kT; ++s)
    for (int64_t e = 0; e < kN; ++e)
      for (int64_t j = 0; j < 2; ++j) {
        EXPECT_EQ(v[s][e][j].item<bool>(), valid(b, s, e, j)) << s << " " << e << " " << j;
        count += valid(b, s, e, j);
      }
  // environment 0: 7 windows; environment 1 loses (0, 1), (1, 0), (1, 1) to the start at step 2
  EXPECT_EQ(count, 7 + 4);
  EXPECT_FALSE(v[1][1][0].item<bool>());
  EXPECT_TRUE(v[2][1][1].item<bool>());
}

TEST(Auxiliary, CpcaByHand) {
  torch::manual_seed(1);
  Cpca task(kD, kA, AuxTaskConfig{2, 0.5, 1.0});
  const AuxBatch b = batch();
  const torch::Tensor h = b.beliefs.select(1, 0);
  AuxDraws draws;
  draws.keep_a = torch::ones({kT, kN, 2}, torch::kBool);
  draws.keep_b = torch::ones({kT, kN, 2}, torch::kBool);
  draws.negatives = torch::tensor({9, 8, 7, 6, 5, 4, 3, 2, 1, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9}, torch::kInt64).view({10, 2});
  torch::NoGradGuard no_grad;
  const float got = task->loss(b, h, &draws, at::detail::createCPUGenerator(0)).item<float>();

  double pos = 0, neg = 0;
  int terms = 0;
  for (int64_t s = 0; s < kT; ++s)
    for (int64_t e = 0; e < kN; ++e) {
      std::vector<int64_t> acts;
      for (int64_t j = 0; j < 2; ++j) acts.push_back(action(b, std::min(s + j, kT - 1), e));
      const std::vector<torch::Tensor> q = run_gru(task->query, task->action_embedding, row(h, s, e), acts);
      for (int64_t j = 0; j < 2; ++j) {
        if (!valid(b, s, e, j)) continue;
        const torch::Tensor x = row(b.visual, s + j + 1, e);
        const torch::Tensor y = b.visual[draws.negatives[s * kN + e][j].item<int64_t>()];
        pos += softplus(-task->classifier->forward(torch::cat({x, q[static_cast<size_t>(j)]})).item<float>());
        neg += softplus(task->classifier->forward(torch::cat({y, q[static_cast<size_t>(j)]})).item<float>());
        ++terms;
      }
    }
  EXPECT_EQ(terms, 11);
  EXPECT_NEAR(got, 0.5 * pos / terms + 0.5 * neg / terms, 1e-5);

  // an empty subsample contributes 0 (the release: NaN)
  draws.keep_a = torch::zeros({kT, kN, 2}, torch::kBool);
  const float half = task->loss(b, h, &draws, at::detail::createCPUGenerator(0)).item<float>();
  EXPECT_NEAR(half, 0.5 * neg / terms, 1e-5);
  draws.keep_b = torch::zeros({kT, kN, 2}, torch::kBool);
  EXPECT_EQ(task->loss(b, h, &draws, at::detail::createCPUGenerator(0)).item<float>(), 0.0f);
}

TEST(Auxiliary, PblByHand) {
  torch::manual_seed(2);
  Pbl task(kD, kA, AuxTaskConfig{2, 0.15, 1.0}, 0.002, 0.02);
  const AuxBatch b = batch();
  const torch::Tensor h = b.beliefs.select(1, 0);
  AuxDraws draws;
  draws.keep_a = torch::ones({kT, kN, 2}, torch::kBool);
  draws.keep_b = torch::ones({kT, kN, 2}, torch::kBool);
  draws.keep_b[0][0][0] = false;  // one reverse term left out of the subsample
  torch::NoGradGuard no_grad;
  const float got = task->loss(b, h, &draws, at::detail::createCPUGenerator(0)).item<float>();

  auto unit = [](const torch::Tensor& x) { return x / (x.norm() + 1e-8); };
  double fwd = 0, rev = 0, fq_norm = 0;
  int nf = 0, nr = 0, all = 0;
  for (int64_t s = 0; s < kT; ++s)
    for (int64_t e = 0; e < kN; ++e) {
      std::vector<int64_t> acts;
      for (int64_t j = 0; j < 2; ++j) acts.push_back(action(b, std::min(s + j, kT - 1), e));
      const std::vector<torch::Tensor> q = run_gru(task->query, task->action_embedding, row(h, s, e), acts);
      for (int64_t j = 0; j < 2; ++j) {
        const torch::Tensor fq = task->forward_model->forward(q[static_cast<size_t>(j)]);
        fq_norm += fq.norm().item<float>();
        ++all;
        if (!valid(b, s, e, j)) continue;
        // the targets are step s + j + 1's (the release's off-by-one used s + j)
        const torch::Tensor target = unit(row(b.visual, s + j + 1, e));
        fwd += (unit(fq) - target).square().mean().item<float>();
        ++nf;
        if (s == 0 && e == 0 && j == 0) continue;
        rev += (task->reverse_model->forward(target) - row(h, s + j + 1, e)).square().mean().item<float>();
        ++nr;
      }
    }
  const double phi_norm = b.visual.norm(2, -1).mean().item<float>();
  const double expected = 0.15 * fwd / nf + 0.15 * rev / nr + 0.002 * (phi_norm - 1) * (phi_norm - 1) +
                          0.02 * (fq_norm / all - 1) * (fq_norm / all - 1);
  EXPECT_EQ(nf, 11);
  EXPECT_NEAR(got, expected, 1e-5);
}

TEST(Auxiliary, GidByHand) {
  torch::manual_seed(4);
  Gid task(kD, kA, AuxTaskConfig{2, 0.1, 1.0});
  const AuxBatch b = batch();
  const torch::Tensor h = b.beliefs.select(1, 0);
  AuxDraws draws;
  draws.keep_a = torch::ones({kT, kN, 2}, torch::kBool);
  torch::NoGradGuard no_grad;
  const float got = task->loss(b, h, &draws, at::detail::createCPUGenerator(0)).item<float>();

  double sum = 0;
  int terms = 0;
  for (int64_t s = 0; s < kT; ++s)
    for (int64_t e = 0; e < kN; ++e) {
      if (!valid(b, s, e, 1)) continue;  // the full window: no start in (s, s + 2]
      torch::Tensor g = task->init(torch::cat({row(h, s, e), row(b.visual, s, e), row(b.visual, s + 2, e)}));
      for (int64_t i = 0; i < 2; ++i) {
        if (i > 0) g = run_gru(task->gru, task->action_embedding, g, {action(b, s + i - 1, e)})[0];
        const torch::Tensor lp = torch::log_softmax(task->classifier(g), -1);
        sum += -lp[action(b, s + i, e)].item<float>();
        ++terms;
      }
    }
  // environment 0: s = 0, 1, 2; environment 1: s = 2 only (s = 0, 1 cross the start at 2)
  EXPECT_EQ(terms, 4 * 2);
  EXPECT_NEAR(got, 0.1 * sum / terms, 1e-5);
}

TEST(Auxiliary, AdpByHand) {
  torch::manual_seed(5);
  Adp task(kD, kA, AuxTaskConfig{2, 0.25, 1.0});
  const AuxBatch b = batch();
  const torch::Tensor h = b.beliefs.select(1, 0);
  AuxDraws draws;
  draws.keep_a = torch::ones({kT, kN}, torch::kBool);
  torch::NoGradGuard no_grad;
  const float got = task->loss(b, h, &draws, at::detail::createCPUGenerator(0)).item<float>();

  double sum = 0;
  int terms = 0;
  for (int64_t s = 0; s < kT; ++s)
    for (int64_t e = 0; e < kN; ++e) {
      if (!valid(b, s, e, 1)) continue;
      const torch::Tensor lp = torch::log_softmax(task->mlp->forward(torch::cat({row(h, s, e), row(b.visual, s + 2, e)})), -1);
      std::vector<double> y(kA, 0.0);
      for (int64_t i = 0; i < 2; ++i) y[static_cast<size_t>(action(b, s + i, e))] += 0.5;
      for (int64_t a = 0; a < kA; ++a)
        if (y[static_cast<size_t>(a)] > 0) sum += y[static_cast<size_t>(a)] * (std::log(y[static_cast<size_t>(a)]) - lp[a].item<float>());
      ++terms;
    }
  EXPECT_EQ(terms, 4);
  EXPECT_NEAR(got, 0.25 * sum / terms, 1e-5);
  draws.keep_a = torch::zeros({kT, kN}, torch::kBool);
  EXPECT_EQ(task->loss(b, h, &draws, at::detail::createCPUGenerator(0)).item<float>(), 0.0f);
}

TEST(Auxiliary, CoveragePredictionByHand) {
  torch::manual_seed(6);
  CoveragePrediction task(kD, kA, AuxTaskConfig{2, 0.025, 1.0});
  const AuxBatch b = batch();
  const torch::Tensor h = b.beliefs.select(1, 0);
  AuxDraws draws;
  draws.keep_a = torch::ones({kT, kN, 2}, torch::kBool);
  torch::NoGradGuard no_grad;
  const float got = task->loss(b, h, &draws, at::detail::createCPUGenerator(0)).item<float>();

  double sum = 0;
  int terms = 0;
  for (int64_t s = 0; s < kT; ++s)
    for (int64_t e = 0; e < kN; ++e) {
      const float v = row(b.visits, s, e).item<float>();
      const torch::Tensor g0 = task->init(torch::cat({row(h, s, e), torch::tensor({v / 500.0f})}));
      std::vector<int64_t> acts;
      for (int64_t j = 0; j < 2; ++j) acts.push_back(action(b, std::min(s + j, kT - 1), e));
      const std::vector<torch::Tensor> g = run_gru(task->gru, task->action_embedding, g0, acts);
      for (int64_t j = 0; j < 2; ++j) {
        if (!valid(b, s, e, j)) continue;
        // the new cells from s to s + j + 1, clamped to 0..9 (the release lagged by two steps)
        const int64_t target = std::clamp<int64_t>(
            static_cast<int64_t>(row(b.coverage, s + j + 1, e).item<float>() - row(b.coverage, s, e).item<float>()), 0, 9);
        sum += -torch::log_softmax(task->classifier(g[static_cast<size_t>(j)]), -1)[target].item<float>();
        ++terms;
      }
    }
  EXPECT_EQ(terms, 11);
  EXPECT_NEAR(got, 0.025 * sum / terms, 1e-5);
}

TEST(Auxiliary, CpcasGradientReachesItsBeliefTheCnnAndItsModulesOnly) {
  torch::set_num_threads(1);
  policy::PolicyOptions p;
  p.height = 64;
  p.width = 64;
  policy::PolicyNet net = policy::make_policy_net(p, 1);
  AuxConfig config;
  config.tasks = {"cpca_short"};
  config.cpca_short.p = 1.0;
  AuxiliaryTasks aux(p, config);
  net->train();
  aux->train();

  const int64_t t = 4, n = 2;
  policy::PolicyInput in;
  in.rgb = torch::randint(0, 256, {t * n, 64, 64, 3}, torch::kUInt8);
  in.depth = torch::rand({t * n, 64, 64, 1});
  in.semantic = torch::randint(0, 42, {t * n, 64, 64}, torch::kUInt8);
  in.goal = torch::randint(0, 21, {t * n}, torch::kInt64);
  in.gps = torch::randn({t * n, 3});
  in.compass = torch::randn({t * n, 1});
  in.sge = torch::rand({t * n, 1});
  const torch::Tensor masks = torch::ones({t * n, 1});
  const policy::PolicyOutput out = net->forward_sequence(in, net->initial_hidden(n), masks, t);
  AuxBatch b;
  b.steps = t;
  b.envs = n;
  b.visual = out.visual;
  b.beliefs = out.hidden;
  b.actions = torch::randint(0, 6, {t * n}, torch::kInt64);
  b.starts = torch::zeros({t * n}, torch::kBool);
  b.visits = torch::ones({t * n});
  b.coverage = torch::ones({t * n});
  const auto losses = aux->losses(b, at::detail::createCPUGenerator(0));
  ASSERT_EQ(losses.size(), 1u);
  losses.at("cpca_short").backward();

  auto reached = [](const torch::nn::Module& m, const std::string& prefix) {
    bool any = false;
    for (const auto& q : m.named_parameters())
      if (q.key().rfind(prefix, 0) == 0 && q.value().grad().defined() && q.value().grad().abs().sum().item<float>() > 0)
        any = true;
    return any;
  };
  EXPECT_TRUE(reached(*net, "belief_cpca_short."));
  EXPECT_TRUE(reached(*net, "visual.backbone."));
  EXPECT_TRUE(reached(*net, "visual.fc."));
  EXPECT_TRUE(reached(*net, "semantic_embedding."));
  EXPECT_TRUE(reached(*aux, "cpca_short.query."));
  EXPECT_TRUE(reached(*aux, "cpca_short.classifier."));
  for (const std::string other : {"belief_cpca_long.", "belief_pbl.", "belief_gid.", "belief_adp.", "belief_coverage.",
                                  "query.", "head_act."})
    EXPECT_FALSE(reached(*net, other)) << other;
}

}  // namespace
}  // namespace onav::trainer
