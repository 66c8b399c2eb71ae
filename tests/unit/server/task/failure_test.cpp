#include "server/task/failure.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

namespace onav::task {
namespace {

// A hand-built episode: `steps` steps standing still at the origin (one voxel), no collision,
// goal far and unseen; the metrics follow the trace through finish().
struct Episode {
  std::vector<TraceStep> trace;
  Metrics metrics;

  explicit Episode(int steps) {
    trace.resize(static_cast<size_t>(steps));
    for (int i = 0; i < steps; ++i) {
      TraceStep& s = trace[static_cast<size_t>(i)];
      s.step = i + 1;
      s.action = Action::kTurnLeft;
      s.distance_to_goal = 10;
      s.voxels = 1;
      s.cells = 1;
    }
  }

  // steps [first, last) collide
  Episode& collide(int first, int last) {
    for (int i = first; i < last; ++i) trace[static_cast<size_t>(i)].collided = true;
    return *this;
  }
  // from step i on, the agent stands `dx` metres further along +x
  Episode& move(int i, float dx) {
    for (size_t j = static_cast<size_t>(i); j < trace.size(); ++j) trace[j].position.x() += dx;
    return *this;
  }
  // step i enters a voxel never visited, the next one along +x
  Episode& new_voxel(int i) {
    move(i, 2.5f);
    for (size_t j = static_cast<size_t>(i); j < trace.size(); ++j) ++trace[j].voxels;
    return *this;
  }
  // the episode split evenly over `count` voxels (no loop from 4 voxels on)
  Episode& spread(int count) {
    const int steps = static_cast<int>(trace.size());
    for (int v = 1; v < count; ++v) new_voxel(v * steps / count);
    return *this;
  }
  Episode& sge(int i, float value, float distance = 10) {
    trace[static_cast<size_t>(i)].sge = value;
    trace[static_cast<size_t>(i)].distance_to_goal = distance;
    return *this;
  }
  Episode& stop() {
    trace.back().action = Action::kStop;
    metrics.called_stop = true;
    return *this;
  }

