#include "server/task/env.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "common/check.h"
#include "common/categories.h"
#include "server/sim/house_generator.h"
#include "server/sim/navmesh.h"
#include "server/sim/shapes.h"

namespace onav::task {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;

// A 10 x 10 m room (floor top at y = 0, walls 2.5 m) with a chair (id 3) at (0, 0, -3).
std::shared_ptr<const sim::Scene> room() {
  sim::SceneData d;
  d.name = "room";
  d.closed_geometry = true;
  d.levels.push_back({0, 2.5f, {}});
  auto add = [&](uint32_t id, int category, const Eigen::AlignedBox3f& box) {
    sim::Mesh m;
    sim::add_box(box, sim::Color3(180, 180, 180), &m);
    d.instances.push_back({id, category, -1, "i" + std::to_string(id), "", {}, 0, -1});
    d.meshes.push_back(std::move(m));
  };
  add(0, onav::mpcat40::kFloor, {Eigen::Vector3f(-5, -0.1f, -5), Eigen::Vector3f(5, 0, 5)});
  add(1, onav::mpcat40::kWall, {Eigen::Vector3f(-5.1f, 0, -5.1f), Eigen::Vector3f(5.1f, 2.5f, -5)});
  add(2, onav::mpcat40::kWall, {Eigen::Vector3f(-5.1f, 0, 5), Eigen::Vector3f(5.1f, 2.5f, 5.1f)});
  add(3, onav::mpcat40::kChair, {Eigen::Vector3f(-0.25f, 0, -3.25f), Eigen::Vector3f(0.25f, 0.9f, -2.75f)});
  add(4, onav::mpcat40::kWall, {Eigen::Vector3f(-5.1f, 0, -5), Eigen::Vector3f(-5, 2.5f, 5)});
  add(5, onav::mpcat40::kWall, {Eigen::Vector3f(5, 0, -5), Eigen::Vector3f(5.1f, 2.5f, 5)});
  return sim::Scene::build(std::move(d));
}

// Where an episode file puts a start over (x, z) of `scene`: the navmesh's point (habitat's
// files, and onav's, hold navmesh points; reset plays them exactly).
Eigen::Vector3f start_on(const sim::Scene& scene, float x, float z) {
  const std::optional<Eigen::Vector3f> p = sim::NavQuery(scene.navmesh()).navmesh_point({x, 0, z});
  ONAV_CHECK(p.has_value());
  return *p;
}

// An episode starting at the origin of room() facing -z, with the given view points, goal: chair.
EpisodeSpec episode(std::vector<Eigen::Vector3f> view_points) {
  static const Eigen::Vector3f origin = start_on(*room(), 0, 0);
  EpisodeSpec e;
  e.start.position = origin;
  e.episode_id = "e";
  e.scene_id = "room";
  e.goal_category = 0;
  e.goal_object_ids = {3};
  e.view_points = std::move(view_points);
  return e;
}

class EnvTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    renderer_ = new sim::Renderer({}, Log::silent());
    scene_ = new std::shared_ptr<const sim::Scene>(room());
  }
  static void TearDownTestSuite() {
    delete scene_;
    delete renderer_;
  }
  static sim::Renderer* renderer_;
  static std::shared_ptr<const sim::Scene>* scene_;
};
sim::Renderer* EnvTest::renderer_ = nullptr;
std::shared_ptr<const sim::Scene>* EnvTest::scene_ = nullptr;

TEST_F(EnvTest, SuccessJustInsideTheDistanceFailureAtIt) {
  for (const auto& [offset, success] : {std::pair{0.099f, 1.0f}, std::pair{0.1f, 0.0f}}) {
    Environment env(config_for(Mode::kChallenge), renderer_);
    env.reset(*scene_, episode({Eigen::Vector3f(offset, 0, -1.0f)}));
    for (int i = 0; i < 4; ++i) env.step(Action::kMoveForward);
    EXPECT_NEAR(env.pose().position.z(), -1.0f, 1e-6f);
    const StepResult r = env.step(Action::kStop);
    EXPECT_TRUE(r.done);
    EXPECT_NEAR(env.metrics().distance_to_goal, offset, 1e-5f);
    EXPECT_EQ(env.metrics().success, success) << "offset " << offset << " distance "
                                              << env.metrics().distance_to_goal;
    EXPECT_EQ(env.metrics().steps, 5);
  }
}

