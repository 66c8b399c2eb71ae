// onav-agent: plays episodes against onav-server over DDS until the server has none left,
// says goodbye and exits 0.
//   onav-agent --baseline random|forward [--domain N] [--seed N] [--name NAME]
//              [--stop-probability P] [--max-episodes N] [--timeout S] [--quiet]
//   onav-agent --checkpoint FILE [--segmenter FILE | --gt-semantics] [--head act|tether|auto]
//              [--greedy] [--seed N] [--threads N] ...
//                                        the paper's policy agent (agent/policy/policy_agent.h)
//   onav-agent --describe [--actions 4|6] [--tether]     the policy's architecture and count
//   onav-agent --describe --checkpoint FILE              a checkpoint's architecture, count,
//                                                        frame count and weights_sha256
//   onav-agent --init-checkpoint FILE [--actions 4|6] [--tether] [--seed N]
//                                                        a freshly initialised checkpoint
//   onav-agent --describe --segmenter FILE               a segmenter checkpoint's
//   onav-agent --init-segmenter FILE [--backbone 18|34|50] [--seed N]
//                                                        a freshly initialised segmenter
// One line per episode on stdout, then a summary with the agent's step time and the step
// round trip.
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "agent/baselines/baselines.h"
#include "agent/client/env_client.h"
#include "agent/policy/checkpoint.h"
#include "agent/policy/policy.h"
#include "agent/policy/policy_agent.h"
#include "agent/policy/threads.h"
#include "common/check.h"

namespace {

using Clock = std::chrono::steady_clock;

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

using onav::Error;

int main(int argc, char** argv) {
  CLI::App app{"onav-agent: play a server's episodes over DDS"};
  std::string baseline, name, checkpoint, init_checkpoint, segmenter, init_segmenter, head = "auto";
  uint32_t domain = 0;
  uint64_t seed = 0;
  float stop_probability = 0.01f;
  int max_episodes = -1;
  double timeout = 60, connect_timeout = 30;
  bool quiet = false, describe = false, tether = false, gt_semantics = false, greedy = false;
  int actions = 6, backbone = 50, threads = 1;
  CLI::Option* baseline_option = app.add_option("--baseline", baseline, "random or forward");
  CLI::Option* checkpoint_option =
      app.add_option("--checkpoint", checkpoint, "a policy checkpoint (the paper's agent)");
  baseline_option->excludes(checkpoint_option);
  CLI::Option* segmenter_option =
      app.add_option("--segmenter", segmenter, "a segmenter checkpoint: the policy's semantics from RGB-D");
  CLI::Option* gt_option =
      app.add_flag("--gt-semantics", gt_semantics, "the policy's semantics from the server (a gt-mode session)");
  segmenter_option->excludes(gt_option);
  CLI::Option* head_option =
      app.add_option("--head", head, "the acting head: act, tether, or auto (tether when the checkpoint has one)")
          ->capture_default_str();
  CLI::Option* greedy_option = app.add_flag("--greedy", greedy, "act by argmax (the release samples)");
  app.add_option("--threads", threads, "libtorch's threads for the policy")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  app.add_option("--domain", domain, "the DDS domain id")->capture_default_str()->check(CLI::Range(0, 230));
  app.add_option("--seed", seed, "the sampler's seed (per episode, with the episode's id); --init-*'s weights' seed")
      ->capture_default_str();
  app.add_option("--name", name, "the agent's name in the results (default: random, forward or policy)");
  app.add_option("--stop-probability", stop_probability, "random: STOP's probability per step")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--max-episodes", max_episodes, "leave after this many (all when < 0)");
  app.add_option("--timeout", timeout, "seconds to wait for each reply")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--connect-timeout", connect_timeout, "seconds to wait for a server")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--quiet", quiet, "no per-episode lines");
  CLI::Option* describe_option =
      app.add_flag("--describe", describe, "print the policy's architecture and parameter count (or --checkpoint's)");
  CLI::Option* init_option =
      app.add_option("--init-checkpoint", init_checkpoint, "write a freshly initialised policy checkpoint (--seed)");
  CLI::Option* actions_option =
      app.add_option("--actions", actions, "the policy's actions")->capture_default_str()->check(CLI::IsMember({4, 6}));
  CLI::Option* tether_option = app.add_flag("--tether", tether, "the tethered policy (two actor-critic heads)");
  CLI::Option* init_segmenter_option =
      app.add_option("--init-segmenter", init_segmenter, "write a freshly initialised segmenter checkpoint (--seed)");
  CLI::Option* backbone_option = app.add_option("--backbone", backbone, "the segmenter's ResNet depth")
                                     ->capture_default_str()
                                     ->check(CLI::IsMember({18, 34, 50}));
  describe_option->excludes(init_option)->excludes(baseline_option)->excludes(init_segmenter_option);
  init_option->excludes(checkpoint_option)->excludes(baseline_option)->excludes(init_segmenter_option);
  init_segmenter_option->excludes(checkpoint_option)->excludes(baseline_option);
  CLI11_PARSE(app, argc, argv);

