// trainer/trainer.cpp on a real (tiny) generated split: a run of K updates and a run of K / 2
// resumed for K / 2 end with the same weights; the checkpoint is what onav-agent loads; export
// keeps the policy; a configuration that differs is refused on resume; evaluations on val
// write ordinary run directories and keep best.ckpt, without changing what the run trains;
// the metrics reach TensorBoard's event file.
#include "trainer/trainer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "agent/policy/checkpoint.h"
#include "agent/policy/checkpoint_net.h"
#include "agent/policy/policy_agent.h"
#include "common/check.h"
#include "server/service/results.h"
#include "server/sim/renderer.h"
#include "server/task/dataset.h"
#include "server/task/episode_generator.h"
#include "tests/integration/test_split.h"
#include "trainer/evaluation.h"
#include "trainer/events.h"
#include "trainer/vector_env.h"

namespace onav::trainer {
namespace {

namespace fs = std::filesystem;

const fs::path kConfigs = fs::path(ONAV_SOURCE_DIR) / "trainer" / "configs";

class RunTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("onav-train-test-" + std::to_string(::getpid())));
    fs::create_directories(*dir_);
    // one generated house for training, one for val, a handful of episodes each
    sim::Renderer renderer({}, Log::silent());
    task::generate_split(*dir_ / "split", testing::small_split_options(1, 1, 6, 3), &renderer);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }

  // the default configuration, small: 2 environments x 4 steps of 64x96 frames, every task
  // with windows that fit, every term kept
  static TrainConfig tiny() {
    TrainConfig c = load_config((kConfigs / "tether-6.yaml").string());
    c.split = (*dir_ / "split").string();
    c.seed = 7;
    c.threads = 1;
    c.policy.height = 64;
    c.policy.width = 96;
    c.ppo.envs = 2;
    c.ppo.rollout = 4;
    c.ppo.epochs = 2;
    c.ppo.minibatches = 2;
    c.checkpoint_every = 1;
    c.max_episode_steps = 6;  // episodes end inside the rollouts
    for (AuxTaskConfig* t : {&c.aux.cpca_short, &c.aux.cpca_long, &c.aux.pbl, &c.aux.gid, &c.aux.adp, &c.aux.coverage}) {
      t->k = 2;
      t->p = 0.5;
    }
    c.tether.switch_frames = 8;  // the behaviour head switches after the first update
    return c;
  }
  static RunOptions options(const std::string& name, int64_t frames, bool resume = false) {
    RunOptions o;
    o.out = (*dir_ / name).string();
    o.frames = frames;
    o.resume = resume;
    o.progress = false;
    return o;
  }
  static fs::path* dir_;
};
fs::path* RunTest::dir_ = nullptr;

std::string checkpoint_path_for_test(const fs::path& run, int64_t update) {
  return (run / "checkpoints" / ("ckpt." + std::to_string(update) + ".ckpt")).string();
}

TEST_F(RunTest, RestoredEnvironmentsContinueExactly) {
  const TrainConfig c = tiny();
  VectorEnv a(c, c.split, c.seed, 0, Log::silent());
  a.start();
  for (int t = 0; t < 9; ++t)
    for (int i = 0; i < a.size(); ++i) {
      a.step(i, 1 + (t + i) % 3);
      a.observe(i);
    }
  VectorEnv b(c, c.split, c.seed, 0, Log::silent());
  b.restore(a.state());
  for (int t = 0; t < 9; ++t)
    for (int i = 0; i < a.size(); ++i) {
      const Observation& x = a.observe(i);
      const Observation& y = b.observe(i);
      ASSERT_TRUE(std::equal(x.rgb.begin(), x.rgb.end(), y.rgb.begin())) << t << " " << i;
      ASSERT_TRUE(std::equal(x.depth.begin(), x.depth.end(), y.depth.begin())) << t << " " << i;
      ASSERT_EQ(x.gps, y.gps);
      ASSERT_EQ(a.visits(i), b.visits(i));
      ASSERT_EQ(a.cells(i), b.cells(i));
      ASSERT_EQ(a.first(i), b.first(i));
      ASSERT_EQ(a.sge(i), b.sge(i));
      const EnvStep p = a.step(i, t % 4), q = b.step(i, t % 4);
      ASSERT_EQ(p.reward.act, q.reward.act);
      ASSERT_EQ(p.done, q.done);
    }
}

