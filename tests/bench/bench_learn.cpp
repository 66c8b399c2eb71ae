// onav-bench learn: one PPO update of the default configuration on a synthetic rollout, as
// trainer/trainer.cpp runs it (4 environments x 128 steps, 240x320, 6 actions, tethered, the
// six auxiliary losses; 4 epochs x 2 minibatches of 2 whole trajectories each), with the time
// split into the replay forward, the losses (PPO heads + auxiliary), backward and the optimiser
// (zero_grad, clip, Adam), frames/s, and its arithmetic rate against a libtorch matmul at the
// same thread count in the same run. The process is set up as onav-train's is
// (configure_cpu_threads, 2 threads); run it with OMP_WAIT_POLICY=passive in the environment.
//
// The rollout is random (the cost does not depend on the values), episodes start inside it so
// the GRUs run over several spans and the auxiliary windows are cut. The first minibatch of a
// fixed seed is printed as check_* lines (losses, gradient norm): they must not move when the
// update is only made faster. ONAV_BENCH_LEARN_PROFILE=1 prints libtorch's per-operator self
// times of one minibatch on stderr.
#include <torch/csrc/autograd/profiler_legacy.h>
#include <sys/resource.h>
#include <torch/torch.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "agent/policy/policy_net.h"
#include "agent/policy/threads.h"
#include "tests/bench/bench.h"
#include "trainer/auxiliary.h"
#include "trainer/config.h"
#include "trainer/ppo.h"

namespace onav::bench {

namespace {

using policy::PolicyInput;
using policy::PolicyOutput;

// multiply-accumulates of one frame's forward (convolutions, linears, GRUs of the network and
// the auxiliary tasks' query GRUs, MLPs and classifiers; norms, pooling and activations left out)
double frame_macs(const policy::PolicyOptions& o, const trainer::AuxConfig& aux) {
  // the network's own (bench.h, shared with the policy suite)
  double macs = policy_macs(o);
  const double hs = o.hidden_size();
  // the auxiliary tasks, per row: query GRUs of 196 over k actions, their heads
  const double gru196 = 3 * hs * (4 + hs), gru32 = 3 * 32 * (4 + 32);
  macs += aux.cpca_short.k * (gru196 + 2 * (2 * hs * 32 + 32));
  macs += aux.cpca_long.k * (gru196 + 2 * (2 * hs * 32 + 32));
  macs += aux.pbl.k * (gru196 + 2 * (hs * 32 + 32 * hs));
  macs += 3 * hs * 32 + aux.gid.k * (gru32 + 32 * o.num_actions);
  macs += 2 * hs * 32 + 32 * o.num_actions;
  macs += (hs + 1) * 32 + aux.coverage.k * (gru32 + 32 * 10);
  return macs;
}

// a rollout as trainer.cpp's: slots 0..T-1 of N environments, with the returns of each head
struct SyntheticRollout {
  int64_t steps, envs, heads;
  torch::Tensor rgb, depth, semantic, goal, gps, compass, sge, masks, visits, coverage, actions;
  torch::Tensor log_probs, values, advantages, returns, hidden0;