  try {
    // options that only one command takes
    if (backbone_option->count() && init_segmenter.empty()) throw Error("--backbone goes with --init-segmenter");
    if (!init_segmenter.empty() && (actions_option->count() || tether_option->count()))
      throw Error("--init-segmenter: --actions and --tether describe a policy, not a segmenter");
    // the policy's offline commands
    onav::policy::PolicyOptions policy;
    policy.num_actions = actions;
    policy.tethered = tether;
    if (describe && !segmenter.empty()) {
      if (!checkpoint.empty()) throw Error("--describe: name --checkpoint or --segmenter, not both");
      const std::string text = onav::policy::describe(onav::policy::read_segmenter_info(segmenter));
      std::printf("%s: %s", segmenter.c_str(), text.c_str());
      return 0;
    }
    if (describe && !checkpoint.empty()) {
      if (actions_option->count() || tether_option->count())
        throw Error("--describe --checkpoint: the checkpoint says its architecture; drop --actions and --tether");
      const std::string text = onav::policy::describe(onav::policy::read_checkpoint_info(checkpoint));
      std::printf("%s: %s", checkpoint.c_str(), text.c_str());
      return 0;
    }
    if (describe) {
      std::fputs(onav::policy::describe(policy).c_str(), stdout);
      return 0;
    }
    if (!init_checkpoint.empty()) {
      const onav::policy::CheckpointInfo info = onav::policy::write_initial_checkpoint(init_checkpoint, policy, seed);
      std::printf("%s: %lld trainable parameters, seed %llu, weights_sha256 %s\n", init_checkpoint.c_str(),
                  static_cast<long long>(info.parameters), static_cast<unsigned long long>(seed),
                  info.weights_sha256.c_str());
      return 0;
    }
    if (!init_segmenter.empty()) {
      onav::policy::SegmenterOptions so;
      so.backbone_depth = backbone;
      const onav::policy::SegmenterInfo info = onav::policy::write_initial_segmenter(init_segmenter, so, seed);
      std::printf("%s: RedNet ResNet-%d, %lld trainable parameters, seed %llu, weights_sha256 %s\n",
                  init_segmenter.c_str(), backbone, static_cast<long long>(info.parameters),
                  static_cast<unsigned long long>(seed), info.weights_sha256.c_str());
      return 0;
    }
    if (actions_option->count() || tether_option->count())
      throw Error("--actions and --tether go with --describe or --init-checkpoint");

    // the agent
    std::unique_ptr<onav::agent::Agent> agent;
    if (!checkpoint.empty()) {
      // libgomp reads its wait policy once, at load: with more than one thread its workers
      // must sleep when idle (threads.h), so the process starts again with it in its environment
      if (threads > 1 && !onav::policy::openmp_waits_passively()) {
        ::setenv(onav::policy::kOmpWaitPolicyVariable, onav::policy::kOmpWaitPolicyValue, 1);
        ::execv("/proc/self/exe", argv);
        throw Error(std::string("cannot re-execute with ") + onav::policy::kOmpWaitPolicyVariable + "=" +
                    onav::policy::kOmpWaitPolicyValue + ": " + std::strerror(errno));
      }
      onav::policy::configure_cpu_threads(threads);
      onav::policy::PolicyAgentOptions po;
      po.checkpoint = checkpoint;
      po.segmenter = segmenter;
      po.semantics = !segmenter.empty() ? onav::policy::Semantics::kSegmenter
                     : gt_semantics      ? onav::policy::Semantics::kGroundTruth
                                         : onav::policy::Semantics::kAuto;
      po.head = onav::policy::head_from_name(head);
      po.greedy = greedy;
      po.seed = seed;
      auto player = std::make_unique<onav::policy::PolicyAgent>(po);
      std::fprintf(stderr, "onav-agent: %s\n", player->describe().c_str());
      agent = std::move(player);
    } else {
      if (segmenter_option->count() || gt_option->count() || head_option->count() || greedy_option->count())
        throw Error("--segmenter, --gt-semantics, --head and --greedy go with --checkpoint");
      if (baseline_option->count() == 0) throw Error("--baseline (random or forward) or --checkpoint FILE is required");
      agent = onav::agent::make_baseline(baseline, seed, stop_probability);
    }
    if (name.empty()) name = agent->name();

    // the session
    onav::client::ClientOptions options;
    options.call_timeout_s = timeout;
    onav::client::EnvClient env(options);
    const onav::client::SessionInfo& s = env.connect(domain, name, connect_timeout);
    std::fprintf(stderr, "onav-agent %s: session %s on server %s, %s mode, %d actions, %dx%d, %zu episodes available\n",
                 name.c_str(), s.session.c_str(), s.server.c_str(),
                 s.mode == onav::client::Mode::kGt ? "gt" : "challenge", s.num_actions, s.width, s.height,
                 s.num_episodes);
    agent->begin(s);

    // the episodes
    std::vector<double> step_ms, act_ms;
    int episodes = 0;
    double success = 0, spl = 0;
    while ((max_episodes < 0 || episodes < max_episodes) && env.reset()) {
      agent->reset(env.session(), env.episode(), env.observation());
      bool done = false;
      while (!done) {
        const Clock::time_point t_act = Clock::now();
        const int action = agent->act(env.observation());
        const Clock::time_point t0 = Clock::now();
        act_ms.push_back(std::chrono::duration<double, std::milli>(t0 - t_act).count());
        done = env.step(action);
        step_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      }
      const onav::client::Metrics& m = env.metrics();
      ++episodes;
      success += m.success;
      spl += m.spl;
      if (!quiet) {
        std::printf(
            "episode %s (%s, %s): success %.0f spl %.3f softspl %.3f distance %.2f m, %d steps, %d collisions\n",
            env.episode().episode_id.c_str(), env.episode().object_category.c_str(), env.episode().scene_id.c_str(),
            m.success, m.spl, m.softspl, m.distance_to_goal, m.steps, m.collisions);
        std::fflush(stdout);
      }
    }
    env.goodbye();
    const double n = std::max(1, episodes);
    std::printf(
        "%s: %d episodes, mean success %.3f spl %.3f; act p50 %.2f ms; step round trip p50 %.2f ms p99 %.2f ms over "
        "%zu steps\n",
        name.c_str(), episodes, success / n, spl / n, percentile(act_ms, 0.5), percentile(step_ms, 0.5),
        percentile(step_ms, 0.99), step_ms.size());
    return 0;
  } catch (const onav::Error& e) {
    std::fprintf(stderr, "onav-agent: %s\n", e.what());
    return 1;
  }
}