TEST_F(RunTest, AResumedRunEndsWithTheSameWeights) {
  const TrainConfig c = tiny();
  const RunSummary whole = train(c, options("whole", 32), Log::silent());
  EXPECT_EQ(whole.updates, 4);
  EXPECT_EQ(whole.frames, 32);
  const RunSummary first = train(c, options("halves", 16), Log::silent());
  EXPECT_EQ(first.updates, 2);
  EXPECT_NE(first.weights_sha256, whole.weights_sha256);
  EXPECT_EQ(first.weights_sha256,
            policy::read_checkpoint_info((*dir_ / "whole" / "checkpoints" / "ckpt.2.ckpt").string()).weights_sha256);
  const RunSummary second = train(c, options("halves", 32, true), Log::silent());
  EXPECT_EQ(second.updates, 4);
  EXPECT_EQ(second.weights_sha256, whole.weights_sha256);

  // every update logged once, each checkpoint written
  std::ifstream metrics(*dir_ / "halves" / "metrics.jsonl");
  int lines = 0;
  for (std::string line; std::getline(metrics, line);) lines += !line.empty();
  EXPECT_EQ(lines, 4);
  EXPECT_TRUE(fs::exists(*dir_ / "halves" / "checkpoints" / "ckpt.4.ckpt"));
  EXPECT_EQ(latest_checkpoint((*dir_ / "halves").string()), (*dir_ / "halves" / "checkpoints" / "ckpt.4.ckpt").string());
  EXPECT_TRUE(fs::exists(*dir_ / "halves" / "config.yaml"));

  // a run directory that holds a run is not overwritten; a changed configuration is refused
  EXPECT_THROW(train(c, options("halves", 32), Log::silent()), Error);
  TrainConfig other = c;
  other.ppo.lr = 1e-3;
  try {
    train(other, options("halves", 40, true), Log::silent());
    ADD_FAILURE() << "a changed configuration resumed";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("another configuration"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("(ppo.lr: 0.00025000000000000001 vs 0.001, the checkpoint's first"), std::string::npos) << e.what();
  }
  // a warm start is read when a run begins: naming another on --resume changes nothing
  TrainConfig warm = c;
  warm.warm_start = "/nonexistent/start.ckpt";
  EXPECT_EQ(train(warm, options("halves", 40, true), Log::silent()).updates, 5);
}

TEST_F(RunTest, TheTeachersActionsPlayEachEpisodeToSuccess) {
  TrainConfig c = tiny();
  c.max_episode_steps = 500;
  VectorEnv env(c, c.split, c.seed, 0, Log::silent());
  env.start();
  int successes = 0;
  for (int t = 0; t < 3000 && successes < 2; ++t) {
    const int a = env.teacher_action(0);
    // the first steps off the oracle's plan (turns it did not choose): it replans from there
    const EnvStep st = env.step(0, t < 3 ? static_cast<int>(Action::kTurnLeft) : a);
    env.observe(0);
    if (st.done) {
      ASSERT_TRUE(st.success) << "the oracle's episode " << successes << " failed at step " << t;
      ++successes;
    }
  }
  EXPECT_EQ(successes, 2);
}

// bc.look_around: while no goal pixel has been in view, an episode's first 12 labels turn left
// (a full turn); then the oracle's, which still plays every episode to success. A restored
// environment remembers what its episode has seen.
TEST_F(RunTest, TheLookAroundTeacherTurnsUntilAGoalPixelHasBeenInView) {
  TrainConfig c = tiny();
  c.max_episode_steps = 500;
  c.bc.look_around = 12;
  {
    VectorEnv env(c, c.split, c.seed, 0, Log::silent());
    env.start();
    int successes = 0, looked = 0, t = 0;
    bool seen = false;
    for (int step = 0; step < 6000 && successes < 4; ++step) {
      seen = seen || env.sge(0) > 0;
      const int a = env.teacher_action(0);
      if (!seen && t < 12) {
        ASSERT_EQ(a, static_cast<int>(Action::kTurnLeft)) << "episode " << successes << " step " << t;
        ++looked;
      }
      const EnvStep st = env.step(0, a);
      env.observe(0);
      ++t;
      if (st.done) {
        ASSERT_TRUE(st.success) << "episode " << successes << " failed after looking around";
        ++successes;
        seen = false;
        t = 0;
      }
    }
    EXPECT_EQ(successes, 4);
    EXPECT_GT(looked, 0) << "every episode started with its goal in view: nothing tested";
  }

  // an environment that saw its goal and turned it out of view again, saved and restored: its
  // labels go on as the oracle's, not as a fresh look-around
  for (uint64_t seed = c.seed; seed < c.seed + 20; ++seed) {
    VectorEnv a(c, c.split, seed, 0, Log::silent());
    a.start();
    if (a.sge(0) > 0) continue;  // in view from the start: the labels never turn for it
    int t = 0;
    bool seen = false;
    // turn until the goal has come into view and gone out of it again
    for (; t < 10 && !(seen && a.sge(0) == 0); ++t) {
      seen = seen || a.sge(0) > 0;
      a.step(0, static_cast<int>(Action::kTurnLeft));
      a.observe(0);
    }
    if (!(seen && a.sge(0) == 0)) continue;
    VectorEnv b(c, c.split, seed, 0, Log::silent());
    b.restore(a.state());
    for (; t < 12; ++t) {
      const int x = a.teacher_action(0), y = b.teacher_action(0);
      ASSERT_EQ(x, y) << "seed " << seed << " step " << t;
      a.step(0, x);
      b.step(0, y);
      a.observe(0);
      b.observe(0);
    }
    return;
  }
  FAIL() << "no start out of view of its goal, turned to see it and away, in 20 seeds";
}