TEST_F(EnvTest, SplWithADetour) {
  Environment env(config_for(Mode::kChallenge), renderer_);
  env.reset(*scene_, episode({Eigen::Vector3f(0, 0, -1.0f)}));
  EXPECT_NEAR(env.metrics().d0, 1.0f, 1e-4f);
  // a quarter turn left, a step, a quarter turn back, four steps, a quarter turn right, a step
  for (int i = 0; i < 3; ++i) env.step(Action::kTurnLeft);
  env.step(Action::kMoveForward);
  for (int i = 0; i < 3; ++i) env.step(Action::kTurnRight);
  for (int i = 0; i < 4; ++i) env.step(Action::kMoveForward);
  for (int i = 0; i < 3; ++i) env.step(Action::kTurnRight);
  env.step(Action::kMoveForward);
  env.step(Action::kStop);
  const Metrics& m = env.metrics();
  EXPECT_EQ(m.success, 1.0f) << m.distance_to_goal;
  EXPECT_NEAR(m.path_length, 1.5f, 1e-4f);
  EXPECT_NEAR(m.spl, 1.0f / 1.5f, 1e-4f);
  EXPECT_NEAR(m.softspl, 1.0f / 1.5f, 1e-4f);
  EXPECT_EQ(m.steps, 16);
  EXPECT_EQ(m.collisions, 0);
}

TEST_F(EnvTest, SoftSplAtATimeoutAndTheStepLimit) {
  Environment env(config_for(Mode::kChallenge), renderer_);
  env.reset(*scene_, episode({Eigen::Vector3f(0, 0, -1.0f)}));
  env.step(Action::kMoveForward);
  env.step(Action::kMoveForward);
  StepResult r;
  int steps = 2;
  while (!r.done) {
    r = env.step(Action::kTurnLeft);
    ++steps;
  }
  EXPECT_EQ(steps, 500);
  const Metrics& m = env.metrics();
  EXPECT_EQ(m.steps, 500);
  EXPECT_FALSE(m.called_stop);
  EXPECT_EQ(m.success, 0.0f);
  EXPECT_EQ(m.spl, 0.0f);
  EXPECT_NEAR(m.distance_to_goal, 0.5f, 1e-4f);
  EXPECT_NEAR(m.softspl, 0.5f, 1e-4f);  // (1 - 0.5 / 1) * 1 / max(1, 0.5)
  EXPECT_THROW(env.step(Action::kStop), Error);
  EXPECT_EQ(env.metrics().steps, 500);
}

TEST_F(EnvTest, StopIsAStep) {
  Environment env(config_for(Mode::kChallenge), renderer_);
  env.reset(*scene_, episode({Eigen::Vector3f(0.05f, 0, 0)}));
  const StepResult r = env.step(Action::kStop);
  EXPECT_TRUE(r.done);
  EXPECT_EQ(env.metrics().steps, 1);
  EXPECT_EQ(env.metrics().success, 1.0f);
  EXPECT_NEAR(env.metrics().spl, 1.0f, 1e-6f);
  EXPECT_EQ(env.trace().size(), 1u);
}

TEST_F(EnvTest, CollisionIntoTheChair) {
  Environment env(config_for(Mode::kChallenge), renderer_);
  env.reset(*scene_, episode({Eigen::Vector3f(2, 0, 0)}));
  int collisions = 0;
  for (int i = 0; i < 14; ++i) collisions += env.step(Action::kMoveForward).collided;
  EXPECT_GT(collisions, 0);
  EXPECT_EQ(env.metrics().collisions, collisions);
  // the body stopped short of the chair's front face at z = -2.75 (radius 0.18 + erosion)
  EXPECT_GT(env.pose().position.z(), -2.75f + 0.18f);
  EXPECT_NEAR(env.metrics().path_length, -env.pose().position.z(), 1e-3f);
}

