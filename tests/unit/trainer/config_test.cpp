// trainer/config.cpp: every shipped configuration loads; unknown, missing and bad keys are
// refused naming the file and the key; the effective configuration reads back the same.
#include "trainer/config.h"

#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>

#include "common/check.h"

namespace onav::trainer {
namespace {

namespace fs = std::filesystem;

const fs::path kConfigs = fs::path(ONAV_SOURCE_DIR) / "trainer" / "configs";

std::string error_of(const std::string& path) {
  try {
    load_config(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

class ConfigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("onav-config-test-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    fs::copy_file(kConfigs / "base-6.yaml", dir_ / "base-6.yaml");
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  fs::path dir_;
};

TEST_F(ConfigTest, EveryShippedConfigurationLoadsOrIsRefusedByName) {
  int loaded = 0;
  for (const auto& e : fs::directory_iterator(kConfigs)) {
    const std::string name = e.path().filename().string();
    if (name == "predicted-semantics.yaml") {
      EXPECT_NE(error_of(e.path()).find("key 'run.segmenter': predicted semantics need a segmenter checkpoint"),
                std::string::npos)
          << error_of(e.path());
    } else if (name == "sparse-finetune.yaml" || name == "bc-then-ppo.yaml") {
      EXPECT_NE(error_of(e.path()).find("run.warm_start"), std::string::npos) << error_of(e.path());
    } else {
      EXPECT_EQ(error_of(e.path()), "") << name;
      ++loaded;
    }
  }
  EXPECT_GE(loaded, 11);
  // the warm start that bc-then-ppo.yaml needs, given as onav-train run --warm-start gives it
  EXPECT_EQ(load_config(kConfigs / "bc-then-ppo.yaml", "bc.ckpt").warm_start, "bc.ckpt");
  const TrainConfig t = load_config(kConfigs / "tether-6.yaml");
  EXPECT_TRUE(t.policy.tethered);
  EXPECT_EQ(t.aux.cpca_long.k, 32);
  EXPECT_EQ(t.policy.depth_scale, 0.1);
  const TrainConfig only = load_config(kConfigs / "only-gid.yaml");
  EXPECT_EQ(only.aux.tasks, std::vector<std::string>{"gid"});
  EXPECT_EQ(only.policy.beliefs.size(), 6u);  // the others stay as dummy tasks
}

TEST_F(ConfigTest, UnknownMissingAndBadKeysNameFileAndKey) {
  const std::string typo = write("typo.yaml", "extends: base-6.yaml\nppo:\n  lrr: 0.1\n");
  EXPECT_NE(error_of(typo).find("typo.yaml:3: unknown key 'ppo.lrr'"), std::string::npos) << error_of(typo);

  const std::string bad = write("bad.yaml", "extends: base-6.yaml\nppo:\n  lr: fast\n");
  EXPECT_NE(error_of(bad).find("bad.yaml:3: key 'ppo.lr': 'fast' is not a number"), std::string::npos) << error_of(bad);

  const std::string range = write("range.yaml", "extends: base-6.yaml\nppo:\n  minibatches: 3\n");
  EXPECT_NE(error_of(range).find("range.yaml:3: key 'ppo.minibatches': must divide ppo.envs"), std::string::npos)
      << error_of(range);

  const std::string missing = write("missing.yaml", "ppo:\n  lr: 0.1\n");
  EXPECT_NE(error_of(missing).find("missing.yaml: key 'run.seed' is missing"), std::string::npos) << error_of(missing);

  const std::string task = write("task.yaml", "extends: base-6.yaml\naux:\n  tasks: [cpca_short, nope]\n");
  EXPECT_NE(error_of(task).find("key 'aux.tasks': 'nope' is not one of policy.beliefs"), std::string::npos)
      << error_of(task);

  const std::string loop = write("loop.yaml", "extends: loop.yaml\n");
  EXPECT_NE(error_of(loop).find("extends itself"), std::string::npos) << error_of(loop);
  EXPECT_NE(error_of((dir_ / "absent.yaml").string()).find("no such configuration file"), std::string::npos);
}

TEST_F(ConfigTest, TheEffectiveConfigurationReadsBackTheSame) {
  const TrainConfig a = load_config(kConfigs / "no-aux.yaml");
  const std::string yaml = to_yaml(a);
  const TrainConfig b = config_from_yaml(yaml, "config.yaml");
  EXPECT_EQ(to_yaml(b), yaml);
  EXPECT_FALSE(b.policy.auxiliary_beliefs);
  EXPECT_TRUE(b.aux.tasks.empty());
  EXPECT_EQ(b.ppo.lr, 2.5e-4);
  EXPECT_NE(to_json(b).find("\"lr\":0.00025"), std::string::npos) << to_json(b);
}

// A checkpoint written before a key existed (its effective configuration lacks it) reads back
// with the value that does what the trainer did then; a configuration file must still name it.
TEST_F(ConfigTest, AnEffectiveConfigurationWrittenBeforeLaterKeysGetsTheirEarlierBehaviour) {
  // the first trainer's base-6 (86fd484) lacked the bc, eval and segmenter keys and the warm-up
  std::string yaml = to_yaml(load_config(kConfigs / "base-6.yaml"));
  const YAML::Node root = YAML::Load(yaml);
  YAML::Node old = YAML::Clone(root);
  old.remove("bc");
  old.remove("eval");
  old["run"].remove("segmenter");
  old["ppo"].remove("critic_warmup_frames");
  old["ppo"].remove("actor_ramp_frames");
  old["reward"].remove("distance");
  YAML::Emitter e;
  e << old;
  const TrainConfig c = config_from_yaml(e.c_str(), "old.ckpt");
  EXPECT_FALSE(c.bc.enabled);
  EXPECT_EQ(c.bc.teacher_forcing, 1.0);
  EXPECT_EQ(c.bc.demos, "");
  EXPECT_EQ(c.bc.look_around, 0);     // the plain oracle labels every step
  EXPECT_EQ(c.bc.stop_threshold, 0);  // the policy's own actions sampled
  EXPECT_EQ(c.eval.every_frames, 0);  // there was no evaluation
  EXPECT_FALSE(c.eval.greedy);        // the paper's sampled actions
  EXPECT_EQ(c.eval.episodes, "val");  // the protocol's episodes
  EXPECT_EQ(c.eval.stop_threshold, 0);  // the paper's sampling
  EXPECT_EQ(c.ppo.critic_warmup_frames, 0);
  EXPECT_EQ(c.segmenter, "");
  EXPECT_EQ(c.semantics, "ground_truth");
  EXPECT_EQ(c.reward.distance, 0);  // the paper's reward

  // a key that was always there is still required, and a configuration file gets no default
  YAML::Node cut = YAML::Clone(root);
  cut["ppo"].remove("lr");
  YAML::Emitter e2;
  e2 << cut;
  EXPECT_THROW(config_from_yaml(e2.c_str(), "cut.ckpt"), Error);
  const std::string file = write("old.yaml", e.c_str());
  EXPECT_NE(error_of(file).find("key 'run.segmenter' is missing"), std::string::npos) << error_of(file);
}

// eval.episodes: the protocol's val, or train for a diagnosis; nothing else
TEST_F(ConfigTest, AnEvaluationPlaysValOrTrainEpisodes) {
  EXPECT_EQ(load_config(kConfigs / "base-6.yaml").eval.episodes, "val");
  const std::string train = write("train.yaml", "extends: base-6.yaml\neval:\n  episodes: train\n");
  EXPECT_EQ(load_config(train).eval.episodes, "train");
  const std::string test = write("test.yaml", "extends: base-6.yaml\neval:\n  episodes: test\n");
  EXPECT_NE(error_of(test).find("key 'eval.episodes': 'test' is not one of val, train"), std::string::npos)
      << error_of(test);
}

// eval.stop_threshold: a probability, for sampled actions only
TEST_F(ConfigTest, AStopThresholdIsAProbabilityForSampledActions) {
  EXPECT_EQ(load_config(kConfigs / "base-6.yaml").eval.stop_threshold, 0);
  const std::string ok = write("stop.yaml", "extends: base-6.yaml\neval:\n  stop_threshold: 0.5\n");
  EXPECT_EQ(load_config(ok).eval.stop_threshold, 0.5);
  const std::string over = write("over.yaml", "extends: base-6.yaml\neval:\n  stop_threshold: 1.5\n");
  EXPECT_NE(error_of(over).find("key 'eval.stop_threshold': must be in [0, 1]"), std::string::npos) << error_of(over);
  const std::string greedy =
      write("greedy.yaml", "extends: base-6.yaml\neval:\n  stop_threshold: 0.5\n  greedy: true\n");
  EXPECT_NE(error_of(greedy).find("key 'eval.stop_threshold': a rule for sampled actions"), std::string::npos)
      << error_of(greedy);
}

// run.segmenter belongs to predicted semantics, and predicted semantics need it
TEST_F(ConfigTest, PredictedSemanticsNeedASegmenterAndOnlyThey) {
  const std::string none = write("none.yaml", "extends: base-6.yaml\nrun:\n  semantics: predicted\n");
  EXPECT_NE(error_of(none).find("key 'run.segmenter': predicted semantics need a segmenter checkpoint"),
            std::string::npos)
      << error_of(none);
  const std::string stray = write("stray.yaml", "extends: base-6.yaml\nrun:\n  segmenter: seg.ckpt\n");
  EXPECT_NE(error_of(stray).find("stray.yaml:3: key 'run.segmenter': a segmenter is named but run.semantics is ground_truth"),
            std::string::npos)
      << error_of(stray);
  const std::string ok =
      write("ok.yaml", "extends: base-6.yaml\nrun:\n  semantics: predicted\n  segmenter: seg.ckpt\n");
  EXPECT_EQ(error_of(ok), "");
  EXPECT_EQ(load_config(ok).segmenter, "seg.ckpt");
}

// reward.distance (habitat's reward measure, beyond the paper): off in the paper's
// configurations, a non-negative scale, and not on the sparse reward
TEST_F(ConfigTest, TheDistanceRewardIsAScaleOnTheShapedRewardOnly) {
  EXPECT_EQ(load_config(kConfigs / "tether-6.yaml").reward.distance, 0);
  const std::string on = write("on.yaml", "extends: base-6.yaml\nreward:\n  distance: 1.0\n");
  EXPECT_EQ(load_config(on).reward.distance, 1.0);
  const std::string negative = write("negative.yaml", "extends: base-6.yaml\nreward:\n  distance: -1\n");
  EXPECT_NE(error_of(negative).find("negative.yaml:3: key 'reward.distance': must be a non-negative number"),
            std::string::npos)
      << error_of(negative);
  const std::string sparse = write(
      "sparse.yaml", "extends: base-6.yaml\nrun:\n  warm_start: a.ckpt\npolicy:\n  tethered: false\nreward:\n  shaped: false\n  distance: 1.0\n");
  EXPECT_NE(error_of(sparse).find("key 'reward.distance': the sparse reward (reward.shaped: false) pays success only"),
            std::string::npos)
      << error_of(sparse);
}

TEST_F(ConfigTest, LookingAroundLabelsBehaviourCloningsLiveOracleOnly) {
  EXPECT_EQ(load_config(kConfigs / "bc-oracle.yaml").bc.look_around, 0);
  const std::string on = write("look.yaml", "extends: base-6.yaml\nbc:\n  enabled: true\n  look_around: 12\n");
  EXPECT_EQ(load_config(on).bc.look_around, 12);
  const std::string negative = write("look-negative.yaml", "extends: base-6.yaml\nbc:\n  enabled: true\n  look_around: -1\n");
  EXPECT_NE(error_of(negative).find("key 'bc.look_around': must not be negative"), std::string::npos)
      << error_of(negative);
  const std::string ppo = write("look-ppo.yaml", "extends: base-6.yaml\nbc:\n  look_around: 12\n");
  EXPECT_NE(error_of(ppo).find("key 'bc.look_around': labels behaviour cloning's steps: it needs bc.enabled"),
            std::string::npos)
      << error_of(ppo);
  const std::string demos =
      write("look-demos.yaml", "extends: base-6.yaml\nbc:\n  enabled: true\n  look_around: 12\n  demos: d.jsonl\n");
  EXPECT_NE(error_of(demos).find("key 'bc.look_around': recorded demonstrations are labelled by their recorded actions"),
            std::string::npos)
      << error_of(demos);
}

// bc.stop_threshold: a probability, for the policy's own actions in DAgger's rollouts only
TEST_F(ConfigTest, ADaggerStopThresholdIsAProbabilityForThePolicysOwnActions) {
  EXPECT_EQ(load_config(kConfigs / "base-6.yaml").bc.stop_threshold, 0);  // sampled
  const std::string ok =
      write("bc-stop.yaml", "extends: base-6.yaml\nbc:\n  enabled: true\n  teacher_forcing: 0\n  stop_threshold: 0.5\n");
  EXPECT_EQ(load_config(ok).bc.stop_threshold, 0.5);
  const std::string over =
      write("bc-stop-over.yaml", "extends: base-6.yaml\nbc:\n  enabled: true\n  teacher_forcing: 0\n  stop_threshold: 2\n");
  EXPECT_NE(error_of(over).find("key 'bc.stop_threshold': must be in [0, 1]"), std::string::npos) << error_of(over);
  const std::string ppo = write("bc-stop-ppo.yaml", "extends: base-6.yaml\nbc:\n  stop_threshold: 0.5\n");
  EXPECT_NE(error_of(ppo).find("key 'bc.stop_threshold': rules the policy's actions in behaviour cloning's rollouts"),
            std::string::npos)
      << error_of(ppo);
  const std::string forced = write("bc-stop-forced.yaml", "extends: base-6.yaml\nbc:\n  enabled: true\n  stop_threshold: 0.5\n");
  EXPECT_NE(error_of(forced).find("key 'bc.stop_threshold': rules the policy's own actions"), std::string::npos)
      << error_of(forced);
}

// the stages agent/checkpoints/README.md documents are run with these files, each with a warm
// start from the stage before: each still loads
TEST_F(ConfigTest, EveryCheckpointsStageConfigurationLoads) {
  int loaded = 0;
  for (const auto& e : fs::directory_iterator(fs::path(ONAV_SOURCE_DIR) / "agent" / "checkpoints")) {
    if (e.path().extension() != ".yaml") continue;
    std::string error;
    try {
      EXPECT_EQ(load_config(e.path(), "stage-before.ckpt").warm_start, "stage-before.ckpt");
    } catch (const Error& x) {
      error = x.what();
    }
    EXPECT_EQ(error, "") << e.path().filename();
    ++loaded;
  }
  EXPECT_GE(loaded, 14);
}

// a configuration changed in code after it was read (onav-train eval's options) is checked by
// the same rules, each error naming the source and the key, without a file's line
TEST_F(ConfigTest, AConfigurationChangedInCodeIsCheckedByTheFilesRules) {
  TrainConfig c = load_config(kConfigs / "base-6.yaml");
  EXPECT_NO_THROW(check(c, "options"));
  const auto error = [](const TrainConfig& bad) -> std::string {
    try {
      check(bad, "options");
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  c.eval.stop_threshold = 1.5;
  EXPECT_EQ(error(c).rfind("options: key 'eval.stop_threshold': must be in [0, 1]", 0), 0u) << error(c);
  c.eval.stop_threshold = 0.5;
  c.eval.greedy = true;
  EXPECT_EQ(error(c).rfind("options: key 'eval.stop_threshold': a rule for sampled actions", 0), 0u) << error(c);
  c.eval.greedy = false;
  EXPECT_NO_THROW(check(c, "options"));
  c.eval.head = "both";  // a choice among names: its reading's rule
  EXPECT_EQ(error(c).rfind("options: key 'eval.head': 'both' is not one of auto, act, tether", 0), 0u) << error(c);
}

}  // namespace
}  // namespace onav::trainer