// reward.distance: each step pays the decrease of the environment's distance_to_goal, so the
// oracle's episode, from at least 1 m (the split's minimum) to under the 0.1 m of success, earns
// at least 0.9 in all; a turn earns nothing, a forward step at most its 0.25 m
TEST_F(RunTest, TheDistanceRewardPaysTheOraclesEpisodeItsDistance) {
  TrainConfig c = tiny();
  c.max_episode_steps = 500;
  c.reward.distance = 1.0;
  VectorEnv env(c, c.split, c.seed, 0, Log::silent());
  env.start();
  double total = 0;
  bool done = false;
  for (int t = 0; t < 500 && !done; ++t) {
    const int a = env.teacher_action(0);
    const EnvStep st = env.step(0, a);
    env.observe(0);
    if (a == static_cast<int>(Action::kTurnLeft) || a == static_cast<int>(Action::kTurnRight) ||
        a == static_cast<int>(Action::kStop))
      EXPECT_EQ(st.reward.distance, 0.0f) << "step " << t << " action " << a;
    EXPECT_LE(std::abs(st.reward.distance), 0.25f + 1e-4f) << "step " << t;
    EXPECT_FLOAT_EQ(st.reward.act, st.reward.slack + st.reward.exploration + st.reward.success + st.reward.distance);
    total += st.reward.distance;
    done = st.done;
    if (done) EXPECT_TRUE(st.success);
  }
  ASSERT_TRUE(done);
  EXPECT_GE(total, 0.9);
}

TEST_F(RunTest, BehaviourCloningLearnsTheTeachersLabelsAndResumesExactly) {
  TrainConfig c = tiny();
  c.bc.enabled = true;
  c.bc.teacher_forcing = 0.5;  // DAgger: both the oracle's and the policy's actions executed
  c.bc.inflection_weight = 3;
  c.ppo.epochs = 1;
  const RunSummary whole = train(c, options("bc-whole", 32), Log::silent());
  EXPECT_EQ(whole.updates, 4);
  const RunSummary first = train(c, options("bc-halves", 16), Log::silent());
  const RunSummary second = train(c, options("bc-halves", 32, true), Log::silent());
  EXPECT_EQ(second.weights_sha256, whole.weights_sha256);
  std::ifstream metrics(*dir_ / "bc-whole" / "metrics.jsonl");
  double share = 0;
  int lines = 0;
  for (std::string line; std::getline(metrics, line); ++lines) {
    const nlohmann::json m = nlohmann::json::parse(line);
    share += m.at("teacher_share").get<double>();
    EXPECT_GT(m.at("loss_policy").get<double>(), 0.0);  // a cross-entropy
    EXPECT_EQ(m.at("loss_value").get<double>(), 0.0);
    EXPECT_GE(m.at("bc_accuracy").get<double>(), 0.0);
  }
  EXPECT_EQ(lines, 4);
  share /= lines;
  EXPECT_GT(share, 0.2);
  EXPECT_LT(share, 0.8);

  // the same network learning the same labels fits them: the loss falls
  TrainConfig fit = c;
  fit.bc.teacher_forcing = 1;
  fit.ppo.lr = 1e-3;
  fit.ppo.epochs = 8;
  train(fit, options("bc-fit", 16), Log::silent());
  std::ifstream fitted(*dir_ / "bc-fit" / "metrics.jsonl");
  std::vector<double> loss;
  for (std::string line; std::getline(fitted, line);) loss.push_back(nlohmann::json::parse(line).at("loss_policy").get<double>());
  ASSERT_EQ(loss.size(), 2u);
  EXPECT_LT(loss[1], loss[0]);
}

// bc.stop_threshold: with the oracle taking no step, the policy's own actions follow the stop
// rule. A threshold below every STOP probability stops at every step, so every step ends an
// episode; one above all of them never stops, so episodes end only at the step limit (6).
TEST_F(RunTest, ADaggerStopThresholdRulesThePolicysOwnStops) {
  const auto episodes_of = [](const fs::path& run) {
    std::ifstream metrics(run / "metrics.jsonl");
    int episodes = 0;
    for (std::string line; std::getline(metrics, line);) {
      const nlohmann::json m = nlohmann::json::parse(line);
      EXPECT_EQ(m.at("teacher_share").get<double>(), 0.0);
      episodes += m.at("episodes").get<int>();
    }
    return episodes;
  };
  TrainConfig c = tiny();
  c.bc.enabled = true;
  c.bc.teacher_forcing = 0;
  c.ppo.epochs = 1;
  c.bc.stop_threshold = 1e-6;
  train(c, options("bc-stop-always", 16), Log::silent());
  EXPECT_EQ(episodes_of(*dir_ / "bc-stop-always"), 16);  // 2 environments x 8 steps, each a STOP
  c.bc.stop_threshold = 1;
  train(c, options("bc-stop-never", 16), Log::silent());
  EXPECT_EQ(episodes_of(*dir_ / "bc-stop-never"), 2);  // each environment's 8 steps: one 6-step episode
}