TEST_F(EnvTest, ActionsOutsideTheSpaceAreRefused) {
  TaskConfig c = config_for(Mode::kChallenge);
  c.rules.num_actions = 4;
  Environment env(c, renderer_);
  env.reset(*scene_, episode({Eigen::Vector3f(0, 0, -1)}));
  EXPECT_THROW(env.step(Action::kLookUp), Error);
  EXPECT_THROW(env.step(static_cast<Action>(-1)), Error);
  EXPECT_EQ(env.metrics().steps, 0);
  EXPECT_FALSE(env.done());
}

TEST_F(EnvTest, TurnsAndTiltsMoveNothing) {
  Environment env(config_for(Mode::kChallenge), renderer_);
  env.reset(*scene_, episode({Eigen::Vector3f(0, 0, -1)}));
  const Eigen::Vector3f p = env.pose().position;
  env.step(Action::kTurnLeft);
  EXPECT_NEAR(env.observe().compass, kPi / 6, 1e-5f);
  env.step(Action::kLookUp);
  env.step(Action::kLookUp);
  EXPECT_NEAR(env.pitch(), kPi / 3, 1e-5f);
  env.step(Action::kLookDown);
  EXPECT_NEAR(env.pitch(), kPi / 6, 1e-5f);
  EXPECT_EQ(env.pose().position, p);
  EXPECT_EQ(env.metrics().path_length, 0.0f);
}

TEST_F(EnvTest, ObservationsFollowTheMode) {
  Environment challenge(config_for(Mode::kChallenge), renderer_);
  challenge.reset(*scene_, episode({Eigen::Vector3f(0, 0, -1)}));
  EXPECT_EQ(challenge.metrics().max_sge, 0.0f) << "reset renders nothing";
  const Observation& o = challenge.observe();
  EXPECT_EQ(o.width, 640);
  EXPECT_EQ(o.height, 480);
  EXPECT_EQ(o.rgb.size(), 640u * 480u * 3u);
  EXPECT_EQ(o.depth.size(), 640u * 480u);
  EXPECT_TRUE(o.semantic.empty());
  EXPECT_EQ(o.gps_size, 2);
  EXPECT_EQ(o.objectgoal, 0);
  for (float d : o.depth) ASSERT_TRUE(d >= 0 && d <= 1);
  // the chair is ahead: the ground truth's SGE sees it even in challenge mode
  EXPECT_GT(challenge.metrics().max_sge, 0.0f);

  Environment train(config_for(Mode::kTrain), renderer_);
  train.reset(*scene_, episode({Eigen::Vector3f(0, 0, -1)}));
  const Observation& t = train.observe();
  EXPECT_EQ(t.width, 320);
  EXPECT_EQ(t.height, 240);
  ASSERT_EQ(t.semantic.size(), 320u * 240u);
  EXPECT_EQ(t.gps_size, 3);
  // the centre column below the horizon is the chair: the camera rides 0.88 m above the
  // navmesh (habitat's agent stands on it, a Recast layer above the floor), so row 140's ray
  // (tan = 20.5 / 120 * 0.75 * tan(39.5 deg) = 0.106 down) meets the 0.9 m chair's face at
  // 2.75 m about 0.3 m below the camera, under the chair's top
  EXPECT_EQ(t.semantic[static_cast<size_t>(140 * 320 + 160)], onav::mpcat40::kChair);
  // planar depth to the chair's face at 2.75 m: (2.75 - 0.5) / 4.5
  EXPECT_NEAR(t.depth[static_cast<size_t>(140 * 320 + 160)], (2.75f - 0.5f) / 4.5f, 0.01f);
}

TEST_F(EnvTest, BadEpisodesAreRefusedByName) {
  Environment env(config_for(Mode::kChallenge), renderer_);
  EpisodeSpec none = episode({});
  none.episode_id = "no-view-points";
  try {
    env.reset(*scene_, none);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no-view-points"), std::string::npos) << e.what();
  }
  EpisodeSpec far = episode({Eigen::Vector3f(50, 0, 50)});
  far.episode_id = "unreachable";
  try {
    env.reset(*scene_, far);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unreachable"), std::string::npos) << e.what();
  }
}

