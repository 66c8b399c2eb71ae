// onav-agent: the agent's side of onav, one subcommand per thing it does.
//   onav-agent play --baseline random|forward [--stop-probability P] [SESSION]
//   onav-agent play --checkpoint FILE [--segmenter FILE | --gt-semantics] [--head act|tether|auto]
//                   [--greedy | --stop-threshold P] [--threads N] [SESSION]
//       plays episodes against onav-server over DDS until the server has none left, says goodbye
//       and exits 0: a baseline, or the paper's policy agent (agent/policy/policy_agent.h).
//       SESSION: [--domain N] [--seed N] [--name NAME] [--max-episodes N] [--timeout S]
//       [--connect-timeout S] [--quiet]. One line per episode on stdout, then a summary with
//       the agent's step time and the step round trip.
//   onav-agent describe [--actions 4|6] [--tether]   the policy's architecture and count
//   onav-agent describe --checkpoint FILE            a checkpoint's architecture, count, frame
//                                                    count and weights_sha256
//   onav-agent describe --segmenter FILE             a segmenter checkpoint's
//   onav-agent init-checkpoint FILE [--actions 4|6] [--tether] [--seed N]
//                                                    a freshly initialised policy checkpoint
//   onav-agent init-segmenter FILE [--backbone 18|34|50] [--seed N]
//                                                    a freshly initialised segmenter checkpoint
// A refusal (bad input) prints "onav-agent: <what is wrong>" on stderr and exits 1.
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

