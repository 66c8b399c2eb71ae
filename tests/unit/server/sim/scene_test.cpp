#include "server/sim/scene.h"

#include <gtest/gtest.h>

#include "common/check.h"
#include "common/categories.h"
#include "server/sim/navmesh.h"
#include "server/sim/shapes.h"

namespace onav::sim {
namespace {

// a 4 x 4 m floor (id 10) with a chair-sized box (id 11) on it
SceneData room() {
  SceneData d;
  d.name = "room";
  d.levels.push_back({0, 2.5f, {}});
  Mesh floor, chair;
  add_box(Eigen::AlignedBox3f(Eigen::Vector3f(-2, -0.1f, -2), Eigen::Vector3f(2, 0, 2)), Color3(200, 200, 200), &floor);
  add_box(Eigen::AlignedBox3f(Eigen::Vector3f(0.5f, 0, 0.5f), Eigen::Vector3f(1, 0.9f, 1)), Color3(150, 50, 50), &chair);
  d.instances.push_back({10, mpcat40::kFloor, -1, "floor_10", "floor", {}, 0, -1});
  d.instances.push_back({11, mpcat40::kChair, -1, "chair_11", "armchair", {}, 0, -1});
  d.meshes = {floor, chair};
  return d;
}

TEST(Scene, BuildFillsBoundsCategoriesAndNavmesh) {
  const auto scene = Scene::build(room());
  ASSERT_EQ(scene->instances().size(), 2u);
  const Instance* chair = scene->find(11);
  ASSERT_NE(chair, nullptr);
  EXPECT_EQ(chair->goal_category, 0);  // chair
  EXPECT_TRUE(chair->bounds.min().isApprox(Eigen::Vector3f(0.5f, 0, 0.5f)));
  EXPECT_TRUE(chair->bounds.max().isApprox(Eigen::Vector3f(1, 0.9f, 1)));
  EXPECT_EQ(scene->find(10)->goal_category, -1);
  EXPECT_EQ(scene->mpcat40_of(11), mpcat40::kChair);
  EXPECT_EQ(scene->mpcat40_of(kNoInstance), mpcat40::kVoid);
  EXPECT_EQ(scene->mpcat40_of(12345), mpcat40::kVoid);
  EXPECT_EQ(scene->triangle_count(), 24u);
  EXPECT_EQ(scene->all_indices().size(), 72u);
  EXPECT_GT(scene->navmesh().polygon_count(), 0);
  EXPECT_TRUE(scene->bounds().contains(Eigen::Vector3f(0, 0, 0)));
}

TEST(Scene, RefusesInconsistentData) {
  auto expect_refused = [](SceneData d, const std::string& needle) {
    try {
      Scene::build(std::move(d), {}, "room.glb");
      FAIL() << "accepted data that should be refused (" << needle << ")";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("room.glb"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  SceneData d = room();
  d.meshes[1].indices.push_back(999);
  d.meshes[1].indices.push_back(0);
  d.meshes[1].indices.push_back(1);
  expect_refused(d, "index 999");
  d = room();
  d.instances[1].id = 10;
  expect_refused(d, "appears twice");
  d = room();
  d.instances[1].mpcat40 = 42;
  expect_refused(d, "outside 0..41");
  d = room();
  d.meshes.pop_back();
  expect_refused(d, "2 instances but 1 meshes");
  d = room();
  d.meshes[0].positions[0].x() = std::nanf("");
  expect_refused(d, "not finite");
  d = room();
  d.instances[0].id = kNoInstance;
  expect_refused(d, "reserved");
  d = room();
  d.instances[0].level = 3;
  expect_refused(d, "level 3");
  d = room();
  d.meshes[0].indices.clear();
  d.meshes[1].indices.clear();
  expect_refused(d, "no triangles");

  // render meshes and their textures
  auto with_render_mesh = [] {
    SceneData r = room();
    TexturedMesh m;
    m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 0, 1}};
    m.uvs = {{0, 0}, {1, 0}, {0, 1}};
    m.indices = {0, 1, 2};
    m.texture = 0;
    r.render_meshes.push_back(m);
    r.textures.push_back({2, 1, std::vector<uint8_t>(6, 7)});
    return r;
  };
  EXPECT_NO_THROW(Scene::build(with_render_mesh()));
  d = with_render_mesh();
  d.textures[0].rgb.pop_back();
  expect_refused(d, "texture 0 is 2x1 but holds 5 bytes");
  d = with_render_mesh();
  d.render_meshes[0].texture = 1;
  expect_refused(d, "render mesh 0 names texture 1 but the scene has 1");
  d = with_render_mesh();
  d.render_meshes[0].uvs.pop_back();
  expect_refused(d, "render mesh 0: 2 texture coordinates for 3 vertices");
  d = with_render_mesh();
  d.render_meshes[0].indices[2] = 3;
  expect_refused(d, "render mesh 0: mesh has 3 vertices but index 3");
}

TEST(Scene, TheNavmeshAndTheBodyStandOnTheRenderMeshWhereThereIsOne) {
  // the room's floor is 4 x 4 m; a render mesh of a 10 x 10 m floor replaces it for the
  // navmesh and the triangle soup, not for the instances
  SceneData d = room();
  TexturedMesh big;
  big.positions = {{-5, 0, -5}, {5, 0, -5}, {5, 0, 5}, {-5, 0, 5}};
  big.indices = {0, 2, 1, 0, 3, 2};
  d.render_meshes.push_back(big);
  const auto scene = Scene::build(std::move(d));
  EXPECT_EQ(scene->all_positions().size(), 4u);
  EXPECT_EQ(scene->all_indices().size(), 6u);
  EXPECT_EQ(scene->instances().size(), 2u);
  EXPECT_GT(scene->bounds().max().x(), 4.9f);
}

TEST(Scene, LevelAtPicksTheFloorBelow) {
  SceneData d = room();
  d.levels = {{0, 2.6f, {}}, {2.8f, 5.4f, {}}};
  const auto scene = Scene::build(std::move(d));
  EXPECT_EQ(scene->level_at(0.0f), 0);
  EXPECT_EQ(scene->level_at(2.5f), 1);  // within 0.5 m below the upper floor
  EXPECT_EQ(scene->level_at(3.0f), 1);
  EXPECT_EQ(scene->level_at(-1.0f), 0);
}

}  // namespace
}  // namespace onav::sim