  FailureMode classify(const FailureThresholds& thresholds = {}) {
    metrics.steps = static_cast<int>(trace.size());
    metrics.collisions = 0;
    metrics.max_sge = 0;
    for (const TraceStep& s : trace) {
      metrics.collisions += s.collided ? 1 : 0;
      metrics.max_sge = std::max(metrics.max_sge, s.sge);
    }
    metrics.coverage_voxels = trace.empty() ? 1 : trace.back().voxels;
    if (!trace.empty()) metrics.distance_to_goal = trace.back().distance_to_goal;
    return classify_failure(metrics, trace, thresholds);
  }
};

// the trace of a sequence of actions
std::vector<TraceStep> actions(const std::vector<Action>& list) {
  std::vector<TraceStep> trace(list.size());
  for (size_t i = 0; i < list.size(); ++i) {
    trace[i].step = static_cast<int>(i) + 1;
    trace[i].action = list[i];
  }
  return trace;
}

TEST(FailureTest, Names) {
  EXPECT_EQ(failure_mode_name(FailureMode::kSuccess), "success");
  EXPECT_EQ(failure_mode_name(FailureMode::kPlateau), "plateau");
  EXPECT_EQ(failure_mode_name(FailureMode::kLoop), "loop");
  EXPECT_EQ(failure_mode_name(FailureMode::kDetection), "detection");
  EXPECT_EQ(failure_mode_name(FailureMode::kCommitment), "commitment");
  EXPECT_EQ(failure_mode_name(FailureMode::kLastMile), "last_mile");
  EXPECT_EQ(failure_mode_name(FailureMode::kOpen), "open");
  EXPECT_EQ(failure_mode_name(FailureMode::kQuit), "quit");
  EXPECT_EQ(failure_mode_name(FailureMode::kExplore), "explore");
}

TEST(FailureTest, SuccessWhateverTheTrace) {
  // a trace that is plateau, detection and last mile at once
  Episode e(100);
  e.collide(0, 80).sge(99, 0.05f, 0.05f).stop();
  EXPECT_EQ(e.classify(), FailureMode::kPlateau);
  e.metrics.success = 1;
  EXPECT_EQ(e.classify(), FailureMode::kSuccess);
}

TEST(FailureTest, DefaultsAreExploreAndQuit) {
  EXPECT_EQ(Episode(0).classify(), FailureMode::kQuit);
  EXPECT_EQ(Episode(249).classify(), FailureMode::kQuit);
  EXPECT_EQ(Episode(250).classify(), FailureMode::kExplore);
  // 500 steps in 10 voxels of 50 steps each: expected fraction 0.1, no loop; 10 voxels, not open
  Episode e(500);
  e.spread(10);
  EXPECT_EQ(e.classify(), FailureMode::kExplore);
  EXPECT_EQ(e.metrics.coverage_voxels, 10);
}

TEST(FailureTest, PlateauFromTheStartIsMoreThan50Collisions) {
  // in the start voxel, then the first new voxel at step 61: the stretch before the second
  // new voxel holds all 60 steps
  Episode at50(100);
  at50.collide(0, 50).new_voxel(60).new_voxel(99);
  EXPECT_EQ(at50.classify(), FailureMode::kQuit);
  Episode at51(100);
  at51.collide(0, 51).new_voxel(60).new_voxel(99);
  EXPECT_EQ(at51.classify(), FailureMode::kPlateau);
  // collisions on either side of one new voxel, none on the second: 26 + 25 = 51
  Episode across(100);
  across.collide(0, 26).new_voxel(30).collide(31, 56).new_voxel(60);
  EXPECT_EQ(across.classify(), FailureMode::kPlateau);
}

TEST(FailureTest, PlateauStretchesEndAtTheSecondNewVoxel) {
  // 30 collisions, two new voxels, 30 collisions: no stretch with < 2 new voxels holds 51
  Episode split(100);
  split.collide(0, 30).new_voxel(40).new_voxel(45).collide(50, 80);
  EXPECT_EQ(split.classify(), FailureMode::kQuit);
  // the same with the second new voxel after the collisions: 60 collisions in one stretch
  Episode joined(100);
  joined.collide(0, 30).new_voxel(40).collide(50, 80).new_voxel(90);
  EXPECT_EQ(joined.classify(), FailureMode::kPlateau);
}

TEST(FailureTest, PlateauStretchesExcludeTheirOpeningNewVoxel) {
  // with sliding a step can collide and still enter a new voxel: steps 11 and 12 both enter
  // new voxels, step 11 collides, then 50 collisions; the stretch after step 11 holds step 12
  // and the 50, the one before step 12 only step 11
  Episode e(100);
  e.new_voxel(10).collide(10, 11).new_voxel(11).collide(12, 62);
  EXPECT_EQ(e.classify(), FailureMode::kQuit);
  e.collide(62, 63);
  EXPECT_EQ(e.classify(), FailureMode::kPlateau);
}

TEST(FailureTest, PlateauAnywhereInTheEpisode) {
  // free exploration, then stuck against debris for 51 steps between two new voxels
  Episode later(400);
  for (int v = 1; v <= 10; ++v) later.new_voxel(10 * v);
  later.collide(200, 251).new_voxel(300);
  EXPECT_EQ(later.classify(), FailureMode::kPlateau);
  // stuck until the end of the episode without a second new voxel
  Episode tail(400);
  for (int v = 1; v <= 10; ++v) tail.new_voxel(10 * v);
  tail.new_voxel(300).collide(320, 371);
  EXPECT_EQ(tail.classify(), FailureMode::kPlateau);
  Episode tail50(400);
  for (int v = 1; v <= 10; ++v) tail50.new_voxel(10 * v);
  tail50.new_voxel(300).collide(320, 370);
  EXPECT_EQ(tail50.classify(), FailureMode::kExplore);
}

TEST(FailureTest, PlateauCountsCollisionsNotSteps) {
  // 200 steps without a new voxel but only 50 collisions
  Episode e(200);
  for (int i = 0; i < 200; i += 4) e.collide(i, i + 1);
  EXPECT_EQ(e.classify(), FailureMode::kQuit);
  EXPECT_EQ(e.metrics.collisions, 50);
}

TEST(FailureTest, LoopBoundaries) {
  // one voxel all along: the expected fraction is 1
  EXPECT_EQ(Episode(250).classify(), FailureMode::kExplore);
  EXPECT_EQ(Episode(251).classify(), FailureMode::kLoop);
  // 49 collisions spread out (no plateau) still loop, 50 do not
  Episode c49(300);
  for (int i = 0; i < 49; ++i) c49.collide(6 * i, 6 * i + 1);
  EXPECT_EQ(c49.classify(), FailureMode::kLoop);
  Episode c50(300);
  for (int i = 0; i < 50; ++i) c50.collide(6 * i, 6 * i + 1);
  EXPECT_EQ(c50.classify(), FailureMode::kExplore);
}

TEST(FailureTest, LoopIsTheExpectedFractionOfTheCurrentVoxel) {
  // 300 steps in voxels of 120, 120, 60 steps: (0.4^2 + 0.4^2 + 0.2^2) = 0.36
  Episode e(300);
  e.new_voxel(120).new_voxel(240);
  EXPECT_EQ(e.classify(), FailureMode::kLoop);
  FailureThresholds t;
  t.loop_voxel_fraction = 0.35f;
  EXPECT_EQ(e.classify(t), FailureMode::kLoop);
  t.loop_voxel_fraction = 0.37f;
  EXPECT_EQ(e.classify(t), FailureMode::kExplore);
  // returning to a voxel counts its earlier steps: 100 steps, 100 elsewhere, 100 back
  Episode back(300);
  back.new_voxel(100).move(200, -2.5f);
  // (2/3)^2 + (1/3)^2 = 0.556
  t.loop_voxel_fraction = 0.55f;
  EXPECT_EQ(back.classify(t), FailureMode::kLoop);
  t.loop_voxel_fraction = 0.56f;
  EXPECT_EQ(back.classify(t), FailureMode::kExplore);
}

TEST(FailureTest, LoopVoxelsAreFlooredPositionsOf2_5Metres) {
  FailureThresholds t;
  t.loop_voxel_fraction = 0.75f;  // one voxel: 1; two halves: 0.5
  // -0.1 and 0.1 m are two voxels (floor, not truncation)
  Episode across_zero(300);
  for (int i = 0; i < 300; ++i) {
    across_zero.trace[static_cast<size_t>(i)].position.x() = i < 150 ? -0.1f : 0.1f;
  }
  EXPECT_EQ(across_zero.classify(t), FailureMode::kExplore);
  // 0 and 2.49 m are one voxel, 2.5 m the next
  Episode inside(300);
  for (int i = 0; i < 300; ++i) {
    inside.trace[static_cast<size_t>(i)].position.x() = i < 150 ? 0 : 2.49f;
  }
  EXPECT_EQ(inside.classify(t), FailureMode::kLoop);
  Episode next(300);
  for (int i = 0; i < 300; ++i) {
    next.trace[static_cast<size_t>(i)].position.x() = i < 150 ? 0 : 2.5f;
  }
  EXPECT_EQ(next.classify(t), FailureMode::kExplore);
  // y and z are axes of the voxels too
  Episode up(300);
  for (int i = 150; i < 300; ++i) up.trace[static_cast<size_t>(i)].position.y() = 3;
  EXPECT_EQ(up.classify(t), FailureMode::kExplore);
  Episode along_z(300);
  for (int i = 150; i < 300; ++i) along_z.trace[static_cast<size_t>(i)].position.z() = -3;
  EXPECT_EQ(along_z.classify(t), FailureMode::kExplore);
}

TEST(FailureTest, DetectionBoundaries) {
  const auto with_max_sge = [](float sge) {
    Episode e(100);
    e.sge(50, sge).sge(60, sge / 2);
    return e.classify();
  };
  EXPECT_EQ(with_max_sge(0.019f), FailureMode::kQuit);
  EXPECT_EQ(with_max_sge(0.02f), FailureMode::kDetection);
  EXPECT_EQ(with_max_sge(0.05f), FailureMode::kDetection);
  EXPECT_EQ(with_max_sge(0.1f), FailureMode::kDetection);
  EXPECT_EQ(with_max_sge(0.101f), FailureMode::kQuit);
  // the maximum, not any step: 0.05 once and 0.2 once is no detection
  Episode e(100);
  e.sge(10, 0.05f).sge(90, 0.2f);
  EXPECT_EQ(e.classify(), FailureMode::kQuit);
}

TEST(FailureTest, CommitmentBoundaries) {
  // 300 steps over 10 voxels: explore unless the goal is seen
  const auto seen_at = [](int index, float sge, float distance) {
    Episode e(300);
    e.spread(10).sge(index, sge, distance);
    return e.classify();
  };
  EXPECT_EQ(seen_at(0, 0.2f, 0.5f), FailureMode::kCommitment);
  EXPECT_EQ(seen_at(199, 0.2f, 0.5f), FailureMode::kCommitment);  // step 200
  EXPECT_EQ(seen_at(200, 0.2f, 0.5f), FailureMode::kExplore);     // step 201
  EXPECT_EQ(seen_at(100, 0.1f, 0.5f), FailureMode::kDetection);   // SGE not > 0.1
  EXPECT_EQ(seen_at(100, 0.2f, 1.0f), FailureMode::kExplore);     // distance not < 1
  EXPECT_EQ(seen_at(100, 0.2f, 0.99f), FailureMode::kCommitment);
  // SGE and distance at two different steps are no commitment
  Episode apart(300);
  apart.spread(10).sge(10, 0.2f, 5).sge(20, 0, 0.5f);
  EXPECT_EQ(apart.classify(), FailureMode::kExplore);
  // a shorter commitment window
  FailureThresholds t;
  t.commitment_steps = 100;
  Episode early(300);
  early.spread(10).sge(100, 0.2f, 0.5f);
  EXPECT_EQ(early.classify(), FailureMode::kCommitment);
  EXPECT_EQ(early.classify(t), FailureMode::kExplore);
}

TEST(FailureTest, LastMileBoundaries) {
  const auto stopped = [](float sge, float distance, bool called_stop) {
    Episode e(100);
    e.sge(99, sge, distance);
    if (called_stop) e.stop();
    return e.classify();
  };
  // SGE below detection's band, so that only last mile applies
  EXPECT_EQ(stopped(0.01f, 0.5f, true), FailureMode::kLastMile);
  EXPECT_EQ(stopped(0.01f, 0.5f, false), FailureMode::kQuit);
  EXPECT_EQ(stopped(0, 0.5f, true), FailureMode::kQuit);
  EXPECT_EQ(stopped(0.01f, 1.0f, true), FailureMode::kQuit);
  EXPECT_EQ(stopped(0.01f, 0.99f, true), FailureMode::kLastMile);
  // the last step counts, not an earlier one
  Episode earlier(100);
  earlier.sge(98, 0.01f, 0.5f).stop();
  EXPECT_EQ(earlier.classify(), FailureMode::kQuit);
  // a large SGE after the commitment window
  Episode late(300);
  for (int v = 1; v <= 10; ++v) late.new_voxel(25 * v);
  late.sge(299, 0.5f, 0.3f).stop();
  EXPECT_EQ(late.classify(), FailureMode::kLastMile);
}

TEST(FailureTest, OpenBoundaries) {
  const auto open = [](int new_voxels, int collisions) {
    Episode e(200);
    for (int v = 1; v <= new_voxels; ++v) e.new_voxel(10 * v);
    for (int i = 0; i < collisions; ++i) e.collide(10 * i + 5, 10 * i + 6);
    return e.classify();
  };
  EXPECT_EQ(open(10, 0), FailureMode::kOpen);   // 11 voxels with the start
  EXPECT_EQ(open(9, 0), FailureMode::kQuit);    // 10 voxels
  EXPECT_EQ(open(10, 9), FailureMode::kOpen);
  EXPECT_EQ(open(10, 10), FailureMode::kQuit);
}

TEST(FailureTest, PriorityFollowsTheTable) {
  // one short stopped episode where detection, last mile, open and quit all hold; relaxing
  // each rule's threshold in turn uncovers the next one
  Episode e(100);
  for (int v = 1; v <= 12; ++v) e.new_voxel(5 * v);
  e.sge(99, 0.05f, 0.5f).stop();
  FailureThresholds t;
  EXPECT_EQ(e.classify(t), FailureMode::kDetection);
  t.detection_min_sge = 0.06f;
  EXPECT_EQ(e.classify(t), FailureMode::kLastMile);
  t.last_mile_distance = 0.4f;
  EXPECT_EQ(e.classify(t), FailureMode::kOpen);
  t.open_min_voxels = 13;
  EXPECT_EQ(e.classify(t), FailureMode::kQuit);
  t.quit_max_steps = 100;
  EXPECT_EQ(e.classify(t), FailureMode::kExplore);

  // plateau before detection, last mile and quit
  Episode p(100);
  p.collide(0, 60).sge(99, 0.05f, 0.5f).stop();
  EXPECT_EQ(p.classify(), FailureMode::kPlateau);

  // loop before detection and last mile
  Episode l(300);
  l.sge(299, 0.05f, 0.5f).stop();
  EXPECT_EQ(l.classify(), FailureMode::kLoop);

  // commitment before last mile and open
  Episode c(150);
  for (int v = 1; v <= 12; ++v) c.new_voxel(5 * v);
  c.sge(100, 0.3f, 0.5f).sge(149, 0.3f, 0.5f).stop();
  EXPECT_EQ(c.classify(), FailureMode::kCommitment);

  // last mile before open
  Episode m(150);
  for (int v = 1; v <= 12; ++v) m.new_voxel(5 * v);
  m.sge(149, 0.01f, 0.5f).stop();
  EXPECT_EQ(m.classify(), FailureMode::kLastMile);

  // thresholds are the ones passed: plateau at 30 collisions
  Episode q(100);
  q.collide(0, 31);
  FailureThresholds low;
  low.plateau_collisions = 30;
  EXPECT_EQ(q.classify(), FailureMode::kQuit);
  EXPECT_EQ(q.classify(low), FailureMode::kPlateau);
}

TEST(FailureDeathTest, TraceMustMatchTheMetrics) {
  Episode e(10);
  e.metrics.steps = 11;
  EXPECT_DEATH(classify_failure(e.metrics, e.trace), "metrics");
}

TEST(ActionEntropyTest, ConstantWindowIsZero) {
  const std::vector<TraceStep> trace = actions(std::vector<Action>(20, Action::kMoveForward));
  const std::vector<float> h = rolling_action_entropy(trace);
  ASSERT_EQ(h.size(), 11u);
  for (float v : h) EXPECT_EQ(v, 0.0f);
  EXPECT_EQ(mean_action_entropy(trace), 0.0f);
}

TEST(ActionEntropyTest, EquallyFrequentActionsAreLogK) {
  using A = Action;
  const std::vector<TraceStep> six = actions({A::kStop, A::kMoveForward, A::kTurnLeft,
                                              A::kTurnRight, A::kLookUp, A::kLookDown});
  const std::vector<float> h6 = rolling_action_entropy(six, 6);
  ASSERT_EQ(h6.size(), 1u);
  EXPECT_NEAR(h6[0], std::log(6.0), 1e-6);
  // 10 steps, 5 each of two actions
  const std::vector<TraceStep> two =
      actions({A::kMoveForward, A::kTurnLeft, A::kMoveForward, A::kTurnLeft, A::kMoveForward,
               A::kTurnLeft, A::kMoveForward, A::kTurnLeft, A::kMoveForward, A::kTurnLeft});
  const std::vector<float> h2 = rolling_action_entropy(two);
  ASSERT_EQ(h2.size(), 1u);
  EXPECT_NEAR(h2[0], std::log(2.0), 1e-6);
  // 12 steps, 3 each of four actions, in a window of 12
  std::vector<A> four;
  for (int i = 0; i < 12; ++i) four.push_back(static_cast<A>(1 + i % 4));
  const std::vector<float> h4 = rolling_action_entropy(actions(four), 12);
  ASSERT_EQ(h4.size(), 1u);
  EXPECT_NEAR(h4[0], std::log(4.0), 1e-6);
}

TEST(ActionEntropyTest, OneValuePerWindowStart) {
  using A = Action;
  // windows of 2 over F F F L L: {F F} {F F} {F L} {L L}
  const std::vector<TraceStep> trace =
      actions({A::kMoveForward, A::kMoveForward, A::kMoveForward, A::kTurnLeft, A::kTurnLeft});
  const std::vector<float> h = rolling_action_entropy(trace, 2);
  ASSERT_EQ(h.size(), 4u);
  EXPECT_EQ(h[0], 0.0f);
  EXPECT_EQ(h[1], 0.0f);
  EXPECT_NEAR(h[2], std::log(2.0), 1e-6);
  EXPECT_EQ(h[3], 0.0f);
  EXPECT_NEAR(mean_action_entropy(trace, 2), std::log(2.0) / 4, 1e-6);
  // windows of 3: {F F F} {F F L} {F L L}, p = 1/3, 2/3
  const double h12 = -(std::log(1.0 / 3) / 3 + 2 * std::log(2.0 / 3) / 3);
  const std::vector<float> h3 = rolling_action_entropy(trace, 3);
  ASSERT_EQ(h3.size(), 3u);
  EXPECT_EQ(h3[0], 0.0f);
  EXPECT_NEAR(h3[1], h12, 1e-6);
  EXPECT_NEAR(h3[2], h12, 1e-6);
  // a window of 1 is always 0
  for (float v : rolling_action_entropy(trace, 1)) EXPECT_EQ(v, 0.0f);
}

TEST(ActionEntropyTest, WindowLongerThanTheTraceIsEmpty) {
  const std::vector<TraceStep> trace = actions(std::vector<Action>(9, Action::kTurnLeft));
  EXPECT_TRUE(rolling_action_entropy(trace).empty());
  EXPECT_EQ(mean_action_entropy(trace), 0.0f);
  EXPECT_TRUE(rolling_action_entropy({}).empty());
  EXPECT_EQ(rolling_action_entropy(trace, 9).size(), 1u);
}

TEST(ActionEntropyDeathTest, WindowMustBePositive) {
  const std::vector<TraceStep> trace = actions(std::vector<Action>(5, Action::kTurnLeft));
  EXPECT_DEATH(rolling_action_entropy(trace, 0), "window");
}

}  // namespace
}  // namespace onav::task