TEST(Sensors, GpsAndCompassAgainstHandComputedPoses) {
  // the start at (1, 0, 2) facing -x (a quarter turn left)
  const sim::AgentPose start{Eigen::Vector3f(1, 0, 2), sim::yaw_rotation(kPi / 2)};
  // one metre forward and half a metre up
  const std::array<float, 3> g2 = gps(start, Eigen::Vector3f(0, 0.5f, 2), false);
  EXPECT_NEAR(g2[0], 1.0f, 1e-6f);   // forward
  EXPECT_NEAR(g2[1], 0.0f, 1e-6f);   // right
  const std::array<float, 3> g3 = gps(start, Eigen::Vector3f(0, 0.5f, 2), true);
  EXPECT_NEAR(g3[0], 0.0f, 1e-6f);
  EXPECT_NEAR(g3[1], 0.5f, 1e-6f);
  EXPECT_NEAR(g3[2], -1.0f, 1e-6f);
  // one metre to the start's right: world -z when facing -x
  const std::array<float, 3> right = gps(start, Eigen::Vector3f(1, 0, 1), false);
  EXPECT_NEAR(right[0], 0.0f, 1e-6f);
  EXPECT_NEAR(right[1], 1.0f, 1e-6f);
  // the paper's agent turns a 2-D reading g into [g1, 0, -g0]: the 3-D reading, height zeroed
  EXPECT_NEAR(g2[1], g3[0], 1e-6f);
  EXPECT_NEAR(-g2[0], g3[2], 1e-6f);
  // compass: positive turned left of the start, negative right, in [-pi, pi]
  EXPECT_NEAR(compass(start, start.rotation), 0.0f, 1e-6f);
  EXPECT_NEAR(compass(start, sim::yaw_rotation(kPi / 2 + kPi / 6)), kPi / 6, 1e-5f);
  EXPECT_NEAR(compass(start, sim::yaw_rotation(kPi / 2 - kPi / 3)), -kPi / 3, 1e-5f);
  EXPECT_NEAR(std::abs(compass(start, sim::yaw_rotation(-kPi / 2))), kPi, 1e-5f);
}

TEST(Sensors, DepthNormalisation) {
  EXPECT_EQ(normalise_depth(0.0f, 0.5f, 5.0f), 0.0f);     // no geometry
  EXPECT_EQ(normalise_depth(0.3f, 0.5f, 5.0f), 0.0f);     // clipped to the minimum
  EXPECT_NEAR(normalise_depth(2.75f, 0.5f, 5.0f), 0.5f, 1e-6f);
  EXPECT_EQ(normalise_depth(7.0f, 0.5f, 5.0f), 1.0f);     // clipped to the maximum
}

TEST(Sensors, SplAndSoftSpl) {
  EXPECT_NEAR(spl(1, 4, 5), 0.8f, 1e-6f);
  EXPECT_NEAR(spl(1, 4, 3), 1.0f, 1e-6f);
  EXPECT_EQ(spl(0, 4, 4), 0.0f);
  EXPECT_NEAR(softspl(1, 4, 5), 0.75f * 0.8f, 1e-6f);
  EXPECT_EQ(softspl(6, 4, 5), 0.0f);
}