  SyntheticRollout(const policy::PolicyOptions& p, int64_t t, int64_t n, int64_t h, uint64_t seed)
      : steps(t), envs(n), heads(h) {
    at::Generator g = at::detail::createCPUGenerator(seed);
    rgb = torch::randint(0, 256, {t, n, p.height, p.width, 3}, g, torch::kUInt8);
    depth = torch::rand({t, n, p.height, p.width, 1}, g);
    // semantics in blocks of 8x8 pixels, as rooms and objects are, not pixel noise
    semantic = torch::randint(0, 42, {t, n, p.height / 8 + 1, p.width / 8 + 1}, g, torch::kUInt8)
                   .repeat_interleave(8, 2)
                   .repeat_interleave(8, 3)
                   .slice(2, 0, p.height)
                   .slice(3, 0, p.width)
                   .contiguous();
    goal = torch::randint(0, 21, {t, n}, g, torch::kInt64);
    gps = torch::randn({t, n, 3}, g);
    compass = torch::rand({t, n, 1}, g) * 6.28 - 3.14;
    sge = torch::rand({t, n, 1}, g) * 0.1;
    // every environment starts an episode at slot 0 and again somewhere inside the rollout
    masks = torch::ones({t, n});
    masks[0].zero_();
    for (int64_t e = 0; e < n; ++e) masks[(37 + 23 * e) % t][e] = 0;
    visits = torch::randint(1, 20, {t, n}, g).to(torch::kFloat32);
    coverage = torch::randint(1, 5, {t, n}, g).to(torch::kFloat32).cumsum(0);
    actions = torch::randint(0, p.num_actions, {t, n}, g, torch::kInt64);
    log_probs = torch::log_softmax(torch::randn({t, n, h, p.num_actions}, g), -1)
                    .gather(-1, actions.view({t, n, 1, 1}).expand({t, n, h, 1}))
                    .squeeze(-1);
    values = torch::randn({t + 1, n, h}, g) * 0.1;
    const torch::Tensor rewards = torch::randn({t, n, h}, g) * 0.01;
    torch::Tensor m1 = torch::ones({t + 1, n});
    m1.slice(0, 0, t).copy_(masks);
    const trainer::Returns r = trainer::head_returns(rewards, values, m1, log_probs, 0, 0.99, 0.95);
    advantages = r.advantages;
    returns = r.returns;
    hidden0 = torch::randn({n, p.num_beliefs(), p.hidden_size()}, g) * 0.1;
  }

  // slots 0..T-1 of environments idx, rows time-major (trainer.cpp's Rollout::rows)
  torch::Tensor rows(const torch::Tensor& x, const torch::Tensor& idx) const {
    const torch::Tensor y = x.slice(0, 0, steps).index_select(1, idx);
    std::vector<int64_t> shape = {steps * idx.size(0)};
    for (int64_t d = 2; d < y.dim(); ++d) shape.push_back(y.size(d));
    return y.reshape(shape);
  }
  PolicyInput input(const torch::Tensor& idx) const {
    PolicyInput in;
    in.rgb = rows(rgb, idx);
    in.depth = rows(depth, idx);
    in.semantic = rows(semantic, idx);
    in.goal = rows(goal, idx);
    in.gps = rows(gps, idx);
    in.compass = rows(compass, idx);
    in.sge = rows(sge, idx);
    return in;
  }
};

struct Parts {
  double gather = 0, forward = 0, losses = 0, backward = 0, optimiser = 0;
  double total() const { return gather + forward + losses + backward + optimiser; }
};

// The PPO update, as trainer.cpp's: epochs x minibatches of whole trajectories
class Learner {
 public:
  Learner(const policy::PolicyOptions& p, const trainer::TrainConfig& c, uint64_t seed)
      : config_(c), policy_(p) {
    net_ = policy::make_policy_net(p, seed);
    aux_ = trainer::AuxiliaryTasks(p, c.aux);
    generator_ = at::detail::createCPUGenerator(seed ^ 0x7261696eull);
    params_ = net_->parameters();
    for (const torch::Tensor& q : aux_->parameters()) params_.push_back(q);
    optimizer_ = std::make_unique<torch::optim::Adam>(
        params_, torch::optim::AdamOptions(c.ppo.lr).eps(c.ppo.adam_eps).weight_decay(0));
    net_->train();
    aux_->train();
  }