TEST_F(RunTest, RecordedDemonstrationsReplayExactlyAndTeach) {
  TrainConfig c = tiny();
  c.max_episode_steps = 500;
  const fs::path file = *dir_ / "demos.jsonl";
  const std::vector<Demo> demos = record_demos(c, c.split, file, 3, Log::silent());
  ASSERT_EQ(demos.size(), 3u);
  for (const Demo& d : demos) {
    EXPECT_EQ(d.success, 1.0f) << d.episode_id;  // the oracle's
    EXPECT_EQ(d.poses.size(), d.actions.size() + 1);
    EXPECT_EQ(d.actions.back(), static_cast<int>(Action::kStop));
  }
  EXPECT_EQ(read_demos(file).size(), 3u);

  // replayed: the label is the recorded action, each step lands on the recorded pose
  c.bc.enabled = true;
  c.bc.demos = file.string();
  c.ppo.epochs = 1;
  c.ppo.rollout = 32;
  const RunSummary s = train(c, options("bc-demos", 128), Log::silent());
  EXPECT_EQ(s.frames, 128);
  std::ifstream metrics(*dir_ / "bc-demos" / "metrics.jsonl");
  int episodes = 0;
  for (std::string line; std::getline(metrics, line);) {
    const nlohmann::json m = nlohmann::json::parse(line);
    EXPECT_EQ(m.at("teacher_share").get<double>(), 1.0);
    episodes += m.at("episodes").get<int>();
    if (!m.at("episode_success").is_null()) EXPECT_EQ(m.at("episode_success").get<double>(), 1.0);
  }
  EXPECT_GT(episodes, 0);

  // a demonstration that is not this world's is refused, naming the file, episode and step
  {
    std::ifstream in(file);
    std::string first;
    std::getline(in, first);
    nlohmann::json j = nlohmann::json::parse(first);
    j["poses"][2][0] = j["poses"][2][0].get<float>() + 0.5f;  // where the second step never went
    std::ofstream(*dir_ / "bad-demos.jsonl") << j.dump() << "\n";
  }
  c.bc.demos = (*dir_ / "bad-demos.jsonl").string();
  try {
    train(c, options("bc-bad-demos", 128), Log::silent());
    ADD_FAILURE() << "a demonstration off its recorded poses was replayed";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad-demos.jsonl: episode"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("step 2"), std::string::npos) << e.what();
  }
  // DAgger needs the live oracle
  TrainConfig dagger = c;
  dagger.bc.teacher_forcing = 0.5;
  EXPECT_THROW(config_from_yaml(to_yaml(dagger), "dagger.yaml"), Error);
}

TEST_F(RunTest, TheCriticWarmsUpAloneAfterAWarmStart) {
  TrainConfig bc = tiny();
  bc.bc.enabled = true;
  bc.ppo.epochs = 1;
  const RunSummary cloned = train(bc, options("warm-bc", 8), Log::silent());
  TrainConfig rl = tiny();
  rl.warm_start = cloned.last_checkpoint;
  rl.ppo.critic_warmup_frames = 16;
  rl.ppo.actor_ramp_frames = 16;
  train(rl, options("warm-rl", 8 + 48), Log::silent());
  std::ifstream metrics(*dir_ / "warm-rl" / "metrics.jsonl");
  std::vector<double> lr;
  for (std::string line; std::getline(metrics, line);) lr.push_back(nlohmann::json::parse(line).at("lr_actor").get<double>());
  // frames since the warm start at each update's learning: 0, 8 (warm-up), 16, 24 (ramp), 32, 40
  ASSERT_EQ(lr.size(), 6u);
  EXPECT_EQ(lr[0], 0.0);
  EXPECT_EQ(lr[1], 0.0);
  EXPECT_DOUBLE_EQ(lr[2], 0.0);
  EXPECT_DOUBLE_EQ(lr[3], rl.ppo.lr * 0.5);
  EXPECT_DOUBLE_EQ(lr[4], rl.ppo.lr);
  EXPECT_DOUBLE_EQ(lr[5], rl.ppo.lr);
}

// policy.goal_mask warm-starts from a checkpoint of the paper's 8 channels: the stem's first 8
// input channels are the checkpoint's, the mask's start at zero (the actor's group is held at
// learning rate 0 during the critic's warm-up, so the run's checkpoint still shows them so)
TEST_F(RunTest, AGoalMaskRunWarmStartsFromThePapersChannels) {
  const TrainConfig paper = tiny();
  const RunSummary base = train(paper, options("mask-base", 8), Log::silent());
  TrainConfig masked = tiny();
  masked.policy.goal_mask = true;
  masked.warm_start = base.last_checkpoint;
  masked.ppo.critic_warmup_frames = 1000;
  const RunSummary run = train(masked, options("mask-run", 16), Log::silent());
  EXPECT_EQ(run.frames, 16);
  const policy::PolicyNet a = policy::load_policy(base.last_checkpoint), b = policy::load_policy(run.last_checkpoint);
  EXPECT_TRUE(b->options().goal_mask);
  const torch::Tensor wa = a->named_parameters()["visual.backbone.stem_conv.weight"];
  const torch::Tensor wb = b->named_parameters()["visual.backbone.stem_conv.weight"];
  ASSERT_EQ(wb.size(1), 9);
  EXPECT_TRUE(torch::equal(wb.slice(1, 0, 8), wa));
  EXPECT_EQ(wb.select(1, 8).abs().max().item<float>(), 0.0f);
  EXPECT_TRUE(torch::equal(a->named_parameters()["goal_embedding.weight"], b->named_parameters()["goal_embedding.weight"]));

  // any other difference is still refused by the checkpoint's loader, by name
  TrainConfig four = masked;
  four.policy.num_actions = 4;
  try {
    train(four, options("mask-four", 16), Log::silent());
    ADD_FAILURE() << "warm-started across another difference";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("num_actions: 6 vs 4"), std::string::npos) << e.what();
  }
}