namespace onav {
namespace {

using Clock = std::chrono::steady_clock;

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// ---- play ----

struct PlayArgs {
  // the agent: a baseline or a policy checkpoint
  std::string baseline;
  float stop_probability = 0.01f;
  std::string checkpoint, segmenter, head = "auto";
  bool gt_semantics = false, greedy = false;
  double stop_threshold = -1;  // below 0: the checkpoint's recorded rule
  int threads = 1;
  // the session
  uint32_t domain = 0;
  uint64_t seed = 0;
  std::string name;
  int max_episodes = -1;
  double timeout = 60, connect_timeout = 30;
  bool quiet = false;
  std::string security;  // DDS Security: this agent's directory from onav-security add-agent
};

std::unique_ptr<agent::Agent> make_policy_agent(const PlayArgs& args, char** argv) {
  // libgomp reads its wait policy once, at load: with more than one thread its workers must
  // sleep when idle (threads.h), so the process starts again with it in its environment
  if (args.threads > 1 && !policy::openmp_waits_passively()) {
    ::setenv(policy::kOmpWaitPolicyVariable, policy::kOmpWaitPolicyValue, 1);
    ::execv("/proc/self/exe", argv);
    throw Error(std::string("cannot re-execute with ") + policy::kOmpWaitPolicyVariable + "=" +
                policy::kOmpWaitPolicyValue + ": " + std::strerror(errno));
  }
  policy::configure_cpu_threads(args.threads);
  policy::PolicyAgentOptions po;
  po.checkpoint = args.checkpoint;
  po.segmenter = args.segmenter;
  po.semantics = !args.segmenter.empty() ? policy::Semantics::kSegmenter
                 : args.gt_semantics     ? policy::Semantics::kGroundTruth
                                         : policy::Semantics::kAuto;
  po.head = policy::head_from_name(args.head);
  po.greedy = args.greedy;
  po.stop_threshold = args.stop_threshold;
  po.seed = args.seed;
  auto player = std::make_unique<policy::PolicyAgent>(po);
  std::fprintf(stderr, "onav-agent: %s\n", player->describe().c_str());
  return player;
}

int play(PlayArgs args, char** argv) {
  if (args.baseline.empty() && args.checkpoint.empty()) {
    throw Error("play: --baseline (random or forward) or --checkpoint FILE is required");
  }
  std::unique_ptr<agent::Agent> agent = !args.checkpoint.empty()
                                            ? make_policy_agent(args, argv)
                                            : agent::make_baseline(args.baseline, args.seed, args.stop_probability);
  if (args.name.empty()) args.name = agent->name();
  const std::string& name = args.name;

  // the session
  client::ClientOptions options;
  options.call_timeout_s = args.timeout;
  options.wait_when_full = true;  // a full server frees sessions as agents finish or are lost
  options.security_dir = args.security;
  client::EnvClient env(options);
  const client::SessionInfo& s = env.connect(args.domain, name, args.connect_timeout);
  std::fprintf(stderr, "onav-agent %s: session %s on server %s, %s mode, %d actions, %dx%d, %zu episodes available\n",
               name.c_str(), s.session.c_str(), s.server.c_str(), s.mode == client::Mode::kGt ? "gt" : "challenge",
               s.num_actions, s.width, s.height, s.num_episodes);
  try {
    agent->begin(s);
  } catch (const Error& e) {
    // this agent cannot play the session: said once to the server, which ends a run that no
    // agent can play, and exit 3, which no retry would change
    std::fprintf(stderr, "onav-agent %s: cannot play this server: %s\n", name.c_str(), e.what());
    try {
      env.refuse(std::string("cannot play this run: ") + e.what());
    } catch (const Error& g) {
      std::fprintf(stderr, "onav-agent %s: the refusal was not delivered: %s\n", name.c_str(), g.what());
    }
    return 3;
  }

  // the episodes
  std::vector<double> step_ms, act_ms;
  int episodes = 0;
  double success = 0, spl = 0;
  while ((args.max_episodes < 0 || episodes < args.max_episodes) && env.reset()) {
    agent->reset(env.session(), env.episode(), env.observation());
    bool done = false;
    while (!done) {
      const Clock::time_point t_act = Clock::now();
      const auto action = agent->act(env.observation());
      const Clock::time_point t0 = Clock::now();
      act_ms.push_back(std::chrono::duration<double, std::milli>(t0 - t_act).count());
      done = env.step(action);
      step_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    }
    const client::Metrics& m = env.metrics();
    ++episodes;
    success += m.success;
    spl += m.spl;
    if (!args.quiet) {
      // challenge mode names an episode by its opaque handle only
      const EpisodeInfo& e = env.episode();
      const std::string name = e.episode_id.empty() ? "#" + e.handle
                                                    : e.episode_id + " (" + e.object_category + ", " + e.scene_id + ")";
      std::printf("episode %s: success %.0f spl %.3f softspl %.3f distance %.2f m, %d steps, %d collisions\n",
                  name.c_str(), m.success, m.spl, m.softspl, m.distance_to_goal, m.steps, m.collisions);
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
}

// ---- describe, init-checkpoint, init-segmenter ----

struct DescribeArgs {
  policy::PolicyOptions policy;  // --actions, --tether
  bool architecture_given = false;
  std::string checkpoint, segmenter;
};

int describe(const DescribeArgs& args) {
  if (!args.checkpoint.empty() || !args.segmenter.empty()) {
    if (args.architecture_given) {
      throw Error("describe: a checkpoint says its architecture; drop --actions and --tether");
    }
    const bool policy = !args.checkpoint.empty();
    const std::string& file = policy ? args.checkpoint : args.segmenter;
    const std::string text = policy ? policy::describe(policy::read_checkpoint_info(file))
                                    : policy::describe(policy::read_segmenter_info(file));
    std::printf("%s: %s", file.c_str(), text.c_str());
    return 0;
  }
  std::fputs(policy::describe(args.policy).c_str(), stdout);
  return 0;
}

struct InitCheckpointArgs {
  std::string file;
  policy::PolicyOptions policy;
  uint64_t seed = 0;
};

int init_checkpoint(const InitCheckpointArgs& args) {
  const policy::CheckpointInfo info = policy::write_initial_checkpoint(args.file, args.policy, args.seed);
  std::printf("%s: %lld trainable parameters, seed %llu, weights_sha256 %s\n", args.file.c_str(),
              static_cast<long long>(info.parameters), static_cast<unsigned long long>(args.seed),
              info.weights_sha256.c_str());
  return 0;
}

struct InitSegmenterArgs {
  std::string file;
  int backbone = 50;
  uint64_t seed = 0;
};

int init_segmenter(const InitSegmenterArgs& args) {
  policy::SegmenterOptions so;
  so.backbone_depth = args.backbone;
  const policy::SegmenterInfo info = policy::write_initial_segmenter(args.file, so, args.seed);
  std::printf("%s: RedNet ResNet-%d, %lld trainable parameters, seed %llu, weights_sha256 %s\n", args.file.c_str(),
              args.backbone, static_cast<long long>(info.parameters), static_cast<unsigned long long>(args.seed),
              info.weights_sha256.c_str());
  return 0;
}

// --actions and --tether: the policy's architecture
void add_architecture(CLI::App* command, policy::PolicyOptions* policy) {
  command->add_option("--actions", policy->num_actions, "the policy's actions")
      ->capture_default_str()
      ->check(CLI::IsMember({4, 6}));
  command->add_flag("--tether", policy->tethered, "the tethered policy (two actor-critic heads)");
}

}  // namespace
}  // namespace onav

int main(int argc, char** argv) {
  using namespace onav;
  CLI::App app{"onav-agent: play a server's episodes over DDS, and make or inspect policy checkpoints"};
  app.require_subcommand(1);

  // play
  PlayArgs pa;
  CLI::App* play = app.add_subcommand("play", "play a server's episodes over DDS until it has none left");
  CLI::Option* baseline = play->add_option("--baseline", pa.baseline, "a baseline: random or forward");
  CLI::Option* checkpoint =
      play->add_option("--checkpoint", pa.checkpoint, "a policy checkpoint: the paper's agent");
  baseline->excludes(checkpoint);
  play->add_option("--stop-probability", pa.stop_probability, "random: STOP's probability per step")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  CLI::Option* segmenter =
      play->add_option("--segmenter", pa.segmenter, "a segmenter checkpoint: the policy's semantics from RGB-D")
          ->needs(checkpoint);
  play->add_flag("--gt-semantics", pa.gt_semantics, "the policy's semantics from the server (a gt-mode session)")
      ->needs(checkpoint)
      ->excludes(segmenter);
  play->add_option("--head", pa.head, "the acting head: act, tether, or auto (tether when the checkpoint has one)")
      ->capture_default_str()
      ->needs(checkpoint);
  CLI::Option* greedy = play->add_flag("--greedy", pa.greedy, "act by argmax (the release samples)")->needs(checkpoint);
  play->add_option("--stop-threshold", pa.stop_threshold,
                   "beyond the paper: STOP whenever its probability is at least P, else sample from the other "
                   "actions (0: the release's sampling; default: the rule the checkpoint records, else 0)")
      ->check(CLI::Range(0.0, 1.0))
      ->needs(checkpoint)
      ->excludes(greedy);
  play->add_option("--threads", pa.threads, "libtorch's threads for the policy")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  play->add_option("--domain", pa.domain, "the DDS domain id")->capture_default_str()->check(CLI::Range(0, 230));
  play->add_option("--seed", pa.seed, "the agent's seed (each episode's, with the episode's id)")->capture_default_str();
  play->add_option("--name", pa.name, "the agent's name in the results (default: random, forward or policy)");
  play->add_option("--max-episodes", pa.max_episodes, "leave after this many (all when < 0)");
  play->add_option("--timeout", pa.timeout, "seconds to wait for each reply")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  play->add_option("--connect-timeout", pa.connect_timeout,
                   "seconds to wait for a server (and for a free session while it is full)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  play->add_flag("--quiet", pa.quiet, "no per-episode lines");
  play->add_option("--security", pa.security,
                   "DDS Security: this agent's directory (onav-security add-agent DIR NAME: DIR/agents/NAME)");

  // describe
  DescribeArgs da;
  CLI::App* describe = app.add_subcommand(
      "describe", "print the policy's architecture and parameter count, or a policy or segmenter checkpoint's");
  add_architecture(describe, &da.policy);
  CLI::Option* describe_checkpoint = describe->add_option("--checkpoint", da.checkpoint, "a policy checkpoint");
  describe->add_option("--segmenter", da.segmenter, "a segmenter checkpoint")->excludes(describe_checkpoint);

  // init-checkpoint, init-segmenter
  InitCheckpointArgs ca;
  CLI::App* init_checkpoint = app.add_subcommand("init-checkpoint", "write a freshly initialised policy checkpoint");
  init_checkpoint->add_option("FILE", ca.file, "the checkpoint to write")->required();
  add_architecture(init_checkpoint, &ca.policy);
  init_checkpoint->add_option("--seed", ca.seed, "the weights' seed")->capture_default_str();
  InitSegmenterArgs sa;
  CLI::App* init_segmenter =
      app.add_subcommand("init-segmenter", "write a freshly initialised RedNet segmenter checkpoint");
  init_segmenter->add_option("FILE", sa.file, "the checkpoint to write")->required();
  init_segmenter->add_option("--backbone", sa.backbone, "the segmenter's ResNet depth")
      ->capture_default_str()
      ->check(CLI::IsMember({18, 34, 50}));
  init_segmenter->add_option("--seed", sa.seed, "the weights' seed")->capture_default_str();

  CLI11_PARSE(app, argc, argv);
  try {
    if (*play) return onav::play(pa, argv);
    if (*describe) {
      da.architecture_given = describe->count("--actions") + describe->count("--tether") > 0;
      return onav::describe(da);
    }
    if (*init_checkpoint) return onav::init_checkpoint(ca);
    return onav::init_segmenter(sa);
  } catch (const Error& e) {
    std::fprintf(stderr, "onav-agent: %s\n", e.what());
    return 1;
  }
}
