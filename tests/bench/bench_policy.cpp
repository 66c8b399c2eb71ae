// onav-bench policy: one step of the paper's policy (batch 1, 240x320, CPU), the RedNet
// segmenter on one 480x640 frame for each backbone, and the policy's arithmetic rate against
// a libtorch matmul's in the same run.
#include <torch/torch.h>

#include <cstdio>

#include "agent/policy/policy_net.h"
#include "agent/policy/rednet.h"
#include "tests/bench/bench.h"

namespace onav::bench {

namespace {

// multiply-accumulates of one policy step, from the layout (convolutions, linears, GRUs;
// norms, pooling and activations left out)
double policy_macs(const policy::PolicyOptions& o) {
  auto out = [](int64_t s, int64_t k, int64_t st, int64_t p) { return (s + 2 * p - k) / st + 1; };
  int64_t h = out(o.height, 2, 2, 0), w = out(o.width, 3, 3, 1);
  h = out(h, 7, 2, 3), w = out(w, 7, 2, 3);
  double macs = 8.0 * 32 * 49 * static_cast<double>(h * w);
  h = out(h, 3, 2, 1), w = out(w, 3, 2, 1);
  int64_t in = 32;
  for (int i = 0; i < 4; ++i) {
    const int64_t c = int64_t{32} << i;
    if (i > 0) h = out(h, 3, 2, 1), w = out(w, 3, 2, 1);
    const double hw = static_cast<double>(h * w);
    macs += (static_cast<double>(in * c) + 3.0 * static_cast<double>(c * c)) * 9 * hw;
    if (in != c) macs += static_cast<double>(in * c) * hw;
    in = c;
  }
  macs += 256.0 * 128 * 9 * static_cast<double>(h * w) + 128.0 * static_cast<double>(h * w) * o.belief_size;
  const double e = o.step_embedding_size(), hs = o.hidden_size();
  macs += o.num_beliefs() * 3 * hs * (e + hs);
  if (o.auxiliary_beliefs) macs += e * hs;
  macs += (o.tethered ? 2 : 1) * hs * (o.num_actions + 1);
  return macs;
}

}  // namespace

int run_policy(const Options& options) {
  torch::set_num_threads(2);
  torch::NoGradGuard no_grad;
  const double min_s = options.quick ? 1.0 : 5.0;

  // the machine's GEMM rate: a 1024^3 float matmul
  const torch::Tensor a = torch::rand({1024, 1024}), b = torch::rand({1024, 1024});
  torch::Tensor c;
  const double mm_per_s = rate([&] { c = torch::mm(a, b); }, min_s);
  const double peak = 2.0 * 1024 * 1024 * 1024 * mm_per_s / 1e9;
  emit("policy", "gemm_gflops_per_s", peak, "GFLOP/s", "torch::mm 1024x1024 float, 2 threads");

  // one policy step, batch 1, 240x320, sampled as at test time
  const policy::PolicyOptions po;
  policy::PolicyNet net = policy::make_policy_net(po, options.seed);
  net->eval();
  policy::PolicyInput in;
  in.rgb = torch::randint(0, 256, {1, po.height, po.width, 3}, torch::kUInt8);
  in.depth = torch::rand({1, po.height, po.width, 1});
  in.semantic = torch::randint(-1, 41, {1, po.height, po.width}, torch::kInt64);
  in.goal = torch::zeros({1}, torch::kInt64);
  in.gps = torch::zeros({1, 3});
  in.compass = torch::zeros({1, 1});
  in.sge = torch::zeros({1, 1});
  torch::Tensor hidden = net->initial_hidden(1);
  const torch::Tensor masks = torch::ones({1, 1});
  at::Generator gen = at::detail::createCPUGenerator(options.seed);
  // one thread too: on a shared 2-core machine OpenMP's spinning threads can cost more than
  // they give (OMP_WAIT_POLICY=passive helps; it must be set before the process starts)
  torch::set_num_threads(1);
  const double steps_per_s_1 = rate([&] { hidden = net->act(in, hidden, masks, false, 0, gen).hidden; }, min_s);
  emit("policy", "act_ms_1thread", 1e3 / steps_per_s_1, "ms", "batch 1, 240x320, CPU, 1 thread");
  torch::set_num_threads(2);
  const double steps_per_s = rate([&] { hidden = net->act(in, hidden, masks, false, 0, gen).hidden; }, min_s);
  emit("policy", "act_ms", 1e3 / steps_per_s, "ms", "batch 1, 240x320, CPU, 2 threads");
  const double gflops = 2.0 * policy_macs(po) * steps_per_s / 1e9;
  emit("policy", "act_gflops_per_s", gflops, "GFLOP/s", "convolutions, linears and GRUs of one step");
  emit("policy", "act_vs_gemm_peak", gflops / peak, "ratio", "act_gflops_per_s / gemm_gflops_per_s");

  // the segmenter on one 480x640 frame, each backbone
  for (const int depth : {18, 34, 50}) {
    policy::SegmenterOptions so;
    so.backbone_depth = depth;
    torch::manual_seed(options.seed);
    policy::RedNet seg(so);
    seg->eval();
    const torch::Tensor rgb = torch::rand({1, 3, 480, 640}), d = torch::rand({1, 1, 480, 640});
    torch::Tensor classes;
    const double per_s = rate([&] { classes = seg->predict(rgb, d); }, min_s, 2);
    emit("policy", "segment_ms_resnet" + std::to_string(depth), 1e3 / per_s, "ms", "480x640, batch 1, CPU");
  }
  return 0;
}

}  // namespace onav::bench
