#include "trainer/auxiliary.h"

#include <algorithm>

#include "common/check.h"

namespace onav::trainer {

namespace nn = torch::nn;

namespace {

constexpr int64_t kActionEmbedding = 4;
constexpr int64_t kSmall = 32;  // the tasks' MLP and GRU width
constexpr int64_t kCoverageClasses = 10;

nn::Sequential mlp(int64_t in, int64_t hidden, int64_t out) {
  return nn::Sequential(nn::Linear(in, hidden), nn::ReLU(), nn::Linear(hidden, out));
}

// N(x) = x / (|x| + 1e-8) over the last axis
torch::Tensor unit(const torch::Tensor& x) { return x / (x.norm(2, -1, /*keepdim=*/true) + 1e-8); }

// the draw of a subsample: `given` when defined, else uniform < p; always within `valid`
torch::Tensor keep(const torch::Tensor& valid, torch::Tensor* given, double p, at::Generator& generator) {
  if (!given->defined()) *given = at::rand(valid.sizes(), generator, torch::kFloat32) < p;
  ONAV_CHECK(given->sizes() == valid.sizes());
  return valid & given->to(torch::kBool);
}

// -log p(target) from logits (..., C) and targets (...)
torch::Tensor cross_entropy(const torch::Tensor& logits, const torch::Tensor& targets) {
  return -torch::log_softmax(logits, -1).gather(-1, targets.unsqueeze(-1)).squeeze(-1);
}

// q_{s, j}: the GRU started at h_s and fed e(a_s) .. e(a_{s+j}); (t, n, k, D)
torch::Tensor action_queries(const AuxBatch& b, const torch::Tensor& h, nn::Embedding& embedding, nn::GRU& gru,
                             int64_t k) {
  const int64_t t = b.steps, n = b.envs;
  const torch::Tensor actions = ahead(b.actions.view({t, n}), 0, k);       // (t, n, k)
  const torch::Tensor inputs =
      embedding(actions).reshape({t * n, k, kActionEmbedding}).transpose(0, 1).contiguous();  // (k, t n, 4)
  const torch::Tensor q = std::get<0>(gru->forward(inputs, h.unsqueeze(0).contiguous()));    // (k, t n, D)
  return q.transpose(0, 1).reshape({t, n, k, -1});
}

}  // namespace

torch::Tensor window_valid(const torch::Tensor& starts, int64_t k) {
  const int64_t t = starts.size(0), n = starts.size(1);
  const torch::Tensor cs = starts.to(torch::kInt64).cumsum(0);  // starts up to and including s
  const torch::Tensor end = torch::arange(t, torch::kInt64).view({t, 1}) + torch::arange(k, torch::kInt64).view({1, k}) + 1;
  const torch::Tensor in_range = (end <= t - 1).unsqueeze(1);   // (t, 1, k)
  const torch::Tensor cs_end = cs.index_select(0, end.clamp_max(t - 1).flatten()).view({t, k, n}).permute({0, 2, 1});
  // no start in (s, s + j + 1]: the count up to the end equals the count up to s
  return in_range & (cs_end == cs.unsqueeze(-1));
}

torch::Tensor ahead(const torch::Tensor& x, int64_t offset, int64_t k) {
  const int64_t t = x.size(0);
  const torch::Tensor idx =
      (torch::arange(t, torch::kInt64).view({t, 1}) + offset + torch::arange(k, torch::kInt64).view({1, k}))
          .clamp_max(t - 1);
  std::vector<int64_t> shape = {t, k};
  for (int64_t d = 1; d < x.dim(); ++d) shape.push_back(x.size(d));
  return x.index_select(0, idx.flatten()).view(shape).transpose(1, 2);
}

torch::Tensor kept_mean(const torch::Tensor& terms, const torch::Tensor& keep) {
  const torch::Tensor kept = torch::where(keep, terms, torch::zeros_like(terms));
  return kept.sum() / keep.sum().clamp_min(1).to(terms.scalar_type());
}

// ---- CPC|A --------------------------------------------------------------------------------

CpcaImpl::CpcaImpl(int64_t hidden, int num_actions, AuxTaskConfig c) : config(c) {
  action_embedding = register_module("action_embedding", nn::Embedding(num_actions + 1, kActionEmbedding));
  query = register_module("query", nn::GRU(nn::GRUOptions(kActionEmbedding, hidden)));
  classifier = register_module("classifier", mlp(2 * hidden, kSmall, 1));
}

torch::Tensor CpcaImpl::queries(const AuxBatch& b, const torch::Tensor& h) {
  return action_queries(b, h, action_embedding, query, config.k);
}

torch::Tensor CpcaImpl::loss(const AuxBatch& b, const torch::Tensor& h, AuxDraws* draws, at::Generator generator) {
  const int64_t t = b.steps, n = b.envs, k = config.k, d = b.visual.size(1);
  const torch::Tensor valid = window_valid(b.starts.view({t, n}), k);
  const torch::Tensor q = queries(b, h);
  const torch::Tensor positives = ahead(b.visual.view({t, n, d}), 1, k);
  // one negative per target: for each j a permutation of all t * n slots
  if (!draws->negatives.defined()) {
    std::vector<torch::Tensor> perms;
    for (int64_t j = 0; j < k; ++j) perms.push_back(at::randperm(t * n, generator, torch::kInt64));
    draws->negatives = torch::stack(perms, 1);
  }
  const torch::Tensor negatives = b.visual.index_select(0, draws->negatives.flatten()).view({t, n, k, d});
  const torch::Tensor pos_logits = classifier->forward(torch::cat({positives, q}, -1)).squeeze(-1);
  const torch::Tensor neg_logits = classifier->forward(torch::cat({negatives, q}, -1)).squeeze(-1);
  // binary cross-entropy: positives labelled 1, negatives 0
  const torch::Tensor pos = torch::softplus(-pos_logits), neg = torch::softplus(neg_logits);
  return config.beta * kept_mean(pos, keep(valid, &draws->keep_a, config.p, generator)) +
         config.beta * kept_mean(neg, keep(valid, &draws->keep_b, config.p, generator));
}

// ---- PBL ----------------------------------------------------------------------------------

PblImpl::PblImpl(int64_t hidden, int num_actions, AuxTaskConfig c, double phi_norm_weight, double prediction_norm_weight)
    : config(c), phi_norm(phi_norm_weight), prediction_norm(prediction_norm_weight) {
  action_embedding = register_module("action_embedding", nn::Embedding(num_actions + 1, kActionEmbedding));
  query = register_module("query", nn::GRU(nn::GRUOptions(kActionEmbedding, hidden)));
  forward_model = register_module("forward_model", mlp(hidden, kSmall, hidden));
  reverse_model = register_module("reverse_model", mlp(hidden, kSmall, hidden));
}

torch::Tensor PblImpl::loss(const AuxBatch& b, const torch::Tensor& h, AuxDraws* draws, at::Generator generator) {
  const int64_t t = b.steps, n = b.envs, k = config.k, d = b.visual.size(1);
  const torch::Tensor valid = window_valid(b.starts.view({t, n}), k);
  const torch::Tensor fq = forward_model->forward(action_queries(b, h, action_embedding, query, k));
  const torch::Tensor target = unit(ahead(b.visual.view({t, n, d}), 1, k));  // N(phi_{s+j+1})
  const torch::Tensor forward_terms = (unit(fq) - target.detach()).square().mean(-1);
  const torch::Tensor reverse_terms =
      (reverse_model->forward(target) - ahead(h.view({t, n, d}), 1, k).detach()).square().mean(-1);
  // the norm terms: unmasked, not subsampled, not times beta
  const torch::Tensor phi_term = (b.visual.norm(2, -1).mean() - 1).square();
  const torch::Tensor fq_term = (fq.norm(2, -1).mean() - 1).square();
  return config.beta * kept_mean(forward_terms, keep(valid, &draws->keep_a, config.p, generator)) +
         config.beta * kept_mean(reverse_terms, keep(valid, &draws->keep_b, config.p, generator)) +
         phi_norm * phi_term + prediction_norm * fq_term;
}

// ---- GID ----------------------------------------------------------------------------------

GidImpl::GidImpl(int64_t hidden, int num_actions, AuxTaskConfig c) : config(c) {
  action_embedding = register_module("action_embedding", nn::Embedding(num_actions + 1, kActionEmbedding));
  init = register_module("init", nn::Linear(3 * hidden, kSmall));
  gru = register_module("gru", nn::GRU(nn::GRUOptions(kActionEmbedding, kSmall)));
  classifier = register_module("classifier", nn::Linear(kSmall, num_actions));
}

torch::Tensor GidImpl::loss(const AuxBatch& b, const torch::Tensor& h, AuxDraws* draws, at::Generator generator) {
  const int64_t t = b.steps, n = b.envs, k = config.k, d = b.visual.size(1);
  const torch::Tensor full = window_valid(b.starts.view({t, n}), k).select(-1, k - 1);  // (t, n)
  const torch::Tensor phi = b.visual.view({t, n, d});
  const torch::Tensor phi_k = ahead(phi, k, 1).squeeze(2);
  const torch::Tensor actions = b.actions.view({t, n});
  // g_0 from [h_s, phi_s, phi_{s+k}], then g_i = GRU(e(a_{s+i-1}), g_{i-1})
  const torch::Tensor g0 = init(torch::cat({h.view({t, n, d}), phi, phi_k}, -1)).reshape({1, t * n, kSmall});
  torch::Tensor g = g0;
  if (k > 1) {
    const torch::Tensor inputs =
        action_embedding(ahead(actions, 0, k - 1)).reshape({t * n, k - 1, kActionEmbedding}).transpose(0, 1).contiguous();
    g = torch::cat({g0, std::get<0>(gru->forward(inputs, g0.contiguous()))}, 0);  // (k, t n, 32)
  }
  const torch::Tensor logits = classifier(g.transpose(0, 1).reshape({t, n, k, kSmall}));
  const torch::Tensor terms = cross_entropy(logits, ahead(actions, 0, k));  // (t, n, k)
  const torch::Tensor valid = full.unsqueeze(-1).expand({t, n, k});
  return config.beta * kept_mean(terms, keep(valid, &draws->keep_a, config.p, generator));
}

// ---- ADP ----------------------------------------------------------------------------------

AdpImpl::AdpImpl(int64_t hidden, int actions, AuxTaskConfig c) : config(c), num_actions(actions) {
  mlp = register_module("mlp", trainer::mlp(2 * hidden, kSmall, actions));
}

torch::Tensor AdpImpl::loss(const AuxBatch& b, const torch::Tensor& h, AuxDraws* draws, at::Generator generator) {
  const int64_t t = b.steps, n = b.envs, k = config.k, d = b.visual.size(1);
  const torch::Tensor valid = window_valid(b.starts.view({t, n}), k).select(-1, k - 1);  // (t, n)
  const torch::Tensor phi_k = ahead(b.visual.view({t, n, d}), k, 1).squeeze(2);
  const torch::Tensor log_p = torch::log_softmax(mlp->forward(torch::cat({h.view({t, n, d}), phi_k}, -1)), -1);
  // y: the histogram of a_s .. a_{s+k-1} over k; KL(y || p_hat), 0 log 0 = 0
  const torch::Tensor y =
      torch::one_hot(ahead(b.actions.view({t, n}), 0, k), num_actions).to(torch::kFloat32).sum(2) / static_cast<double>(k);
  const torch::Tensor kl = (torch::xlogy(y, y) - y * log_p).sum(-1);
  return config.beta * kept_mean(kl, keep(valid, &draws->keep_a, config.p, generator));
}

// ---- CP -----------------------------------------------------------------------------------

CoveragePredictionImpl::CoveragePredictionImpl(int64_t hidden, int num_actions, AuxTaskConfig c) : config(c) {
  action_embedding = register_module("action_embedding", nn::Embedding(num_actions + 1, kActionEmbedding));
  init = register_module("init", nn::Linear(hidden + 1, kSmall));
  gru = register_module("gru", nn::GRU(nn::GRUOptions(kActionEmbedding, kSmall)));
  classifier = register_module("classifier", nn::Linear(kSmall, kCoverageClasses));
}

torch::Tensor CoveragePredictionImpl::loss(const AuxBatch& b, const torch::Tensor& h, AuxDraws* draws,
                                           at::Generator generator) {
  const int64_t t = b.steps, n = b.envs, k = config.k, d = h.size(1);
  const torch::Tensor valid = window_valid(b.starts.view({t, n}), k);
  // g_0 from [h_s, v_s / 500], fed e(a_s) .. e(a_{s+j})
  const torch::Tensor g0 =
      init(torch::cat({h.view({t, n, d}), b.visits.view({t, n, 1}).to(torch::kFloat32) / 500.0}, -1))
          .reshape({1, t * n, kSmall});
  const torch::Tensor inputs = action_embedding(ahead(b.actions.view({t, n}), 0, k))
                                   .reshape({t * n, k, kActionEmbedding})
                                   .transpose(0, 1)
                                   .contiguous();
  const torch::Tensor g = std::get<0>(gru->forward(inputs, g0.contiguous())).transpose(0, 1).reshape({t, n, k, kSmall});
  // the target: the new cells over the window, clamped to 0..9
  const torch::Tensor c = b.coverage.view({t, n}).to(torch::kFloat32);
  const torch::Tensor target = (ahead(c, 1, k) - c.unsqueeze(-1)).clamp(0, kCoverageClasses - 1).to(torch::kInt64);
  const torch::Tensor terms = cross_entropy(classifier(g), target);
  return config.beta * kept_mean(terms, keep(valid, &draws->keep_a, config.p, generator));
}

// ---- the set --------------------------------------------------------------------------------

AuxiliaryTasksImpl::AuxiliaryTasksImpl(const policy::PolicyOptions& policy, const AuxConfig& config) : config_(config) {
  if (!policy.auxiliary_beliefs) return;
  const int64_t hidden = policy.belief_size;
  const int a = policy.num_actions;
  for (size_t i = 0; i < policy.beliefs.size(); ++i) {
    const std::string& name = policy.beliefs[i];
    if (!config.enabled(name)) continue;  // a dummy task: its belief stays, no loss
    std::shared_ptr<AuxTaskImpl> task;
    if (name == "cpca_short" || name == "cpca_long") task = register_module(name, Cpca(hidden, a, config.task(name)));
    else if (name == "pbl")
      task = register_module(name, Pbl(hidden, a, config.pbl, config.pbl_phi_norm, config.pbl_prediction_norm));
    else if (name == "gid") task = register_module(name, Gid(hidden, a, config.gid));
    else if (name == "adp") task = register_module(name, Adp(hidden, a, config.adp));
    else if (name == "coverage") task = register_module(name, CoveragePrediction(hidden, a, config.coverage));
    ONAV_CHECK(task);
    names_.push_back(name);
    belief_index_.push_back(static_cast<int64_t>(i));
    tasks_.push_back(task);
  }
}

AuxTaskImpl& AuxiliaryTasksImpl::task(const std::string& name) {
  const auto it = std::find(names_.begin(), names_.end(), name);
  ONAV_CHECK(it != names_.end());
  return *tasks_[static_cast<size_t>(it - names_.begin())];
}

std::map<std::string, torch::Tensor> AuxiliaryTasksImpl::losses(const AuxBatch& batch, at::Generator generator) {
  std::map<std::string, torch::Tensor> out;
  for (size_t i = 0; i < tasks_.size(); ++i) {
    // each task reads its belief through a fresh dropout mask of its own
    const torch::Tensor h = torch::dropout(batch.beliefs.select(1, belief_index_[i]), config_.dropout, is_training());
    AuxDraws draws;
    out[names_[i]] = tasks_[i]->loss(batch, h, &draws, generator);
  }
  return out;
}

}  // namespace onav::trainer
