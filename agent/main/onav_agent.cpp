// onav-agent: plays episodes against onav-server over DDS until the server has none left,
// says goodbye and exits 0.
//   onav-agent --baseline random|forward [--domain N] [--seed N] [--name NAME]
//              [--stop-probability P] [--max-episodes N] [--timeout S] [--quiet]
//   onav-agent --checkpoint FILE ...      the paper's policy agent (agent/policy, to come)
//   onav-agent --describe [--actions 4|6] [--tether]     the policy's architecture and count
//   onav-agent --describe --checkpoint FILE              a checkpoint's architecture, count,
//                                                        frame count and weights_sha256
//   onav-agent --init-checkpoint FILE [--actions 4|6] [--tether] [--seed N]
//                                                        a freshly initialised checkpoint
// One line per episode on stdout, then a summary with the step round trip.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>

#include "agent/baselines/baselines.h"
#include "agent/client/env_client.h"
#include "agent/policy/checkpoint.h"
#include "agent/policy/policy.h"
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

int main(int argc, char** argv) {
  CLI::App app{"onav-agent: play a server's episodes over DDS"};
  std::string baseline, name, checkpoint, init_checkpoint;
  uint32_t domain = 0;
  uint64_t seed = 0;
  float stop_probability = 0.01f;
  int max_episodes = -1;
  double timeout = 60, connect_timeout = 30;
  bool quiet = false, describe = false, tether = false;
  int actions = 6;
  CLI::Option* baseline_option = app.add_option("--baseline", baseline, "random or forward");
  CLI::Option* checkpoint_option =
      app.add_option("--checkpoint", checkpoint, "a policy checkpoint (the paper's agent)");
  baseline_option->excludes(checkpoint_option);
  app.add_option("--domain", domain, "the DDS domain id")->capture_default_str()->check(CLI::Range(0, 230));
  app.add_option("--seed", seed, "the random baseline's seed; --init-checkpoint's weights' seed")->capture_default_str();
  app.add_option("--name", name, "the agent's name in the results (default: the baseline's)");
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
  describe_option->excludes(init_option)->excludes(baseline_option);
  init_option->excludes(checkpoint_option)->excludes(baseline_option);
  CLI11_PARSE(app, argc, argv);

  try {
    // the policy's offline commands
    onav::policy::PolicyOptions policy;
    policy.num_actions = actions;
    policy.tethered = tether;
    if (describe && !checkpoint.empty()) {
      if (actions_option->count() || tether_option->count())
        throw onav::Error("--describe --checkpoint: the checkpoint says its architecture; drop --actions and --tether");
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
    if (actions_option->count() || tether_option->count())
      throw onav::Error("--actions and --tether go with --describe or --init-checkpoint");

    // the agent
    std::unique_ptr<onav::agent::Baseline> agent;
    if (!checkpoint.empty()) {
      // the policy agent (agent/policy) plugs in here: load the checkpoint, act on observations
      throw onav::Error("--checkpoint " + checkpoint +
                        ": the policy agent is not part of this build yet; use --baseline random|forward");
    }
    if (baseline_option->count() == 0) throw onav::Error("--baseline (random or forward) is required");
    agent = onav::agent::make_baseline(baseline, seed, stop_probability);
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

    // the episodes
    std::vector<double> step_ms;
    int episodes = 0;
    double success = 0, spl = 0;
    while ((max_episodes < 0 || episodes < max_episodes) && env.reset()) {
      agent->reset(env.session(), env.episode(), env.observation());
      bool done = false;
      while (!done) {
        const int action = agent->act(env.observation());
        const Clock::time_point t0 = Clock::now();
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
    std::printf("%s: %d episodes, mean success %.3f spl %.3f; step round trip p50 %.2f ms p99 %.2f ms over %zu steps\n",
                name.c_str(), episodes, success / n, spl / n, percentile(step_ms, 0.5), percentile(step_ms, 0.99),
                step_ms.size());
    return 0;
  } catch (const onav::Error& e) {
    std::fprintf(stderr, "onav-agent: %s\n", e.what());
    return 1;
  }
}