  // one minibatch step; returns the losses and the gradient norm when `check`
  std::map<std::string, double> step(const SyntheticRollout& ro, const torch::Tensor& idx, Parts* parts, bool check) {
    const int64_t t = ro.steps, per = idx.size(0);
    Clock::time_point t0 = Clock::now();
    const torch::Tensor masks = ro.rows(ro.masks, idx).view({t * per, 1});
    const PolicyInput in = ro.input(idx);
    const torch::Tensor hidden0 = ro.hidden0.index_select(0, idx);
    const torch::Tensor actions = ro.rows(ro.actions, idx);
    parts->gather += seconds_since(t0);

    t0 = Clock::now();
    const PolicyOutput out = net_->forward_sequence(in, hidden0, masks, t);
    parts->forward += seconds_since(t0);

    t0 = Clock::now();
    const int b = 0;
    const trainer::HeadLosses heads = trainer::head_losses(
        out.logits, out.values, actions, ro.rows(ro.log_probs, idx), ro.rows(ro.values.slice(0, 0, t), idx),
        ro.rows(ro.advantages, idx), ro.rows(ro.returns, idx), b, config_.ppo.clip, config_.ppo.value_clip);
    const torch::Tensor attention_entropy = out.attention_entropy.mean();
    trainer::AuxBatch ab;
    ab.steps = t;
    ab.envs = per;
    ab.visual = out.visual;
    ab.beliefs = out.hidden;
    ab.actions = actions;
    ab.starts = masks.view({-1}) == 0;
    ab.visits = ro.rows(ro.visits, idx);
    ab.coverage = ro.rows(ro.coverage, idx);
    const std::map<std::string, torch::Tensor> aux = aux_->losses(ab, generator_);
    torch::Tensor aux_total = torch::zeros({});
    for (const auto& [name, l] : aux) aux_total = aux_total + l;
    const torch::Tensor total = config_.ppo.value_coef * heads.value + heads.policy + aux_total -
                                config_.ppo.entropy(policy_.num_actions) * heads.entropy -
                                config_.ppo.attention_entropy_coef * attention_entropy;
    parts->losses += seconds_since(t0);

    t0 = Clock::now();
    optimizer_->zero_grad();
    total.backward();
    parts->backward += seconds_since(t0);

    t0 = Clock::now();
    const double grad_norm = torch::nn::utils::clip_grad_norm_(params_, config_.ppo.max_grad_norm);
    optimizer_->step();
    parts->optimiser += seconds_since(t0);

    std::map<std::string, double> r;
    if (check) {
      r["loss_total"] = total.item<double>();
      r["loss_value"] = heads.value.item<double>();
      r["loss_policy"] = heads.policy.item<double>();
      r["entropy"] = heads.entropy.item<double>();
      r["attention_entropy"] = attention_entropy.item<double>();
      for (const auto& [name, l] : aux) r["loss_aux_" + name] = l.item<double>();
      r["grad_norm"] = grad_norm;
    }
    return r;
  }

  void update(const SyntheticRollout& ro, Parts* parts) {
    const int64_t n = ro.envs, per = n / config_.ppo.minibatches;
    for (int e = 0; e < config_.ppo.epochs; ++e) {
      const torch::Tensor perm = at::randperm(n, generator_, torch::kInt64);
      for (int mb = 0; mb < config_.ppo.minibatches; ++mb) step(ro, perm.slice(0, mb * per, (mb + 1) * per), parts, false);
    }
  }