TEST(Rules, ModesAndChecks) {
  EXPECT_FALSE(config_for(Mode::kChallenge).sensors.semantics);
  EXPECT_TRUE(config_for(Mode::kGt).sensors.semantics);
  EXPECT_TRUE(config_for(Mode::kTrain).sensors.gps_3d);
  EXPECT_EQ(config_for(Mode::kTrain).sensors.width, 320);
  EXPECT_EQ(mode_from_name("gt"), Mode::kGt);
  EXPECT_EQ(mode_from_name("GT"), std::nullopt);
  TaskConfig bad = config_for(Mode::kChallenge);
  bad.sensors.semantics = true;
  EXPECT_THROW(check(bad), Error);
  bad = config_for(Mode::kChallenge);
  bad.rules.sliding = true;
  EXPECT_THROW(check(bad), Error);
  bad = config_for(Mode::kTrain);
  bad.rules.sliding = true;
  EXPECT_NO_THROW(check(bad));
  // motion and geodesic: habitat's in challenge mode; physics only for training
  EXPECT_EQ(config_for(Mode::kChallenge).rules.motion, Motion::kHabitat);
  EXPECT_EQ(config_for(Mode::kChallenge).rules.geodesic, Geodesic::kHabitat);
  EXPECT_EQ(config_for(Mode::kGt).rules.geodesic, Geodesic::kHabitat);
  EXPECT_EQ(config_for(Mode::kTrain).rules.motion, Motion::kHabitat);
  EXPECT_EQ(config_for(Mode::kTrain).rules.geodesic, Geodesic::kExact);
  for (const Mode mode : {Mode::kChallenge, Mode::kGt}) {
    TaskConfig physics = config_for(mode);
    physics.rules.motion = Motion::kPhysics;
    EXPECT_THROW(check(physics), Error) << mode_name(mode);
  }
  TaskConfig exact = config_for(Mode::kChallenge);
  exact.rules.geodesic = Geodesic::kExact;
  EXPECT_THROW(check(exact), Error);
  exact.mode = Mode::kGt;
  EXPECT_NO_THROW(check(exact));
  TaskConfig physics = config_for(Mode::kTrain);
  physics.rules.motion = Motion::kPhysics;
  EXPECT_NO_THROW(check(physics));
  EXPECT_EQ(parse_motion("physics"), Motion::kPhysics);
  EXPECT_EQ(parse_geodesic("exact"), Geodesic::kExact);
  EXPECT_EQ(motion_name(Motion::kHabitat), "habitat");
  EXPECT_EQ(geodesic_name(Geodesic::kExact), "exact");
  EXPECT_THROW(parse_geodesic("better"), Error);
  bad.rules.num_actions = 5;
  EXPECT_THROW(check(bad), Error);
}

// A floor at y = 0 over [-5, 1.1] x [-5, 5] and a wall whose face is at x = 1.025, with a navmesh built
// for an agent of radius 0.05 m (the body keeps the challenge's 0.18 m): walkable columns end
// at x = 1.0 (the face lies inside the column [1.0, 1.05]) and erosion by ceil(0.05 / 0.05) = 1
// column puts the navmesh edge at x = 0.95, 0.075 m from the wall. The body's cylinder
// touches the wall once its axis passes x = 1.025 - 0.18 = 0.845. That is how a real scene's
// navmesh lets habitat's agent pass closer to geometry than its body allows (Recast's chamfer
// erosion and simplified contours near corners and thin posts).
std::shared_ptr<const sim::Scene> wall_scene() {
  sim::SceneData d;
  d.name = "wall";
  d.closed_geometry = true;
  d.levels.push_back({0, 2.5f, {}});
  sim::Mesh floor, wall;
  // the floor ends under the wall: a floor through the hollow box would make a walkable
  // island inside it, and a step's end inside the wall would snap there (and stay put)
  sim::add_horizontal_quad(-5, -5, 1.1f, 5, 0, true, sim::Color3(180, 180, 180), &floor);
  sim::add_box({Eigen::Vector3f(1.025f, 0, -5), Eigen::Vector3f(1.3f, 2, 5)},
               sim::Color3(180, 180, 180), &wall);
  d.instances.push_back({0, onav::mpcat40::kFloor, -1, "floor", "", {}, 0, -1});
  d.instances.push_back({1, onav::mpcat40::kWall, -1, "wall", "", {}, 0, -1});
  d.meshes = {std::move(floor), std::move(wall)};
  sim::NavMeshParams params;
  params.agent_radius = 0.05f;
  return sim::Scene::build(std::move(d), params);
}

// an episode on wall_scene() from (x, 0) facing along `yaw` (-pi/2: +x)
EpisodeSpec wall_episode(const sim::Scene& scene, float x, float yaw) {
  EpisodeSpec e = episode({Eigen::Vector3f(-2, 0, 0)});
  e.scene_id = "wall";
  e.start.position = start_on(scene, x, 0);
  e.start.rotation = sim::yaw_rotation(yaw);
  return e;
}

