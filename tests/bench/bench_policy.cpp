// onav-bench policy: one step of the paper's policy (batch 1, 240x320, CPU), the whole agent
// step on a challenge-size frame (PolicyAgent: resize, SGE, the network), the RedNet
// segmenter on one 480x640 frame for each backbone (and the shipped one's shape), and the policy's arithmetic rate against
// a libtorch matmul's at the same thread count in the same run. The process is configured as
// onav-agent's is (agent/policy/threads.h); run it with OMP_WAIT_POLICY=passive in the
// environment, as onav-agent runs, or the 2-thread figures measure libgomp's spinning.
#include <torch/torch.h>

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <random>
#include <string>

#include "agent/policy/checkpoint.h"
#include "agent/policy/policy_agent.h"
#include "agent/policy/policy_net.h"
#include "agent/policy/rednet.h"
#include "agent/policy/threads.h"
#include "tests/bench/bench.h"

namespace onav::bench {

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

int run_policy(const Options& options) {
  // onav-agent's default: one intra-op thread (it shares the machine's cores with onav-server)
  constexpr int kAgentThreads = 1;
  policy::configure_cpu_threads(kAgentThreads);
  if (!policy::openmp_waits_passively())
    std::fprintf(stderr, "onav-bench policy: OMP_WAIT_POLICY=passive is not set; 2-thread figures include spinning\n");
  torch::NoGradGuard no_grad;
  const double min_s = options.quick ? 1.0 : 5.0;
  const std::string waits = policy::openmp_waits_passively() ? ", passive OpenMP waiting" : ", OpenMP spinning";

  // the machine's GEMM rate: a 1024^3 float matmul, at 1 and 2 threads
  const torch::Tensor a = torch::rand({1024, 1024}), b = torch::rand({1024, 1024});
  torch::Tensor c;
  double peak[3] = {0, 0, 0};
  for (const int threads : {1, 2}) {
    policy::configure_cpu_threads(threads);
    const double mm_per_s = rate([&] { c = torch::mm(a, b); }, min_s);
    peak[threads] = 2.0 * 1024 * 1024 * 1024 * mm_per_s / 1e9;
  }
  emit("policy", "gemm_gflops_per_s_1thread", peak[1], "GFLOP/s", "torch::mm 1024x1024 float, 1 thread");
  emit("policy", "gemm_gflops_per_s", peak[2], "GFLOP/s", "torch::mm 1024x1024 float, 2 threads" + waits);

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
  const double gflop = 2.0 * policy_macs(po) / 1e9;
  double steps_per_s[3] = {0, 0, 0};
  for (const int threads : {2, 1}) {
    policy::configure_cpu_threads(threads);
    steps_per_s[threads] = rate([&] { hidden = net->act(in, hidden, masks, false, 0, gen).hidden; }, min_s);
  }
  emit("policy", "act_ms", 1e3 / steps_per_s[kAgentThreads], "ms", "batch 1, 240x320, CPU, 1 thread (onav-agent's default)");
  emit("policy", "act_ms_2threads", 1e3 / steps_per_s[2], "ms", "batch 1, 240x320, CPU, 2 threads" + waits);
  emit("policy", "act_gflops_per_s", gflop * steps_per_s[kAgentThreads], "GFLOP/s",
       "convolutions, linears and GRUs of one step, 1 thread");
  emit("policy", "act_vs_gemm_peak", gflop * steps_per_s[kAgentThreads] / peak[kAgentThreads], "ratio",
       "act_gflops_per_s / gemm_gflops_per_s_1thread");
  emit("policy", "act_vs_gemm_peak_2threads", gflop * steps_per_s[2] / peak[2], "ratio",
       "2-thread act GFLOP/s / gemm_gflops_per_s");

  // the agent's whole step as onav-agent takes it: a 480x640 gt-mode frame (the server's
  // semantics) resized to 240x320, SGE, one network step
  policy::configure_cpu_threads(kAgentThreads);
  {
    const std::filesystem::path ckpt =
        std::filesystem::temp_directory_path() / ("onav-bench-policy-" + std::to_string(::getpid()) + ".ckpt");
    policy::write_initial_checkpoint(ckpt.string(), po, options.seed);
    policy::PolicyAgentOptions ao;
    ao.checkpoint = ckpt.string();
    ao.semantics = policy::Semantics::kGroundTruth;
    ao.seed = options.seed;
    policy::PolicyAgent agent(ao);
    std::filesystem::remove(ckpt);
    client::SessionInfo session;
    session.session = "bench";
    session.mode = client::Mode::kGt;
    session.num_actions = po.num_actions;
    session.width = 640;
    session.height = 480;
    session.semantics = true;
    std::mt19937 rng(static_cast<uint32_t>(options.seed));
    std::vector<uint8_t> rgb(640 * 480 * 3);
    std::vector<float> depth(640 * 480);
    std::vector<int32_t> semantic(640 * 480);
    for (auto& v : rgb) v = static_cast<uint8_t>(rng());
    for (auto& v : depth) v = static_cast<float>(rng() % 1000) / 1000.0f;
    for (auto& v : semantic) v = static_cast<int32_t>(rng() % 42);
    client::Observation o;
    o.width = 640;
    o.height = 480;
    o.rgb = rgb;
    o.depth = depth;
    o.semantic = semantic;
    client::EpisodeInfo episode;
    episode.episode_id = "0";
    agent.begin(session);
    agent.reset(session, episode, o);
    const double agent_per_s = rate([&] { agent.act(o); }, min_s);
    emit("policy", "agent_step_ms", 1e3 / agent_per_s, "ms",
         "PolicyAgent::act on a 480x640 gt frame: resize, SGE, one network step, 1 thread");
    emit("policy", "agent_step_vs_act", steps_per_s[kAgentThreads] / agent_per_s, "ratio",
         "agent_step_ms / act_ms: the preprocessing's share");
  }

  // the segmenter on one 480x640 frame, each backbone, at the agent's thread count
  for (const int depth : {18, 34, 50}) {
    policy::SegmenterOptions so;
    so.backbone_depth = depth;
    torch::manual_seed(options.seed);
    policy::RedNet seg(so);
    seg->eval();
    const torch::Tensor rgb = torch::rand({1, 3, 480, 640}), d = torch::rand({1, 1, 480, 640});
    torch::Tensor classes;
    const double per_s = rate([&] { classes = seg->predict(rgb, d); }, min_s, 2);
    emit("policy", "segment_ms_resnet" + std::to_string(depth), 1e3 / per_s, "ms",
         "480x640, batch 1, CPU, 1 thread");
  }

  // the shipped segmenter's shape (agent/checkpoints/onav-segmenter.ckpt: ResNet-18, base 32,
  // segmenting at 120x160) on a 480x640 frame through segment_goal, what PolicyAgent calls:
  // the area reduction, the network, the classes back at the policy's 120x160, SGE
  {
    policy::SegmenterOptions so;
    so.backbone_depth = 18;
    so.base_channels = 32;
    so.input_height = 120;
    so.input_width = 160;
    torch::manual_seed(options.seed);
    policy::GoalSegmenter g;
    g.net = policy::RedNet(so);
    g.net->eval();
    g.class_to_mpcat40 = torch::zeros({22}, torch::kInt32);
    const torch::Tensor rgb = torch::randint(0, 255, {1, 480, 640, 3}, torch::kUInt8), d = torch::rand({1, 480, 640, 1});
    const torch::Tensor goal = torch::zeros({1}, torch::kInt64);
    const double per_s = rate([&] { policy::segment_goal(g, rgb, d, goal, 120, 160); }, min_s, 2);
    emit("policy", "segment_goal_ms_resnet18_base32_120x160", 1e3 / per_s, "ms",
         "the shipped segmenter's shape on a 480x640 frame (resize, network, classes at 120x160), 1 thread");
  }
  return 0;
}

}  // namespace onav::bench