// a warm start from a trainer checkpoint keeps its auxiliary modules; one from an export (the
// policy alone) starts them afresh, and says so
TEST_F(RunTest, AWarmStartWithoutAuxiliaryModulesSaysTheyStartAfresh) {
  const TrainConfig c = tiny();
  const RunSummary base = train(c, options("aux-base", 8), Log::silent());
  const std::string exported = (*dir_ / "aux-base.ckpt").string();
  export_checkpoint(base.last_checkpoint, exported);
  const auto warnings = [&](const std::string& from, const std::string& name) {
    std::vector<std::string> w;
    const Log log([&](LogLevel level, const std::string& m) {
      if (level == LogLevel::kWarning) w.push_back(m);
    });
    TrainConfig warm = c;
    warm.warm_start = from;
    train(warm, options(name, 16), log);
    return w;
  };
  EXPECT_TRUE(warnings(base.last_checkpoint, "aux-from-trainer").empty());
  const std::vector<std::string> w = warnings(exported, "aux-from-export");
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("aux-base.ckpt holds no auxiliary modules"), std::string::npos) << w[0];
  EXPECT_NE(w[0].find("the 6 auxiliary tasks start from initial weights"), std::string::npos) << w[0];

  // an export with its auxiliary modules (no optimiser): the warm start keeps them, onav-agent
  // plays it, and it is the smaller file; an export without them has none to give
  const std::string with_aux = (*dir_ / "aux-base-with-aux.ckpt").string();
  export_checkpoint(base.last_checkpoint, with_aux, /*auxiliary=*/true);
  EXPECT_TRUE(warnings(with_aux, "aux-from-export-with-aux").empty());
  EXPECT_EQ(policy::read_checkpoint_info(with_aux).weights_sha256, base.weights_sha256);
  EXPECT_FALSE(policy::read_checkpoint_info(with_aux).has_optimizer);
  EXPECT_LT(fs::file_size(with_aux), fs::file_size(base.last_checkpoint));
  EXPECT_GT(fs::file_size(with_aux), fs::file_size(exported));
  try {
    export_checkpoint(exported, (*dir_ / "aux-none.ckpt").string(), true);
    ADD_FAILURE() << "exported auxiliary modules that were not there";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("aux-base.ckpt: holds no auxiliary modules to export"), std::string::npos)
        << e.what();
  }
}

TEST_F(RunTest, TheCheckpointIsWhatOnavAgentPlays) {
  const TrainConfig c = tiny();
  const RunSummary s = train(c, options("agent", 8), Log::silent());
  // onav-agent's loader takes the trainer's checkpoint as it is
  policy::PolicyAgentOptions o;
  o.checkpoint = s.last_checkpoint;
  policy::PolicyAgent agent(o);
  EXPECT_EQ(agent.checkpoint().weights_sha256, s.weights_sha256);
  EXPECT_EQ(agent.checkpoint().frames, 8);
  EXPECT_TRUE(agent.checkpoint().has_optimizer);
  EXPECT_EQ(agent.head(), 1);  // tethered: auto plays the tethered head
  EXPECT_NE(agent.checkpoint().training.find("\"lr\""), std::string::npos);

  // export: the policy alone, the same weights
  const std::string exported = (*dir_ / "agent" / "policy.ckpt").string();
  export_checkpoint(s.last_checkpoint, exported);
  const policy::CheckpointInfo info = policy::read_checkpoint_info(exported);
  EXPECT_EQ(info.weights_sha256, s.weights_sha256);
  EXPECT_FALSE(info.has_optimizer);
  EXPECT_LT(fs::file_size(exported), fs::file_size(s.last_checkpoint));
}