TEST_F(EnvTest, HabitatMotionReachesANavmeshEdgeThePhysicsBodyCannot) {
  const auto scene = wall_scene();
  sim::NavQuery nav(scene->navmesh());
  constexpr float kNavY = 0.2f;  // Recast's layer over the floor: habitat's agent stands there

  // habitat: 0.4 -> 0.65 -> 0.9 -> 0.95 (the boundary edge, collided) -> 0.95 (collided); the
  // body intersects the wall from x = 0.9 on
  Environment habitat(config_for(Mode::kChallenge), renderer_);
  habitat.reset(scene, wall_episode(*scene, 0.4f, -kPi / 2));
  EXPECT_NEAR(habitat.pose().position.y(), kNavY, 1e-5f);
  const float xs[] = {0.65f, 0.9f, 0.95f, 0.95f};
  const bool collided[] = {false, false, true, true};
  const bool intersects[] = {false, true, true, true};
  for (int i = 0; i < 4; ++i) {
    const StepResult r = habitat.step(Action::kMoveForward);
    const Eigen::Vector3f p = habitat.pose().position;
    EXPECT_NEAR(p.x(), xs[i], 1e-4f) << "step " << i + 1;
    EXPECT_NEAR(p.z(), 0.0f, 1e-5f);
    // the navmesh polygon's height, no offset
    EXPECT_NEAR(p.y(), kNavY, 1e-5f);
    EXPECT_NEAR(p.y(), nav.navmesh_point(p)->y(), 1e-6f);
    EXPECT_EQ(r.collided, collided[i]) << "step " << i + 1;
    EXPECT_EQ(habitat.trace().back().intersects, intersects[i]) << "step " << i + 1;
  }
  EXPECT_EQ(habitat.metrics().body_intersections, 3);
  EXPECT_EQ(habitat.metrics().collisions, 2);
  // the camera rides 0.88 m above the navmesh
  EXPECT_NEAR(sim::camera_pose(habitat.pose(), 0).translation().y(), kNavY + 0.88f, 1e-5f);

  // physics: the body stops where the cylinder meets the wall (within the 1 mm bisection),
  // never at the navmesh's edge; it stands on the floor and never intersects
  TaskConfig c = config_for(Mode::kTrain);
  c.rules.motion = Motion::kPhysics;
  Environment physics(c, renderer_);
  physics.reset(scene, wall_episode(*scene, 0.4f, -kPi / 2));
  EXPECT_EQ(physics.pose().position.y(), 0.0f);
  for (int i = 0; i < 4; ++i) physics.step(Action::kMoveForward);
  EXPECT_NEAR(physics.pose().position.x(), 0.845f, 2e-3f);
  EXPECT_LT(physics.pose().position.x(), 0.9f);
  EXPECT_EQ(physics.pose().position.y(), 0.0f);
  EXPECT_EQ(physics.metrics().body_intersections, 0);
  for (const TraceStep& t : physics.trace()) EXPECT_FALSE(t.intersects);
}

// Under habitat's motion the agent starts at the file's point exactly, as habitat placed it;
// under physics on the surface under it. A start far from the navmesh's point there is an
// anomaly (still played); one nowhere near the navmesh cannot be played.
TEST_F(EnvTest, ResetPlaysTheFilesStartExactly) {
  Environment env(config_for(Mode::kChallenge), renderer_);
  EpisodeSpec e = episode({Eigen::Vector3f(0, 0, -1.0f)});
  e.start.position += Eigen::Vector3f(0.0123f, 0, -0.0045f);  // not a point onav would pick
  env.reset(*scene_, e);
  EXPECT_EQ(env.pose().position, e.start.position);
  EXPECT_EQ(env.episode().start.position, e.start.position);
  EXPECT_EQ(env.metrics().anomalies, 0);
  EXPECT_NEAR(sim::camera_pose(env.pose(), 0).translation().y(), e.start.position.y() + 0.88f, 1e-6f);
  // 0.3 m above the navmesh: played from there, counted
  EpisodeSpec high = e;
  high.start.position.y() += 0.3f;
  env.reset(*scene_, high);
  EXPECT_EQ(env.pose().position, high.start.position);
  EXPECT_EQ(env.metrics().anomalies, 1);
  // physics stands on the floor (y = 0) under the start
  TaskConfig c = config_for(Mode::kTrain);
  c.rules.motion = Motion::kPhysics;
  Environment physics(c, renderer_);
  physics.reset(*scene_, e);
  EXPECT_NEAR(physics.pose().position.y(), 0.0f, 1e-5f);
  EXPECT_NEAR(physics.pose().position.x(), e.start.position.x(), 1e-5f);
  // nowhere near the navmesh
  EpisodeSpec off = e;
  off.start.position = Eigen::Vector3f(20, 0, 20);
  EXPECT_THROW(env.reset(*scene_, off), Error);
  EXPECT_TRUE(env.done());
}

