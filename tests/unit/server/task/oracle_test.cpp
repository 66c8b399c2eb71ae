// The oracle proves the harness right: on a generated val split it succeeds on every episode
// with mean SPL >= 0.95. An episode where it cannot succeed is a defect of the episode
// generator or the navmesh, never a reason to loosen the rules.
#include "server/task/oracle.h"

#include <unistd.h>

#include <filesystem>

#include <gtest/gtest.h>

#include "common/check.h"
#include "server/sim/scene_loader.h"
#include "server/task/dataset.h"
#include "server/task/episode_generator.h"
#include "server/task/evaluation.h"
#include "server/task/rules.h"

namespace onav::task {
namespace {

namespace fs = std::filesystem;

class OracleTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("onav-oracle-test-" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    renderer_ = new sim::Renderer({}, Log::silent());
    SplitOptions options;
    options.train_scenes = 0;
    options.val_scenes = 2;
    options.test_scenes = 0;
    options.episodes_per_scene = 12;
    options.seed = 11;
    generate_split(*dir_, options, renderer_);
  }
  static void TearDownTestSuite() {
    delete renderer_;
    fs::remove_all(*dir_);
    delete dir_;
  }
  static fs::path* dir_;
  static sim::Renderer* renderer_;
};
fs::path* OracleTest::dir_ = nullptr;
sim::Renderer* OracleTest::renderer_ = nullptr;

// plays one episode with the oracle, rendering nothing (it plans on the navmesh alone)
Metrics play_blind(Environment* env, Agent* oracle, const Dataset& dataset, const Episode& e,
                   sim::SceneCache* cache, const fs::path& scenes) {
  env->reset(cache->get(scene_path(scenes, e)), resolve(dataset, e));
  oracle->reset(session_info(env->config()), EpisodeInfo{e.episode_id, e.scene_id, e.object_category, 0}, {});
  while (!env->done()) env->step(oracle->act({}));
  return env->metrics();
}

TEST_F(OracleTest, SucceedsOnEveryEpisodeOfAGeneratedValSplit) {
  const Dataset val = read_dataset(*dir_ / "objectnav" / "val" / "val.json.gz");
  ASSERT_GE(val.episodes.size(), 20u);
  for (const int actions : {6, 4}) {
    TaskConfig config = config_for(Mode::kChallenge);
    config.rules.num_actions = actions;
    sim::SceneCache cache;
    Environment env(config, renderer_);
    std::unique_ptr<Agent> oracle = make_oracle(&env);
    EXPECT_EQ(oracle->name(), "oracle");
    double success = 0, spl = 0, softspl = 0;
    for (const Episode& e : val.episodes) {
      const Metrics m = play_blind(&env, oracle.get(), val, e, &cache, *dir_ / "scenes");
      EXPECT_EQ(m.success, 1.0f) << e.episode_id << " (" << e.object_category << "): distance "
                                 << m.distance_to_goal << " after " << m.steps << " steps, d0 " << m.d0 << ", "
                                 << m.collisions << " collisions";
      success += m.success;
      spl += m.spl;
      softspl += m.softspl;
    }
    const double n = static_cast<double>(val.episodes.size());
    EXPECT_EQ(success / n, 1.0);
    EXPECT_GE(spl / n, 0.95) << actions << " actions";
    std::printf("oracle, %d actions: %zu episodes, success %.3f, spl %.4f, softspl %.4f\n", actions,
                val.episodes.size(), success / n, spl / n, softspl / n);
  }
}

TEST_F(OracleTest, PlaysTheSameWithOrWithoutObserving) {
  // the stages are independent: rendering changes no pose, metric or decision
  const Dataset val = read_dataset(*dir_ / "objectnav" / "val" / "val.json.gz");
  sim::SceneCache cache;
  Environment env(config_for(Mode::kChallenge), renderer_);
  std::unique_ptr<Agent> oracle = make_oracle(&env);
  for (size_t i = 0; i < 3; ++i) {
    const Episode& e = val.episodes[i];
    const Metrics blind = play_blind(&env, oracle.get(), val, e, &cache, *dir_ / "scenes");
    const std::vector<TraceStep> blind_trace = env.trace();
    env.reset(cache.get(scene_path(*dir_ / "scenes", e)), resolve(val, e));
    oracle->reset(session_info(env.config()), EpisodeInfo{e.episode_id, e.scene_id, e.object_category, 0},
                  env.observe());
    while (!env.done()) {
      env.step(oracle->act(env.observation()));
      env.observe();
    }
    EXPECT_EQ(env.metrics().steps, blind.steps);
    EXPECT_EQ(env.metrics().spl, blind.spl);
    EXPECT_EQ(env.metrics().path_length, blind.path_length);
    ASSERT_EQ(env.trace().size(), blind_trace.size());
    for (size_t k = 0; k < blind_trace.size(); ++k) {
      EXPECT_EQ(env.trace()[k].position, blind_trace[k].position);
      EXPECT_EQ(env.trace()[k].action, blind_trace[k].action);
      EXPECT_EQ(blind_trace[k].sge, 0.0f) << "nothing observed, no SGE";
    }
    EXPECT_GT(env.metrics().max_sge, 0.0f) << e.episode_id << ": observed, the goal is seen";
  }
}

}  // namespace
}  // namespace onav::task