 private:
  trainer::TrainConfig config_;
  policy::PolicyOptions policy_;
  policy::PolicyNet net_{nullptr};
  trainer::AuxiliaryTasks aux_{nullptr};
  at::Generator generator_;
  std::vector<torch::Tensor> params_;
  std::unique_ptr<torch::optim::Adam> optimizer_;
};

double process_cpu_seconds() {
  rusage r{};
  getrusage(RUSAGE_SELF, &r);
  return static_cast<double>(r.ru_utime.tv_sec + r.ru_stime.tv_sec) + 1e-6 * static_cast<double>(r.ru_utime.tv_usec + r.ru_stime.tv_usec);
}

// libtorch's operators' self times (CPU, this thread and autograd's) over `body`, on stderr
void profile(const std::function<void()>& body) {
  namespace prof = torch::autograd::profiler;
  prof::enableProfilerLegacy(torch::profiler::impl::ProfilerConfig(torch::profiler::impl::ProfilerState::CPU));
  body();
  const prof::thread_event_lists lists = prof::disableProfilerLegacy();
  std::map<std::string, std::pair<double, int64_t>> self;  // us, calls
  double sum = 0;
  for (const auto& list : lists) {
    struct Open {
      const prof::LegacyEvent* push;
      double children;
    };
    std::vector<Open> stack;
    for (const prof::LegacyEvent& ev : list) {
      if (ev.kind() == prof::EventKind::PushRange) {
        stack.push_back({&ev, 0.0});
      } else if (ev.kind() == prof::EventKind::PopRange && !stack.empty()) {
        const Open o = stack.back();
        stack.pop_back();
        const double us = o.push->cpuElapsedUs(ev);
        auto& s = self[o.push->name()];
        s.first += us - o.children;
        s.second += 1;
        if (!stack.empty()) stack.back().children += us;
        else sum += us;
      }
    }
  }
  std::vector<std::pair<std::string, std::pair<double, int64_t>>> sorted(self.begin(), self.end());
  std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.second.first > b.second.first; });
  std::fprintf(stderr, "onav-bench learn: operator self times of one minibatch (%.2f s recorded)\n", sum / 1e6);
  for (size_t i = 0; i < std::min<size_t>(sorted.size(), 40); ++i)
    std::fprintf(stderr, "  %8.3f s %5.1f %%  %6lld calls  %s\n", sorted[i].second.first / 1e6,
                 100.0 * sorted[i].second.first / std::max(sum, 1.0), static_cast<long long>(sorted[i].second.second),
                 sorted[i].first.c_str());
}

}  // namespace