TEST_F(EnvTest, AStartTheBodyOverlapsStillMoves) {
  // from x = 0.9, inside the wall's reach, facing -x: under physics the navmesh alone moves
  // the body out (it was frozen for 500 steps before); habitat motion never tests the body
  const auto scene = wall_scene();
  for (const Motion motion : {Motion::kPhysics, Motion::kHabitat}) {
    TaskConfig c = config_for(Mode::kTrain);
    c.rules.motion = motion;
    Environment env(c, renderer_);
    env.reset(scene, wall_episode(*scene, 0.9f, kPi / 2));
    const StepResult r = env.step(Action::kMoveForward);
    EXPECT_NEAR(env.pose().position.x(), 0.65f, 1e-4f) << motion_name(motion);
    EXPECT_FALSE(r.collided);
    EXPECT_FALSE(env.trace().back().intersects);
    env.step(Action::kMoveForward);
    EXPECT_NEAR(env.pose().position.x(), 0.4f, 1e-4f) << motion_name(motion);
  }
}

// A floor (y = 0, x < 1), a ramp rising 0.5 m over x = 1 .. 3 (14 degrees), a landing at 0.5 m
// (x = 3 .. 4.5) and a 0.15 m step up to a second landing (x = 4.5 .. 6), all 4 m wide in z.
std::shared_ptr<const sim::Scene> ramp_scene() {
  sim::SceneData d;
  d.name = "ramp";
  d.closed_geometry = false;
  d.levels.push_back({0, 2.5f, {}});
  sim::Mesh floor, ramp, landing, step;
  sim::add_horizontal_quad(-3, -2, 1, 2, 0, true, sim::Color3(180, 180, 180), &floor);
  // the ramp's quad, counter-clockwise seen from above (as add_horizontal_quad's "up")
  const Eigen::Vector3f a(1, 0, 2), b(3, 0.5f, 2), c(3, 0.5f, -2), e(1, 0, -2);
  const Eigen::Vector3f n = (b - a).cross(c - a).normalized();
  for (const Eigen::Vector3f& v : {a, b, c, e}) {
    ramp.positions.push_back(v);
    ramp.normals.push_back(n);
    ramp.colors.push_back(sim::Color3(150, 150, 150));
  }
  ramp.indices = {0, 1, 2, 0, 2, 3};
  sim::add_box({Eigen::Vector3f(3, 0, -2), Eigen::Vector3f(4.5f, 0.5f, 2)}, sim::Color3(170, 170, 170), &landing);
  sim::add_box({Eigen::Vector3f(4.5f, 0, -2), Eigen::Vector3f(6, 0.65f, 2)}, sim::Color3(160, 160, 160), &step);
  d.instances.push_back({0, onav::mpcat40::kFloor, -1, "floor", "", {}, 0, -1});
  d.instances.push_back({1, onav::mpcat40::kStairs, -1, "ramp", "", {}, 0, -1});
  d.instances.push_back({2, onav::mpcat40::kFloor, -1, "landing", "", {}, 0, -1});
  d.instances.push_back({3, onav::mpcat40::kStairs, -1, "step", "", {}, 0, -1});
  d.meshes = {std::move(floor), std::move(ramp), std::move(landing), std::move(step)};
  return sim::Scene::build(std::move(d));
}

