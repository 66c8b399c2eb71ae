// The baseline agents on synthetic observations (no server): the random one's determinism,
// action space and STOP rate; the forward one's reading of collisions from the gps.
#include "agent/baselines/baselines.h"

#include <gtest/gtest.h>

#include <map>

#include "agent/client/env_client.h"
#include "common/check.h"

namespace onav::agent {
namespace {

client::SessionInfo session(int num_actions) {
  client::SessionInfo s;
  s.num_actions = num_actions;
  return s;
}

client::EpisodeInfo episode(const std::string& id) {
  client::EpisodeInfo e;
  e.episode_id = id;
  e.scene_id = "house.glb";
  return e;
}

TEST(RandomBaseline, IsSeededByTheSeedAndTheEpisode) {
  const client::Observation obs;
  const auto actions = [&](uint64_t seed, const std::string& id) {
    std::unique_ptr<Agent> a = make_random(seed, 0.05f);
    a->reset(session(6), episode(id), obs);
    std::vector<int> out;
    for (int i = 0; i < 200; ++i) out.push_back(static_cast<int>(a->act(obs)));
    return out;
  };
  EXPECT_EQ(actions(1, "a"), actions(1, "a"));
  EXPECT_NE(actions(1, "a"), actions(2, "a"));
  EXPECT_NE(actions(1, "a"), actions(1, "b"));
}

TEST(RandomBaseline, StaysInTheActionSpaceAndStopsAtItsRate) {
  const client::Observation obs;
  for (const int n : {4, 6}) {
    std::unique_ptr<Agent> a = make_random(3, 0.1f);
    a->reset(session(n), episode("e"), obs);
    std::map<int, int> counts;
    const int kSteps = 20000;
    for (int i = 0; i < kSteps; ++i) ++counts[static_cast<int>(a->act(obs))];
    EXPECT_EQ(static_cast<int>(counts.size()), n);
    EXPECT_EQ(counts.begin()->first, 0);
    EXPECT_EQ(counts.rbegin()->first, n - 1);
    EXPECT_NEAR(counts[0] / static_cast<double>(kSteps), 0.1, 0.01);
    // the others uniform
    for (int action = 1; action < n; ++action) {
      EXPECT_NEAR(counts[action] / static_cast<double>(kSteps), 0.9 / (n - 1), 0.02) << action;
    }
  }
}

TEST(ForwardBaseline, TurnsLeftWhenAForwardMoveWasBlocked) {
  std::unique_ptr<Agent> a = make_forward();
  client::Observation obs;
  a->reset(session(4), episode("e"), obs);
  EXPECT_EQ(a->act(obs), Action::kMoveForward);
  obs.gps = {0.25f, 0, 0};    // it moved a whole step
  EXPECT_EQ(a->act(obs), Action::kMoveForward);
  obs.gps = {0.30f, 0, 0};    // it moved 5 cm: blocked
  EXPECT_EQ(a->act(obs), Action::kTurnLeft);
  EXPECT_EQ(a->act(obs), Action::kMoveForward);  // a turn does not move: no collision read from it
  obs.gps = {0.30f, 0.25f, 0};
  EXPECT_EQ(a->act(obs), Action::kMoveForward);
  // 3-D gps (train mode): the horizontal displacement is x and z
  a->reset(session(4), episode("e"), obs);
  obs.gps_size = 3;
  obs.gps = {0, 0, 0};
  a->reset(session(4), episode("f"), obs);
  EXPECT_EQ(a->act(obs), Action::kMoveForward);
  obs.gps = {0, 0.0f, -0.25f};
  EXPECT_EQ(a->act(obs), Action::kMoveForward) << "moved a step along -z";
  obs.gps = {0, 0.5f, -0.26f};
  EXPECT_EQ(a->act(obs), Action::kTurnLeft) << "a change of height is not a move";
  EXPECT_EQ(a->name(), "forward");
}

TEST(Baselines, UnknownNamesAreRefused) {
  EXPECT_EQ(make_baseline("random", 0, 0.01f)->name(), "random");
  EXPECT_EQ(make_baseline("forward", 0, 0.01f)->name(), "forward");
  try {
    make_baseline("oracle", 0, 0.01f);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("random, forward"), std::string::npos);
  }
}

TEST(EnvClient, RefusesCallsBeforeConnect) {
  client::EnvClient env;
  EXPECT_FALSE(env.connected());
  try {
    env.reset();
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not connected"), std::string::npos) << e.what();
  }
  EXPECT_THROW(env.step(Action::kMoveForward), Error);
  env.goodbye();  // nothing to close: a no-op
}

}  // namespace
}  // namespace onav::agent