TEST_F(RunTest, EvaluationsOnValKeepTheBestCheckpoint) {
  TrainConfig c = tiny();
  c.eval.every_frames = 8;  // after each update
  c.eval.max_episodes = 2;
  c.eval.max_steps = 8;
  const RunSummary s = train(c, options("eval", 16), Log::silent());
  ASSERT_EQ(s.updates, 2);
  const fs::path run = *dir_ / "eval";

  // each evaluation is an ordinary run directory: results.json as onav-server prints it
  for (const int64_t frames : {8, 16}) {
    const fs::path dir = eval_dir(run, frames);
    ASSERT_TRUE(fs::is_regular_file(dir / "results.json")) << dir;
    EXPECT_TRUE(evaluated(run, frames));
    const std::string table = service::results_table(dir);
    EXPECT_NE(table.find("success"), std::string::npos) << table;
    std::ifstream in(dir / "results.json");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("\"gt\""), std::string::npos) << "not gt mode: " << text.substr(0, 400);
  }
  EXPECT_FALSE(fs::exists(eval_dir(run, 24)));

  // best.ckpt is one of the evaluated checkpoints, and onav-agent's loader takes it
  const fs::path best = run / "checkpoints" / "best.ckpt";
  ASSERT_TRUE(fs::is_regular_file(best));
  ASSERT_TRUE(fs::is_regular_file(run / "eval" / "best.json"));
  const policy::CheckpointInfo info = policy::read_checkpoint_info(best.string());
  EXPECT_TRUE(info.frames == 8 || info.frames == 16) << info.frames;
  EXPECT_EQ(info.weights_sha256,
            policy::read_checkpoint_info(checkpoint_path_for_test(run, info.frames / 8)).weights_sha256);
  EXPECT_EQ(latest_checkpoint(run.string()), checkpoint_path_for_test(run, 2));

  // the scores reach the metrics of the updates that evaluated
  std::ifstream metrics(run / "metrics.jsonl");
  int with_eval = 0;
  for (std::string line; std::getline(metrics, line);) with_eval += line.find("\"eval_spl\"") != std::string::npos;
  EXPECT_EQ(with_eval, 2);

  // and TensorBoard's records of them: one event file, every metric of each update at its frames
  std::vector<EventRecord> records;
  for (const fs::directory_entry& e : fs::directory_iterator(run))
    if (e.path().filename().string().rfind("events.out.tfevents.", 0) == 0) {
      EXPECT_TRUE(records.empty()) << "a second event file " << e.path();
      records = read_events(e.path());
    }
  ASSERT_FALSE(records.empty());
  EXPECT_EQ(records[0].file_version, "brain.Event:2");
  std::vector<int64_t> spl_steps, loss_steps;
  for (const EventRecord& r : records)
    for (const auto& [tag, value] : r.values) {
      if (tag == "eval/eval_spl") spl_steps.push_back(r.step);
      if (tag == "loss/loss_value") loss_steps.push_back(r.step);
    }
  EXPECT_EQ(spl_steps, (std::vector<int64_t>{8, 16}));
  EXPECT_EQ(loss_steps, (std::vector<int64_t>{8, 16}));

  // evaluating changes nothing the run trains (the global generator is put back)
  TrainConfig plain = c;
  plain.eval.every_frames = 0;
  EXPECT_EQ(train(plain, options("no-eval", 16), Log::silent()).weights_sha256, s.weights_sha256);
}

// eval.episodes: train plays the split's train episodes, spread over the file (it is grouped by
// scene) rather than its first N, and keeps no best.ckpt: the best is chosen on val
TEST_F(RunTest, AnEvaluationOnTrainPlaysTrainEpisodesSpreadOverTheSplitAndKeepsNoBest) {
  TrainConfig c = tiny();
  c.eval.episodes = "train";
  c.eval.every_frames = 8;
  c.eval.max_episodes = 3;
  c.eval.max_steps = 4;
  const RunSummary s = train(c, options("eval-train", 8), Log::silent());
  ASSERT_EQ(s.updates, 1);
  const fs::path run = *dir_ / "eval-train";
  ASSERT_TRUE(evaluated(run, 8));
  EXPECT_FALSE(fs::exists(run / "checkpoints" / "best.ckpt"));
  EXPECT_FALSE(fs::exists(run / "eval" / "best.json"));

  const task::Dataset all = task::read_dataset(*dir_ / "split" / "objectnav" / "train" / "train.json.gz");
  ASSERT_EQ(all.episodes.size(), 6u);
  std::vector<std::string> played;
  std::ifstream in(eval_dir(run, 8) / "episodes.jsonl");
  for (std::string line; std::getline(in, line);) played.push_back(nlohmann::json::parse(line).at("episode_id"));
  std::sort(played.begin(), played.end());
  std::vector<std::string> spread = {all.episodes[0].episode_id, all.episodes[2].episode_id, all.episodes[4].episode_id};
  std::sort(spread.begin(), spread.end());
  EXPECT_EQ(played, spread);

  std::ifstream metrics(run / "metrics.jsonl");
  std::string line;
  ASSERT_TRUE(std::getline(metrics, line));
  EXPECT_EQ(nlohmann::json::parse(line).value("eval_split", ""), "train") << line;

  // a split without the episodes asked for is refused, naming the file
  TrainConfig missing = c;
  missing.eval.episodes = "val";
  missing.split = (*dir_ / "no-val").string();
  try {
    evaluate(s.last_checkpoint, missing.split, *dir_ / "eval-no-val", 8, missing, Log::silent());
    FAIL() << "evaluated a split with no val episodes";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no val episodes to evaluate on"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("val.json.gz"), std::string::npos) << e.what();
  }
}

TEST_F(RunTest, ASignalStopsAnEvaluationAndItResumes) {
  TrainConfig c = tiny();
  c.eval.max_episodes = 2;
  c.eval.max_steps = 8;
  const RunSummary s = train(c, options("eval-stop", 8), Log::silent());
  const fs::path run = *dir_ / "eval-stop";
  std::atomic<bool> stop{true};
  const EvalResult stopped = evaluate(s.last_checkpoint, c.split, run, 8, c, Log::silent(), &stop);
  EXPECT_FALSE(stopped.complete);
  EXPECT_FALSE(evaluated(run, 8));
  stop = false;
  const EvalResult resumed = evaluate(s.last_checkpoint, c.split, run, 8, c, Log::silent(), &stop);
  EXPECT_TRUE(resumed.complete);
  EXPECT_EQ(resumed.episodes, 2u);
  EXPECT_TRUE(evaluated(run, 8));
}