// Habitat motion over a floor, a ramp and a step: after the reset and after every move the
// agent stands at Detour's polygon height there (the navmesh point under it), climbing the ramp
// and the step with the navmesh, and the camera rides 0.88 m above that height.
TEST_F(EnvTest, OnAFloorARampAndAStepTheAgentStandsAtTheNavmeshHeight) {
  const auto scene = ramp_scene();
  sim::NavQuery nav(scene->navmesh());
  Environment env(config_for(Mode::kChallenge), renderer_);
  EpisodeSpec e = episode({Eigen::Vector3f(5.5f, 0.65f, 0)});
  e.scene_id = "ramp";
  e.start.position = start_on(*scene, -1, 0);
  e.start.rotation = sim::yaw_rotation(-kPi / 2);  // facing +x
  env.reset(scene, e);
  const auto expect_on_navmesh = [&](const std::string& where) {
    const Eigen::Vector3f p = env.pose().position;
    const std::optional<Eigen::Vector3f> q = nav.navmesh_point(p);
    ASSERT_TRUE(q.has_value()) << where;
    EXPECT_NEAR(p.y(), q->y(), 1e-5f) << where << " at x = " << p.x();
    EXPECT_NEAR(sim::camera_pose(env.pose(), 0).translation().y(), p.y() + 0.88f, 1e-5f) << where;
  };
  expect_on_navmesh("after the reset");
  const float floor_height = env.pose().position.y();
  float last = floor_height, x_on_ramp = 0, y_on_ramp = 0;
  int rising_steps = 0;
  for (int i = 0; i < 26 && env.pose().position.x() < 5.4f; ++i) {
    env.step(Action::kMoveForward);
    const Eigen::Vector3f p = env.pose().position;
    expect_on_navmesh("after move " + std::to_string(i + 1));
    EXPECT_GE(p.y(), last - 1e-4f) << "the agent went down at x = " << p.x();
    rising_steps += p.y() > last + 0.01f;
    if (p.x() > 1.9f && p.x() < 2.1f) x_on_ramp = p.x(), y_on_ramp = p.y();
    last = p.y();
  }
  EXPECT_GT(env.pose().position.x(), 5.2f) << "the agent did not reach the upper landing";
  // up the ramp in several steps and over the step: the geometry's 0.65 m within Recast's
  // vertical voxel (cell height 0.2 m). Detour's polygon height is not the surface's: here one
  // polygon spans the floor and the ramp's foot (0.29 -> 0.39 m over the floor) and one the
  // landing and the step (0.8 m); habitat's agent stands on the polygon height too
  EXPECT_GE(rising_steps, 5);
  EXPECT_NEAR(last - floor_height, 0.65f, 0.2f);
  ASSERT_GT(x_on_ramp, 0);
  EXPECT_NEAR(y_on_ramp - floor_height, 0.25f * (x_on_ramp - 1), 0.2f) << "mid-ramp";
}

TEST(EnvOnAHouse, RandomWalkKeepsItsBooks) {
  const auto scene = sim::Scene::build(sim::generate_house(2));
  sim::Renderer renderer({}, Log::silent());
  sim::NavQuery nav(scene->navmesh());
  std::mt19937_64 rng(3);
  const int island = scene->navmesh().largest_island();
  EpisodeSpec e;
  e.episode_id = "walk";
  e.scene_id = scene->name();
  e.start.position = *nav.random_point(&rng, island);
  e.goal_category = 0;
  for (const sim::Instance& inst : scene->instances()) {
    if (inst.goal_category == 0) {
      if (auto p = nav.snap(inst.bounds.center(), 1.5f, 2.0f)) e.view_points.push_back(*p);
    }
  }
  ASSERT_FALSE(e.view_points.empty());
  TaskConfig c = config_for(Mode::kTrain);
  Environment env(c, &renderer);
  env.reset(scene, e);
  Eigen::Vector3f last = env.pose().position;
  float walked = 0;
  std::uniform_int_distribution<int> action(1, 3);
  for (int i = 0; i < 120; ++i) {
    env.step(static_cast<Action>(action(rng)));
    walked += (env.pose().position - last).norm();
    last = env.pose().position;
    ASSERT_TRUE(nav.is_navigable(last, 0.3f)) << "step " << i;
  }
  EXPECT_NEAR(env.metrics().path_length, walked, 1e-3f);
  EXPECT_EQ(env.trace().size(), 120u);
  EXPECT_GE(env.metrics().coverage_cells, env.metrics().coverage_voxels);
  EXPECT_TRUE(std::isfinite(env.metrics().distance_to_goal));
}

}  // namespace
}  // namespace onav::task
