// trainer/rewards.cpp: the rewards of a scripted episode, by hand (spec/METHOD.md, "Rewards").
#include "trainer/rewards.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace onav::trainer {
namespace {

TEST(Rewards, AScriptedEpisodeByHand) {
  RewardConfig c;  // floor voxels of 2.5 m, cells of 0.5 m
  EpisodeCoverage cov(c);
  cov.reset({0, 0, 0});  // the reset position: voxel (0, 0, 0), its first visit
  EXPECT_EQ(cov.voxel_visits(), 1);
  EXPECT_EQ(cov.cells(), 1);

  // step 1 stays in the start voxel: v = 2 (the reset visit counts)
  int v = cov.visit({0.25f, 0, 0});
  EXPECT_EQ(v, 2);
  StepReward r = step_reward(c, 1, v, false);
  EXPECT_FLOAT_EQ(r.act, static_cast<float>(-1e-4 + 0.25 * 0.995 * 0.995 / 2));
  EXPECT_FLOAT_EQ(r.tether, 0.0f);

  // step 2 at x = -0.25: floor puts it in voxel (-1, 0, 0), a first visit
  v = cov.visit({-0.25f, 0, 0});
  EXPECT_EQ(v, 1);
  EXPECT_FLOAT_EQ(step_reward(c, 2, v, false).act, static_cast<float>(-1e-4 + 0.25 * std::pow(0.995, 3)));
  EXPECT_EQ(cov.cells(), 2);  // cells 0 and -1 along x

  // step 3 revisits the start voxel: v = 3
  v = cov.visit({0.1f, 0, 0.2f});
  EXPECT_EQ(v, 3);
  EXPECT_FLOAT_EQ(step_reward(c, 3, v, false).act, static_cast<float>(-1e-4 + 0.25 * std::pow(0.995, 4) / 3));

  // step 4: STOP within the success distance, the slack paid too; the tethered head sees 2.5
  v = cov.visit({0.1f, 0, 0.2f});
  r = step_reward(c, 4, v, true);
  EXPECT_FLOAT_EQ(r.act, static_cast<float>(-1e-4 + 0.25 * std::pow(0.995, 5) / 4 + 2.5));
  EXPECT_FLOAT_EQ(r.tether, 2.5f);
  EXPECT_FLOAT_EQ(r.slack, -1e-4f);
  EXPECT_FLOAT_EQ(r.success, 2.5f);
  EXPECT_EQ(cov.cells(), 2);
  EXPECT_EQ(cov.voxels(), 2);

  // height counts: the 3-D voxel above is another one
  EXPECT_EQ(cov.visit({0.1f, 2.6f, 0}), 1);
  EXPECT_EQ(cov.cells(), 3);
}

TEST(Rewards, TruncationMakesTheVoxelsAroundTheOriginTwiceAsWide) {
  RewardConfig c;
  c.rounding = VoxelRounding::kTruncate;
  EpisodeCoverage cov(c);
  cov.reset({0, 0, 0});
  EXPECT_EQ(cov.visit({-0.25f, 0, 0}), 2);  // trunc(-0.1) = 0: still the start voxel
  EXPECT_EQ(cov.visit({-2.4f, 0, 0}), 3);
  EXPECT_EQ(cov.visit({-2.6f, 0, 0}), 1);
}

TEST(Rewards, SparseAndNoExploration) {
  RewardConfig sparse;
  sparse.shaped = false;
  EXPECT_FLOAT_EQ(step_reward(sparse, 3, 1, false).act, 0.0f);
  EXPECT_FLOAT_EQ(step_reward(sparse, 3, 1, true).act, 2.5f);
  RewardConfig no_explore;
  no_explore.exploration = false;
  EXPECT_FLOAT_EQ(step_reward(no_explore, 1, 1, false).act, -1e-4f);
}

// habitat's reward measure (reward.distance): the decrease of distance_to_goal, scaled, on head
// 0 only; nothing where a distance is +inf; never on the sparse reward
TEST(Rewards, TheDistanceTermPaysTheDecreaseOfTheDistanceToTheGoal) {
  RewardConfig c;
  c.exploration = false;
  EXPECT_FLOAT_EQ(step_reward(c, 1, 1, false, 3.0f, 2.75f).distance, 0.0f);  // off by default
  c.distance = 1.0;
  StepReward r = step_reward(c, 1, 1, false, 3.0f, 2.75f);
  EXPECT_FLOAT_EQ(r.distance, 0.25f);
  EXPECT_FLOAT_EQ(r.act, static_cast<float>(-1e-4 + 0.25));
  EXPECT_FLOAT_EQ(r.tether, 0.0f);
  c.distance = 2.0;
  EXPECT_FLOAT_EQ(step_reward(c, 2, 1, false, 2.75f, 3.0f).distance, -0.5f);  // moving away costs
  r = step_reward(c, 3, 1, true, 0.05f, 0.05f);  // STOP: no move, the success only
  EXPECT_FLOAT_EQ(r.distance, 0.0f);
  EXPECT_FLOAT_EQ(r.act, static_cast<float>(-1e-4 + 2.5));
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_FLOAT_EQ(step_reward(c, 4, 1, false, inf, 2.0f).distance, 0.0f);
  EXPECT_FLOAT_EQ(step_reward(c, 4, 1, false, 2.0f, inf).distance, 0.0f);
  c.shaped = false;
  EXPECT_FLOAT_EQ(step_reward(c, 1, 1, false, 3.0f, 2.75f).act, 0.0f);
}

}  // namespace
}  // namespace onav::trainer
