// Tests of server/sim/body.cpp: real ODE collisions against hand-made scenes, with real
// Recast navmeshes (see navmesh_test.cpp for how Recast erodes them).
//
// Floors here span [-5, 5] m, so Recast's 5 cm columns start at x = -5 and have borders at
// every multiple of 5 cm. Walls are placed 2.5 cm off those borders so that which column a
// wall face falls into is not a rounding question.
#include "server/sim/body.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <thread>
#include <vector>

#include "common/check.h"
#include "server/sim/navmesh.h"
#include "server/sim/scene.h"
#include "server/sim/shapes.h"

namespace onav::sim {
namespace {

const Color3 kGrey(128, 128, 128);
constexpr float kStep = 0.25f;  // MOVE_FORWARD
constexpr float kPi = std::numbers::pi_v<float>;
// the floor's height: the body stands on it, not on Recast's navmesh 0.2 m above it
constexpr float kFloorY = 0.0f;

std::shared_ptr<const Scene> make_scene(std::vector<Mesh> meshes, bool closed = true) {
  SceneData data;
  data.name = "body-test";
  data.closed_geometry = closed;
  for (size_t i = 0; i < meshes.size(); ++i) {
    Instance inst;
    inst.id = static_cast<InstanceId>(i);
    data.instances.push_back(inst);
  }
  data.meshes = std::move(meshes);
  return Scene::build(std::move(data));
}

Mesh box_mesh(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  Mesh m;
  add_box(Eigen::AlignedBox3f(lo, hi), kGrey, &m);
  return m;
}

Mesh floor_mesh() {
  Mesh m;
  add_horizontal_quad(-5, -5, 5, 5, 0, true, kGrey, &m);
  return m;
}

// the wall used by several tests: its -x face at x = 1.025, 2 m high, across the floor
Mesh wall_mesh() { return box_mesh({1.025f, 0, -5}, {1.3f, 2, 5}); }

// a pose at (x, y, z) whose -z axis points along yaw (0: -z, -pi/2: +x)
AgentPose pose_at(float x, float y, float z, float yaw) {
  AgentPose pose;
  pose.position = Eigen::Vector3f(x, y, z);
  pose.rotation = yaw_rotation(yaw);
  return pose;
}

TEST(BodyTest, FreeStepMovesExactlyAndDoesNotCollide) {
  const auto scene = make_scene({floor_mesh()});
  BodyWorld world(*scene);
  Body body(world);
  NavQuery nav(scene->navmesh());
  for (bool sliding : {false, true}) {
    const MoveResult r = body.move_forward(pose_at(0, 0, 0, 0), kStep, sliding, nav);
    EXPECT_NEAR(r.moved, kStep, 1e-5f);
    EXPECT_FALSE(r.collided);
    EXPECT_NEAR(r.pose.position.x(), 0.0f, 1e-5f);
    EXPECT_NEAR(r.pose.position.z(), -kStep, 1e-5f);
    EXPECT_EQ(r.pose.position.y(), kFloorY);  // on the floor, exactly
    EXPECT_TRUE(r.pose.rotation.isApprox(yaw_rotation(0)));
  }
  // turned 30 deg left, the step goes that way
  const MoveResult r = body.move_forward(pose_at(0, 0, 0, kPi / 6), kStep, false, nav);
  EXPECT_NEAR(r.pose.position.x(), -kStep * std::sin(kPi / 6), 1e-5f);
  EXPECT_NEAR(r.pose.position.z(), -kStep * std::cos(kPi / 6), 1e-5f);
  EXPECT_FALSE(r.collided);
}

TEST(BodyTest, StepIntoWallStopsAtTheErodedNavmesh) {
  // The wall's face is at x = 1.025, inside the column [1.0, 1.05], so walkable columns end at
  // x = 1.0 and erosion by ceil(0.18 / 0.05) * 0.05 = 0.2 m puts the navmesh edge at x = 0.8.
  // The cylinder (radius 0.18) would touch the wall only at x = 0.845: the navmesh stops the
  // body first, 0.225 m from the face.
  const auto scene = make_scene({floor_mesh(), wall_mesh()});
  BodyWorld world(*scene);
  Body body(world);
  NavQuery nav(scene->navmesh());
  EXPECT_FALSE(body.overlaps({0.84f, kFloorY, 0}));
  EXPECT_TRUE(body.overlaps({0.85f, kFloorY, 0}));

  // from x = 0.6 facing +x: 0.2 m of the 0.25 m step, stopped within the 1 mm bisection
  const MoveResult r = body.move_forward(pose_at(0.6f, 0, 0, -kPi / 2), kStep, false, nav);
  EXPECT_NEAR(r.pose.position.x(), 0.8f, 1.5e-3f);
  EXPECT_NEAR(r.pose.position.z(), 0.0f, 1e-5f);
  EXPECT_NEAR(r.moved, 0.2f, 1.5e-3f);
  EXPECT_TRUE(r.collided);
  EXPECT_TRUE(nav.is_navigable(r.pose.position));

  // another step from there goes nowhere
  const MoveResult again = body.move_forward(r.pose, kStep, false, nav);
  EXPECT_LT(again.moved, 2e-3f);
  EXPECT_TRUE(again.collided);
}

TEST(BodyTest, StartOffTheNavmeshDoesNotMove) {
  const auto scene = make_scene({floor_mesh(), wall_mesh()});
  BodyWorld world(*scene);
  Body body(world);
  NavQuery nav(scene->navmesh());
  const AgentPose inside = pose_at(0.95f, 0, 0, kPi / 2);  // in the eroded margin, facing -x
  const MoveResult r = body.move_forward(inside, kStep, true, nav);
  EXPECT_EQ(r.pose.position, inside.position);
  EXPECT_EQ(r.moved, 0.0f);
  EXPECT_TRUE(r.collided);
}

TEST(BodyTest, OverlapsRespectsStepHeight) {
  // a 0.5 m box and a 0.15 m one (lower than the 0.2 m step height)
  const auto scene = make_scene({floor_mesh(), box_mesh({1, 0, 1}, {2, 0.5f, 2}),
                                 box_mesh({-2, 0, -2}, {-1, 0.15f, -1})});
  BodyWorld world(*scene);
  Body body(world);
  // standing on the floor (y = 0): the cylinder spans y in [0.2, 0.88]
  EXPECT_TRUE(body.overlaps({1.5f, 0, 1.5f}));   // inside the tall box
  EXPECT_TRUE(body.overlaps({0.9f, 0, 1.5f}));   // 0.1 m from its side, radius 0.18
  EXPECT_FALSE(body.overlaps({0.8f, 0, 1.5f}));  // 0.2 m from it
  EXPECT_FALSE(body.overlaps({-1.5f, 0, -1.5f}));  // over the low box: below the cylinder
  EXPECT_FALSE(body.overlaps({0, 0, 0}));
  // raised 0.6 m the cylinder bottom (0.8) clears the tall box too; lowered it meets the low one
  EXPECT_FALSE(body.overlaps({1.5f, 0.6f, 1.5f}));
  EXPECT_TRUE(body.overlaps({-1.5f, -0.1f, -1.5f}));
}

TEST(BodyTest, OpenScansCollideFromBothSides) {
  // one vertical quad at x = 1.025 facing +x, as a scan's wall may be. ODE's cylinder-trimesh
  // collider ignores triangles seen from behind, so closed geometry (boxes) is used as it is
  // and open scans get both windings.
  Mesh wall;
  const float x = 1.025f;
  wall.positions = {{x, 0, -5}, {x, 2, -5}, {x, 2, 5}, {x, 0, 5}};
  wall.indices = {0, 1, 2, 0, 2, 3};
  const auto open = make_scene({floor_mesh(), wall}, /*closed=*/false);
  const auto closed = make_scene({floor_mesh(), wall}, /*closed=*/true);
  BodyWorld open_world(*open), closed_world(*closed);
  Body open_body(open_world), closed_body(closed_world);
  const Eigen::Vector3f front(1.125f, kFloorY, 0), back(0.925f, kFloorY, 0);
  EXPECT_TRUE(open_body.overlaps(front));
  EXPECT_TRUE(open_body.overlaps(back));
  EXPECT_TRUE(closed_body.overlaps(front));
  EXPECT_FALSE(closed_body.overlaps(back));  // the quad's back: only a closed solid's inside
}

TEST(BodyTest, SlidingAlongNavmeshBoundary) {
  // heading 45 deg between +x and -z from x = 0.7: the navmesh edge x = 0.8 (see above) is met
  // after 0.1 / cos 45 = 0.1414 m; the remaining 0.1086 m projected onto the edge is 0.0768 m
  // along -z
  const auto scene = make_scene({floor_mesh(), wall_mesh()});
  BodyWorld world(*scene);
  Body body(world);
  NavQuery nav(scene->navmesh());
  const AgentPose start = pose_at(0.7f, 0, 0, -kPi / 4);
  const float hit = 0.1f / std::cos(kPi / 4);
  const float along = (kStep - hit) * std::cos(kPi / 4);

  const MoveResult off = body.move_forward(start, kStep, false, nav);
  EXPECT_NEAR(off.pose.position.x(), 0.8f, 1.5e-3f);
  EXPECT_NEAR(off.pose.position.z(), -0.1f, 1.5e-3f);
  EXPECT_NEAR(off.moved, hit, 2e-3f);
  EXPECT_TRUE(off.collided);

  const MoveResult on = body.move_forward(start, kStep, true, nav);
  EXPECT_NEAR(on.pose.position.x(), 0.8f, 1.5e-3f);
  EXPECT_NEAR(on.pose.position.z(), -0.1f - along, 3e-3f);
  EXPECT_GT(on.moved, off.moved + 0.05f);
  EXPECT_TRUE(on.collided);  // the displacement is still shorter than 0.25 m
  EXPECT_TRUE(nav.is_navigable(on.pose.position));
}

TEST(BodyTest, SlidingAlongWallContact) {
  // The navmesh here ignores the wall (it is built from the floor alone, as for an obstacle
  // the navmesh does not know), so the cylinder's contact stops the body: at x = 1.025 - 0.18
  // = 0.845, after 0.145 / cos 45 = 0.2051 m from x = 0.7; sliding projects the remaining
  // 0.0449 m onto the wall, 0.0318 m along -z.
  const auto floor_only = make_scene({floor_mesh()});
  const auto scene = make_scene({floor_mesh(), wall_mesh()});
  BodyWorld world(*scene);
  Body body(world);
  NavQuery nav(floor_only->navmesh());
  const AgentPose start = pose_at(0.7f, 0, 0, -kPi / 4);
  const float contact_x = 1.025f - 0.18f;
  const float hit = (contact_x - 0.7f) / std::cos(kPi / 4);
  const float along = (kStep - hit) * std::cos(kPi / 4);

  const MoveResult off = body.move_forward(start, kStep, false, nav);
  EXPECT_NEAR(off.pose.position.x(), contact_x, 1.5e-3f);
  EXPECT_NEAR(off.pose.position.z(), -(contact_x - 0.7f), 1.5e-3f);
  EXPECT_TRUE(off.collided);
  EXPECT_FALSE(body.overlaps(off.pose.position));

  const MoveResult on = body.move_forward(start, kStep, true, nav);
  EXPECT_NEAR(on.pose.position.x(), contact_x, 1.5e-3f);
  EXPECT_NEAR(on.pose.position.z(), -(contact_x - 0.7f) - along, 3e-3f);
  EXPECT_GT(on.moved, off.moved + 0.02f);
  EXPECT_FALSE(body.overlaps(on.pose.position));

  // straight at the wall there is nothing to slide along
  const MoveResult head_on = body.move_forward(pose_at(0.7f, 0, 0, -kPi / 2), kStep, true, nav);
  EXPECT_NEAR(head_on.pose.position.x(), contact_x, 1.5e-3f);
  EXPECT_NEAR(head_on.pose.position.z(), 0.0f, 1e-3f);
}

TEST(BodyTest, FlatFloorAtAnyHeightKeepsItsHeight) {
  // a floor slab whose top (0.137) lies between Recast's 20 cm layers: a walk with turns stays
  // exactly on it
  const float top = 0.137f;
  const auto scene = make_scene({box_mesh({-5, -0.1f, -5}, {5, top, 5})});
  BodyWorld world(*scene);
  Body body(world);
  NavQuery nav(scene->navmesh());
  AgentPose pose = pose_at(-1, top, 0.5f, -kPi / 3);
  for (int i = 0; i < 40; ++i) {
    const MoveResult r = body.move_forward(pose, kStep, i % 2 == 0, nav);
    EXPECT_EQ(r.pose.position.y(), top) << "step " << i;
    pose = r.pose;
    if (i % 5 == 4) pose.rotation = pose.rotation * yaw_rotation(kPi / 2);
  }
}

TEST(BodyTest, StepsUpALowStep) {
  // a 0.1 m floor slab (so the scene starts at y = -0.1) and a 0.15 m step from x = 3: Recast
  // quantizes the floor to -0.1 + 0.2 = 0.1 and the step top to -0.1 + 0.4 = 0.3, one 20 cm
  // layer apart, within the max climb, so they are one navmesh that rises across the step;
  // the cylinder's bottom (0.2 m up) clears the step. The body stands on the floor (0) or on
  // the step (0.15), never on the navmesh's ramp between them.
  const auto scene = make_scene({box_mesh({-5, -0.1f, -2}, {5, 0, 2}),
                                 box_mesh({3, 0, -2}, {5, 0.15f, 2})});
  ASSERT_EQ(scene->navmesh().island_count(), 1);
  BodyWorld world(*scene);
  Body body(world);
  NavQuery nav(scene->navmesh());
  AgentPose pose = pose_at(1.5f, 0, 0, -kPi / 2);
  for (int i = 0; i < 10; ++i) {
    const MoveResult r = body.move_forward(pose, kStep, false, nav);
    EXPECT_FALSE(r.collided) << "step " << i << " at x = " << pose.position.x();
    EXPECT_EQ(r.pose.position.y(), r.pose.position.x() < 3 ? 0.0f : 0.15f)
        << "step " << i << " at x = " << r.pose.position.x();
    pose = r.pose;
  }
  EXPECT_NEAR(pose.position.x(), 4.0f, 1e-4f);  // on the step

  // a 0.35 m step is more than the max climb: the navmesh ends 0.2 m before it
  const auto tall = make_scene({box_mesh({-5, -0.1f, -2}, {5, 0, 2}),
                                box_mesh({3.025f, 0, -2}, {5, 0.35f, 2})});
  BodyWorld tall_world(*tall);
  Body tall_body(tall_world);
  NavQuery tall_nav(tall->navmesh());
  const MoveResult r =
      tall_body.move_forward(pose_at(2.7f, 0, 0, -kPi / 2), kStep, false, tall_nav);
  EXPECT_TRUE(r.collided);
  EXPECT_NEAR(r.pose.position.x(), 2.8f, 1.5e-3f);
}

TEST(BodyTest, ClimbsStairsTreadByTread) {
  // the generated houses' stair: risers of 0.175 m (under the 0.2 m max climb) and treads of
  // 0.28 m, here 8 of them from x = 0 up to a landing at 1.4 m, 1.1 m wide, on a floor slab.
  // Recast's navmesh over it is one ramp up to 0.65 m off the treads; the body stands on the
  // tread under it (not on the ramp, not on the tread below), up and down
  constexpr int kTreads = 8;
  constexpr float kRise = 0.175f, kTread = 0.28f, kTop = kTreads * kRise;
  std::vector<Mesh> meshes = {box_mesh({-5, -0.1f, -2}, {5, 0, 2})};
  for (int i = 0; i < kTreads; ++i) {
    const float x = kTread * static_cast<float>(i);
    const float y = kRise * static_cast<float>(i + 1);
    meshes.push_back(box_mesh({x, 0, -0.55f}, {x + kTread, y, 0.55f}));
  }
  meshes.push_back(box_mesh({kTread * kTreads, 0, -0.55f}, {5, kTop, 0.55f}));
  const auto scene = make_scene(std::move(meshes));
  BodyWorld world(*scene);
  Body body(world);
  NavQuery nav(scene->navmesh());
  auto surface = [&](float x) {
    if (x < 0) return 0.0f;
    if (x >= kTread * kTreads) return kTop;
    return kRise * (std::floor(x / kTread) + 1);
  };

  // up from the floor to the landing, then back down: at every step the tread's height
  AgentPose pose = pose_at(-1.02f, 0, 0, -kPi / 2);
  for (int i = 0; i < 16; ++i) {
    const MoveResult r = body.move_forward(pose, kStep, false, nav);
    EXPECT_FALSE(r.collided) << "up, step " << i << " at x = " << pose.position.x();
    EXPECT_NEAR(r.pose.position.y(), surface(r.pose.position.x()), 1e-5f)
        << "up, step " << i << " at x = " << r.pose.position.x();
    pose = r.pose;
  }
  EXPECT_NEAR(pose.position.x(), 2.98f, 1e-3f);
  EXPECT_EQ(pose.position.y(), kTop);
  pose.rotation = yaw_rotation(kPi / 2);
  for (int i = 0; i < 16; ++i) {
    const MoveResult r = body.move_forward(pose, kStep, false, nav);
    EXPECT_FALSE(r.collided) << "down, step " << i << " at x = " << pose.position.x();
    EXPECT_NEAR(r.pose.position.y(), surface(r.pose.position.x()), 1e-5f)
        << "down, step " << i << " at x = " << r.pose.position.x();
    pose = r.pose;
  }
  EXPECT_NEAR(pose.position.x(), -1.02f, 2e-3f);
  EXPECT_EQ(pose.position.y(), 0.0f);
}

TEST(BodyTest, BodiesInSeveralThreadsAgree) {
  // each thread its own Body and NavQuery over one shared world and navmesh
  const auto scene = make_scene({floor_mesh(), wall_mesh()});
  BodyWorld world(*scene);
  auto walk = [&](std::vector<Eigen::Vector3f>* out) {
    Body body(world);
    NavQuery nav(scene->navmesh());
    AgentPose pose = pose_at(-2, 0, 0.5f, -kPi / 3);
    for (int i = 0; i < 60; ++i) {
      const MoveResult r = body.move_forward(pose, kStep, true, nav);
      pose = r.pose;
      if (i % 7 == 6) pose.rotation = pose.rotation * yaw_rotation(kPi / 6);
      out->push_back(pose.position);
    }
  };
  std::vector<Eigen::Vector3f> reference, a, b;
  walk(&reference);
  std::thread ta(walk, &a), tb(walk, &b);
  ta.join();
  tb.join();
  EXPECT_EQ(a, reference);
  EXPECT_EQ(b, reference);
}

}  // namespace
}  // namespace onav::sim