// a run stopped by a signal during an evaluation: its update's metrics line has no scores; the
// resumed run finishes the evaluation first and writes its scores on a line of their own
TEST_F(RunTest, AnEvaluationAStoppedRunLeftIsFinishedOnResumeOnALineOfItsOwn) {
  TrainConfig c = tiny();
  c.eval.every_frames = 8;  // after the first update
  c.eval.max_episodes = 2;
  c.eval.max_steps = 8;
  const fs::path run = *dir_ / "eval-stop-resume";
  std::atomic<bool> stop{true};  // set from the start: the first update, then its evaluation stops
  RunOptions o = options("eval-stop-resume", 8);
  o.stop = &stop;
  const RunSummary s = train(c, o, Log::silent());
  EXPECT_TRUE(s.stopped);
  EXPECT_EQ(s.frames, 8);
  EXPECT_FALSE(evaluated(run, 8));
  const auto lines = [&] {
    std::vector<nlohmann::json> v;
    std::ifstream in(run / "metrics.jsonl");
    for (std::string line; std::getline(in, line);) v.push_back(nlohmann::json::parse(line));
    return v;
  };
  ASSERT_EQ(lines().size(), 1u);
  EXPECT_FALSE(lines()[0].contains("eval_success"));

  train(c, options("eval-stop-resume", 8, true), Log::silent());
  EXPECT_TRUE(evaluated(run, 8));
  const std::vector<nlohmann::json> after = lines();
  ASSERT_EQ(after.size(), 2u);
  EXPECT_EQ(after[1].at("frames").get<int64_t>(), 8);
  EXPECT_EQ(after[1].at("update").get<int64_t>(), 1);
  EXPECT_TRUE(after[1].at("eval_resumed").get<bool>());
  EXPECT_EQ(after[1].at("eval_episodes").get<int>(), 2);
  EXPECT_GE(after[1].at("eval_success").get<double>(), 0.0);
}

// each episode's steps, path length and final distance in an evaluation's episodes.jsonl
std::vector<std::string> episode_outcomes(const fs::path& eval) {
  std::vector<std::string> v;
  std::ifstream in(eval / "episodes.jsonl");
  for (std::string line; std::getline(in, line);) {
    const nlohmann::json m = nlohmann::json::parse(line).at("metrics");
    v.push_back(m.at("steps").dump() + " " + m.at("path_length").dump() + " " + m.at("distance_to_goal").dump());
  }
  return v;
}

// eval.greedy: the argmax action, the same episodes whatever the seed; the paper's sampling
// (the default) plays other episodes under other seeds
TEST_F(RunTest, AGreedyEvaluationIgnoresTheSeedASampledOneDoesNot) {
  TrainConfig c = tiny();
  c.eval.max_episodes = 2;
  c.eval.max_steps = 12;
  const RunSummary s = train(c, options("greedy", 8), Log::silent());
  const auto outcomes = [&](bool greedy, uint64_t seed) {
    TrainConfig e = c;
    e.eval.greedy = greedy;
    e.seed = seed;
    const fs::path run = *dir_ / ("greedy-" + std::to_string(greedy) + "-" + std::to_string(seed));
    const EvalResult r = evaluate(s.last_checkpoint, c.split, run, 8, e, Log::silent());
    EXPECT_EQ(r.episodes, 2u);
    return episode_outcomes(eval_dir(run, 8));
  };
  const std::vector<std::string> greedy = outcomes(true, 1);
  ASSERT_EQ(greedy.size(), 2u);
  EXPECT_EQ(outcomes(true, 2), greedy);
  int differ = 0;
  for (const uint64_t seed : {1, 2, 3}) differ += outcomes(false, seed) != greedy;
  EXPECT_GT(differ, 0) << "sampled evaluations under 3 seeds all played the greedy episodes";
}

// onav-train eval: a trainer checkpoint, and its export, played with the configuration they
// hold, play the episodes the run's own evaluation of the same weights played, into the
// directory named; a checkpoint that holds no configuration is refused unless one is named
TEST_F(RunTest, ACheckpointEvaluatedOnItsOwnPlaysWhatItsRunsEvaluationPlayed) {
  TrainConfig c = tiny();
  c.eval.every_frames = 8;
  c.eval.max_episodes = 2;
  c.eval.max_steps = 12;
  const RunSummary s = train(c, options("eval-own", 8), Log::silent());
  const fs::path run = *dir_ / "eval-own";
  const std::vector<std::string> in_run = episode_outcomes(eval_dir(run, 8));
  ASSERT_EQ(in_run.size(), 2u);

  const TrainConfig own = evaluation_config(s.last_checkpoint, "");
  TrainConfig effective = c;
  effective.frames = 8;  // the run's, from its options
  EXPECT_EQ(to_yaml(own), to_yaml(effective));
  const EvalResult r = evaluate_checkpoint(s.last_checkpoint, c.split, *dir_ / "eval-own-ckpt", own, Log::silent());
  EXPECT_EQ(r.frames, 8);
  EXPECT_EQ(r.episodes, 2u);
  EXPECT_TRUE(fs::is_regular_file(*dir_ / "eval-own-ckpt" / "results.json"));
  EXPECT_EQ(episode_outcomes(*dir_ / "eval-own-ckpt"), in_run);

  const std::string exported = (*dir_ / "eval-own.ckpt").string();
  export_checkpoint(s.last_checkpoint, exported);
  const EvalResult e =
      evaluate_checkpoint(exported, c.split, *dir_ / "eval-own-export", evaluation_config(exported, ""), Log::silent());
  EXPECT_EQ(e.frames, 8);
  EXPECT_EQ(episode_outcomes(*dir_ / "eval-own-export"), in_run);

  const std::string bare = (*dir_ / "bare.ckpt").string();
  policy::write_initial_checkpoint(bare, policy::read_checkpoint_info(exported).policy, 1);
  try {
    evaluation_config(bare, "");
    ADD_FAILURE() << "a checkpoint without a configuration was given one";
  } catch (const Error& err) {
    EXPECT_NE(std::string(err.what()).find("bare.ckpt: holds no training configuration"), std::string::npos)
        << err.what();
  }
  EXPECT_EQ(evaluation_config(bare, (kConfigs / "tether-6.yaml").string()).policy.num_actions, 6);
}

