#include "server/sim/house_generator.h"

#include <cmath>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "common/categories.h"
#include "server/sim/navmesh.h"
#include "server/sim/scene.h"

namespace onav::sim {
namespace {

bool same_mesh(const Mesh& a, const Mesh& b) {
  return a.positions == b.positions && a.normals == b.normals && a.colors == b.colors &&
         a.indices == b.indices;
}

TEST(HouseGenerator, SameSeedGivesTheSameHouse) {
  const SceneData a = generate_house(7), b = generate_house(7);
  ASSERT_EQ(a.instances.size(), b.instances.size());
  for (size_t i = 0; i < a.instances.size(); ++i) {
    EXPECT_EQ(a.instances[i].name, b.instances[i].name);
    EXPECT_EQ(a.instances[i].mpcat40, b.instances[i].mpcat40);
    EXPECT_TRUE(same_mesh(a.meshes[i], b.meshes[i])) << "instance " << i;
  }
  EXPECT_EQ(a.rooms.size(), b.rooms.size());
  const SceneData c = generate_house(8);
  EXPECT_NE(a.instances.size() == c.instances.size() && same_mesh(a.meshes.back(), c.meshes.back()), true);
}

TEST(HouseGenerator, NameCarriesTheSeed) { EXPECT_EQ(house_name(42), "onav-house-000042"); }

TEST(HouseGenerator, EveryGoalCategoryAppearsAcrossSeeds) {
  std::set<int> goals;
  for (uint64_t seed = 0; seed < 24; ++seed) {
    for (const Instance& inst : generate_house(seed).instances) {
      const int g = goal_category_of_mpcat40(inst.mpcat40);
      if (g >= 0) goals.insert(g);
    }
  }
  for (int g = 0; g < kNumGoalCategories; ++g) {
    EXPECT_TRUE(goals.count(g)) << "goal category " << goal_category_name(g) << " never generated";
  }
}

TEST(HouseGenerator, RoomTypePriors) {
  // toilets, showers and bathtubs only in bathrooms; beds only in bedrooms
  for (uint64_t seed = 0; seed < 12; ++seed) {
    const SceneData d = generate_house(seed);
    std::map<std::string, int> per_type;
    for (const Instance& inst : d.instances) {
      if (inst.room < 0) continue;
      const std::string& type = d.rooms[static_cast<size_t>(inst.room)].type;
      if (inst.mpcat40 == mpcat40::kToilet || inst.mpcat40 == mpcat40::kShower ||
          inst.mpcat40 == mpcat40::kBathtub) {
        EXPECT_EQ(type, "bathroom") << d.name << " " << inst.name;
      }
      if (inst.mpcat40 == mpcat40::kBed) {
        EXPECT_EQ(type, "bedroom") << d.name << " " << inst.name;
      }
    }
    for (const Room& r : d.rooms) ++per_type[r.type];
    EXPECT_GE(per_type["bathroom"], 1) << d.name;
    EXPECT_GE(per_type["living_room"], 1) << d.name;
  }
}

TEST(HouseGenerator, LowPolyAFewThousandTrianglesPerRoom) {
  for (uint64_t seed = 0; seed < 8; ++seed) {
    const SceneData d = generate_house(seed);
    size_t triangles = 0;
    for (const Mesh& m : d.meshes) triangles += m.triangle_count();
    const double per_room = static_cast<double>(triangles) / static_cast<double>(d.rooms.size());
    EXPECT_LT(per_room, 4000) << d.name;
    EXPECT_GT(per_room, 100) << d.name;
  }
}

TEST(HouseGenerator, SomeSeedsHaveTwoStoreysWithStairs) {
  int two = 0;
  for (uint64_t seed = 0; seed < 16; ++seed) {
    const SceneData d = generate_house(seed);
    if (d.levels.size() != 2) continue;
    ++two;
    int stairs = 0;
    for (const Instance& inst : d.instances) stairs += inst.mpcat40 == mpcat40::kStairs;
    EXPECT_EQ(stairs, 1) << d.name;
  }
  EXPECT_GT(two, 0);
  EXPECT_LT(two, 16);
}

// Every room of every generated house is reachable from every other on the navmesh.
TEST(HouseGenerator, EveryRoomIsReachableFromEveryOther) {
  for (uint64_t seed = 0; seed < 24; ++seed) {
    const std::shared_ptr<const Scene> scene = Scene::build(generate_house(seed));
    NavQuery nav(scene->navmesh());
    // a navigable point on the floor of each room
    std::vector<Eigen::Vector3f> points;
    for (const Room& room : scene->rooms()) {
      const float y = scene->levels()[static_cast<size_t>(room.level)].floor_y;
      std::optional<Eigen::Vector3f> found;
      const Eigen::AlignedBox3f& b = room.bounds;
      for (float x = b.min().x() + 0.35f; x < b.max().x() - 0.35f && !found; x += 0.2f) {
        for (float z = b.min().z() + 0.35f; z < b.max().z() - 0.35f && !found; z += 0.2f) {
          const std::optional<Eigen::Vector3f> p = nav.snap(Eigen::Vector3f(x, y, z), 0.02f, 0.25f);
          if (p && std::abs(p->y() - y) < 0.25f) found = p;
        }
      }
      ASSERT_TRUE(found) << scene->name() << ": room " << points.size() << " (" << room.type
                         << ") has no navigable floor";
      points.push_back(*found);
    }
    for (size_t r = 1; r < points.size(); ++r) {
      const Eigen::Vector3f target[] = {points[r]};
      const float d = nav.geodesic_distance(points[0], target);
      EXPECT_TRUE(std::isfinite(d)) << scene->name() << ": room " << r << " ("
                                    << scene->rooms()[r].type << ") unreachable from room 0 ("
                                    << scene->rooms()[0].type << ")";
    }
  }
}

}  // namespace
}  // namespace onav::sim

namespace onav::sim {
namespace {

// Not just a point per room: nearly all of the floor is one island (furniture tops apart).
TEST(HouseGenerator, TheFloorIsOneIsland) {
  for (uint64_t seed = 0; seed < 12; ++seed) {
    const std::shared_ptr<const Scene> scene = Scene::build(generate_house(seed));
    NavQuery nav(scene->navmesh());
    const int main_island = scene->navmesh().largest_island();
    size_t floor = 0, on_main = 0;
    for (const Room& room : scene->rooms()) {
      const float y = scene->levels()[static_cast<size_t>(room.level)].floor_y;
      const Eigen::AlignedBox3f& b = room.bounds;
      for (float x = b.min().x() + 0.1f; x < b.max().x(); x += 0.2f) {
        for (float z = b.min().z() + 0.1f; z < b.max().z(); z += 0.2f) {
          const Eigen::Vector3f p(x, y, z);
          if (!nav.is_navigable(p, 0.05f)) continue;
          ++floor;
          on_main += nav.island_of(p) == main_island;
        }
      }
    }
    EXPECT_GE(static_cast<double>(on_main), 0.98 * static_cast<double>(floor))
        << scene->name() << ": " << floor - on_main << " of " << floor << " floor samples off the main island";
  }
}

}  // namespace
}  // namespace onav::sim
