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

TEST_F(OracleTest, SucceedsOnEveryEpisodeOfAGeneratedValSplit) {
  const Dataset val = read_dataset(*dir_ / "objectnav" / "val" / "val.json.gz");
  ASSERT_GE(val.episodes.size(), 20u);
  for (const int actions : {6, 4}) {
    TaskConfig config = config_for(Mode::kChallenge);
    config.rules.num_actions = actions;
    sim::SceneCache cache;
    std::unique_ptr<InProcessAgent> oracle = make_oracle();
    const std::vector<EpisodeResult> results =
        evaluate(val, *dir_ / "scenes", config, oracle.get(), renderer_, &cache);
    for (const EpisodeResult& r : results) {
      EXPECT_TRUE(r.error.empty()) << r.episode_id << ": " << r.error;
      EXPECT_EQ(r.metrics.success, 1.0f)
          << r.episode_id << " (" << r.category << "): distance " << r.metrics.distance_to_goal
          << " after " << r.metrics.steps << " steps, d0 " << r.metrics.d0 << ", "
          << r.metrics.collisions << " collisions";
    }
    const Summary s = summarise(results);
    EXPECT_EQ(s.episodes, val.episodes.size());
    EXPECT_EQ(s.success.mean, 1.0);
    EXPECT_GE(s.spl.mean, 0.95) << actions << " actions";
    std::printf("oracle, %d actions: %zu episodes, success %.3f, spl %.4f, softspl %.4f\n", actions,
                s.episodes, s.success.mean, s.spl.mean, s.softspl.mean);
  }
}

TEST_F(OracleTest, BaselinesScoreBelowTheOracle) {
  const Dataset val = read_dataset(*dir_ / "objectnav" / "val" / "val.json.gz");
  sim::SceneCache cache;
  EvalOptions options;
  options.max_episodes = 6;
  for (const char* name : {"random", "forward"}) {
    std::unique_ptr<InProcessAgent> agent = make_agent(name, 1);
    const Summary s = summarise(evaluate(val, *dir_ / "scenes", config_for(Mode::kChallenge),
                                         agent.get(), renderer_, &cache, options));
    EXPECT_EQ(s.episodes, 6u);
    EXPECT_LT(s.spl.mean, 0.95) << name;
  }
  EXPECT_THROW(make_agent("clever", 0), Error);
}

}  // namespace
}  // namespace onav::task