int run_learn(const Options& options) {
  if (!options.curriculum.empty()) return run_curriculum(options);  // bench_curriculum.cpp
  constexpr int kThreads = 2;  // onav-train's default on this machine
  policy::configure_cpu_threads(kThreads);
  if (!policy::openmp_waits_passively())
    std::fprintf(stderr, "onav-bench learn: OMP_WAIT_POLICY=passive is not set; figures include spinning\n");
  const std::string setup = std::to_string(kThreads) + " threads" +
                            (policy::openmp_waits_passively() ? ", passive OpenMP waiting" : ", OpenMP spinning");

  trainer::TrainConfig config;  // the defaults: 4 x 128, 4 epochs x 2 minibatches, all six tasks
  policy::PolicyOptions po;
  po.tethered = true;
  config.policy = po;
  const int64_t t = config.ppo.rollout, n = config.ppo.envs, heads = 2;
  const double frames = static_cast<double>(t * n);

  // the machine's GEMM rate at the same thread count
  torch::NoGradGuard* no_grad = new torch::NoGradGuard;
  const torch::Tensor a = torch::rand({1024, 1024}), bm = torch::rand({1024, 1024});
  torch::Tensor c;
  const double peak = 2.0 * 1024 * 1024 * 1024 * rate([&] { c = torch::mm(a, bm); }, options.quick ? 1.0 : 3.0) / 1e9;
  delete no_grad;
  emit("learn", "gemm_gflops_per_s", peak, "GFLOP/s", "torch::mm 1024x1024 float, " + setup);

  std::fprintf(stderr, "onav-bench learn: building a %lld x %lld rollout of %dx%d frames\n", static_cast<long long>(n),
               static_cast<long long>(t), po.height, po.width);
  const SyntheticRollout ro(po, t, n, heads, options.seed);

  // the numbers one minibatch computes from a fixed start: they stay when only speed changes
  {
    torch::manual_seed(options.seed);
    Learner check(po, config, options.seed);
    Parts p;
    const std::map<std::string, double> r = check.step(ro, torch::tensor({0, 1}, torch::kInt64), &p, true);
    for (const auto& [name, v] : r) emit("learn", "check_" + name, v, "", "the first minibatch, seed " + std::to_string(options.seed));
    emit("learn", "first_minibatch_s", p.total(), "s", "cold: the allocator's cache empty");
  }

  torch::manual_seed(options.seed);
  Learner learner(po, config, options.seed);
  Parts warm;
  if (!options.quick) learner.update(ro, &warm);  // warm up (--quick: the check's minibatch did)
  // a full run times whole updates; --quick times two minibatches (the update's 8 have the same
  // shape) and counts them as a quarter of an update
  const int updates = options.quick ? 1 : 2;
  const int per_update = config.ppo.epochs * config.ppo.minibatches;
  const int minibatches = options.quick ? 2 : updates * per_update;
  Parts parts;
  const double cpu0 = process_cpu_seconds();
  const Clock::time_point t0 = Clock::now();
  if (options.quick) {
    for (int i = 0; i < minibatches; ++i) learner.step(ro, torch::tensor({2 * (i % 2), 2 * (i % 2) + 1}, torch::kInt64), &parts, false);
  } else {
    for (int i = 0; i < updates; ++i) learner.update(ro, &parts);
  }
  const double scale = static_cast<double>(per_update) / minibatches;  // minibatches -> one update
  const double update_s = seconds_since(t0) * scale;
  const double update_cpu_s = (process_cpu_seconds() - cpu0) * scale;
  const double gflop = 3.0 * 2.0 * frame_macs(po, config.aux) * frames * config.ppo.epochs / 1e9;

  const std::string shape = std::to_string(n) + " envs x " + std::to_string(t) + " steps, " + std::to_string(po.height) +
                            "x" + std::to_string(po.width) + ", " + std::to_string(config.ppo.epochs) + " epochs x " +
                            std::to_string(config.ppo.minibatches) + " minibatches, tethered, 6 aux tasks, " + setup;
  emit("learn", "update_s", update_s, "s", "one PPO update: " + shape + (options.quick ? " (from 2 minibatches)" : ""));
  emit("learn", "update_cpu_s", update_cpu_s, "s", "the process's CPU time (user + system) of one update: less moved by other load");
  emit("learn", "learn_frames_per_s", frames / update_s, "frames/s", "rollout frames per second of update");
  if (!options.quick) emit("learn", "warmup_update_s", warm.total(), "s", "the first update");
  const double sum = std::max(parts.total(), 1e-9);
  const double u = 1.0 / (minibatches / static_cast<double>(per_update));
  emit("learn", "forward_s", parts.forward * u, "s", "forward_sequence, per update");
  emit("learn", "losses_s", parts.losses * u, "s", "PPO heads + auxiliary losses, per update");
  emit("learn", "backward_s", parts.backward * u, "s", "zero_grad + backward, per update");
  emit("learn", "optimiser_s", parts.optimiser * u, "s", "clip_grad_norm + Adam, per update");
  emit("learn", "gather_s", parts.gather * u, "s", "the minibatches' rows, per update");
  emit("learn", "forward_fraction", parts.forward / sum, "ratio");
  emit("learn", "backward_fraction", parts.backward / sum, "ratio");
  emit("learn", "learn_gflops_per_s", gflop / update_s, "GFLOP/s",
       "3 x the forward's convolution, linear and GRU FLOPs (auxiliary tasks included), per second");
  emit("learn", "learn_vs_gemm_peak", gflop / update_s / peak, "ratio", "learn_gflops_per_s / gemm_gflops_per_s");

  if (const char* p = std::getenv("ONAV_BENCH_LEARN_PROFILE"); p && std::string(p) == "1") {
    Parts ignored;
    profile([&] { learner.step(ro, torch::tensor({0, 1}, torch::kInt64), &ignored, false); });
  }
  return 0;
}

}  // namespace onav::bench