// the sge_mean of each update in RUN_DIR/metrics.jsonl
std::vector<double> sge_means(const fs::path& run) {
  std::vector<double> v;
  std::ifstream in(run / "metrics.jsonl");
  for (std::string line; std::getline(in, line);) v.push_back(nlohmann::json::parse(line).at("sge_mean").get<double>());
  return v;
}

// run.semantics: predicted. The frozen segmenter's semantics replace the renderer's on every
// frame (a segmenter that sees void everywhere: SGE 0 throughout, and other weights than the
// same run on ground truth); the in-run evaluation plays challenge mode through it.
TEST_F(RunTest, PredictedSemanticsAreTheSegmentersAndItsEvaluationPlaysChallengeMode) {
  policy::SegmenterOptions so;
  so.backbone_depth = 18;
  so.base_channels = 16;
  so.input_height = 32;  // half the frames' 64x96
  so.input_width = 48;
  torch::manual_seed(1);
  policy::RedNet seg(so);
  {
    torch::NoGradGuard no_grad;
    auto p = seg->named_parameters();
    p["classifier.weight"].zero_();
    p["classifier.bias"].zero_();
    p["classifier.bias"][0] = 10.0f;  // void
  }
  const std::string seg_path = (*dir_ / "void-seg.ckpt").string();
  policy::save_segmenter(seg_path, seg, "{}", 0);

  const TrainConfig gt = tiny();
  const RunSummary g = train(gt, options("sge-gt", 16), Log::silent());
  TrainConfig c = tiny();
  c.semantics = "predicted";
  c.segmenter = seg_path;
  c.eval.every_frames = 16;
  c.eval.max_episodes = 1;
  c.eval.max_steps = 4;
  const RunSummary p = train(c, options("sge-predicted", 16), Log::silent());
  ASSERT_EQ(p.updates, 2);
  EXPECT_EQ(sge_means(*dir_ / "sge-predicted"), (std::vector<double>{0.0, 0.0}));
  const std::vector<double> truth = sge_means(*dir_ / "sge-gt");
  ASSERT_EQ(truth.size(), 2u);
  EXPECT_GT(truth[0] + truth[1], 0.0) << "the goal is never in view on ground truth: the test shows nothing";
  EXPECT_NE(p.weights_sha256, g.weights_sha256);
  std::ifstream metrics(*dir_ / "sge-predicted" / "metrics.jsonl");
  std::string line;
  std::getline(metrics, line);
  EXPECT_GT(nlohmann::json::parse(line).at("time_segment_s").get<double>(), 0.0);

  // the evaluation: challenge mode, the segmenter giving the agent its semantics
  const fs::path results = eval_dir(*dir_ / "sge-predicted", 16) / "results.json";
  ASSERT_TRUE(fs::is_regular_file(results));
  std::ifstream in(results);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"challenge\""), std::string::npos) << text.substr(0, 400);

  // the checkpoint names its segmenter; a resume continues with it
  EXPECT_NE(policy::read_checkpoint_info(p.last_checkpoint).training.find("void-seg.ckpt"), std::string::npos);
  RunOptions more = options("sge-predicted", 24, true);
  EXPECT_EQ(train(c, more, Log::silent()).updates, 3);
  EXPECT_EQ(sge_means(*dir_ / "sge-predicted").back(), 0.0);
}

TEST_F(RunTest, EvaluationWithoutValEpisodesIsRefusedBeforeAnyWork) {
  // the same split without its val episodes
  const fs::path split = *dir_ / "split-no-val";
  fs::copy(*dir_ / "split", split, fs::copy_options::recursive);
  fs::remove_all(split / "objectnav" / "val");
  TrainConfig c = tiny();
  c.split = split.string();
  try {
    train(c, options("refused", 8), Log::silent());
    ADD_FAILURE() << "a run without val episodes started";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("val.json.gz"), std::string::npos) << m;
    EXPECT_NE(m.find("eval.every_frames: 0"), std::string::npos) << m;
  }
  EXPECT_FALSE(fs::exists(*dir_ / "refused" / "checkpoints"));
  // with evaluation off it trains
  c.eval.every_frames = 0;
  EXPECT_EQ(train(c, options("refused", 8), Log::silent()).updates, 1);
}

}  // namespace
}  // namespace onav::trainer
