// Tests of server/sim/navmesh.cpp on real Recast/Detour builds of hand-made scenes.
//
// How Recast shapes these navmeshes (challenge parameters: 5 cm cells, 20 cm layers, radius
// 0.18 m, max climb 0.2 m): the scene is voxelized in 5 cm columns from its minimum corner.
// Where a floor ends, its outermost column is dropped as a ledge (rcFilterLedgeSpans: the drop
// beside it is deeper than the max climb), and erosion by the agent's radius removes
// ceil(0.18 / 0.05) = 4 more columns: the navmesh ends 5 columns = 0.25 m inside floor edges
// that lie on column borders. Recast quantizes heights up to the next 20 cm layer (a floor at
// y = 0 that is the scene's lowest geometry gets its navmesh at y = 0.2), but every point the
// navmesh returns is put back onto the scene's surface, so these tests see the floors' own
// heights.
#include "server/sim/navmesh.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "common/check.h"
#include "server/sim/house_generator.h"
#include "server/sim/scene.h"
#include "server/sim/shapes.h"

namespace onav::sim {
namespace {

const Color3 kGrey(128, 128, 128);
constexpr float kInf = std::numeric_limits<float>::infinity();

// a scene of one instance per mesh
std::shared_ptr<const Scene> make_scene(std::vector<Mesh> meshes, NavMeshParams params = {}) {
  SceneData data;
  data.name = "navmesh-test";
  for (size_t i = 0; i < meshes.size(); ++i) {
    Instance inst;
    inst.id = static_cast<InstanceId>(i);
    inst.name = "part_" + std::to_string(i);
    data.instances.push_back(inst);
  }
  data.meshes = std::move(meshes);
  return Scene::build(std::move(data), params);
}

Mesh floor_mesh(float x0, float z0, float x1, float z1, float y = 0) {
  Mesh m;
  add_horizontal_quad(x0, z0, x1, z1, y, true, kGrey, &m);
  return m;
}

// bounds of the navmesh triangles of one island (or of all with island < 0)
Eigen::AlignedBox3f island_bounds(const NavMesh& navmesh, int island) {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<int> islands;
  navmesh.triangles(&vertices, &islands);
  Eigen::AlignedBox3f box;
  for (size_t t = 0; t < islands.size(); ++t) {
    if (island >= 0 && islands[t] != island) continue;
    for (size_t k = 0; k < 3; ++k) box.extend(vertices[3 * t + k]);
  }
  return box;
}

// the L corridor: leg 1 x in [0, 2], z in [0, 8]; leg 2 x in [0, 10], z in [8, 10]
std::shared_ptr<const Scene> l_corridor() {
  Mesh m;
  add_horizontal_quad(0, 0, 2, 8, 0, true, kGrey, &m);
  add_horizontal_quad(0, 8, 10, 10, 0, true, kGrey, &m);
  return make_scene({m});
}

// two 4 x 4 m floors 2 m apart
std::shared_ptr<const Scene> two_floors() {
  return make_scene({floor_mesh(0, 0, 4, 4), floor_mesh(6, 0, 10, 4)});
}

TEST(NavMeshTest, EmptyGeometryThrows) {
  EXPECT_THROW(NavMesh::build({}, {}), Error);
  const std::vector<Eigen::Vector3f> positions = {{0, 0, 0}, {1, 0, 0}, {0, 0, 1}};
  EXPECT_THROW(NavMesh::build(positions, {}), Error);
  // an index past the vertices and bad parameters are reported, not crashed on
  const std::vector<uint32_t> bad = {0, 1, 7};
  EXPECT_THROW(NavMesh::build(positions, bad), Error);
  NavMeshParams params;
  params.verts_per_poly = 7;
  const std::vector<uint32_t> tri = {0, 2, 1};
  EXPECT_THROW(NavMesh::build(positions, tri, params), Error);
}

TEST(NavMeshTest, NoWalkableSurfaceGivesNoPolygons) {
  // a lone vertical wall: nothing to stand on
  Mesh wall;
  const uint32_t base = 0;
  wall.positions = {{0, 0, 0}, {4, 0, 0}, {4, 2, 0}, {0, 2, 0}};
  wall.indices = {base, base + 1, base + 2, base, base + 2, base + 3};
  const auto scene = make_scene({wall});
  const NavMesh& navmesh = scene->navmesh();
  EXPECT_EQ(navmesh.polygon_count(), 0);
  EXPECT_EQ(navmesh.island_count(), 0);
  EXPECT_EQ(navmesh.largest_island(), -1);
  std::vector<Eigen::Vector3f> vertices;
  std::vector<int> islands;
  navmesh.triangles(&vertices, &islands);
  EXPECT_TRUE(vertices.empty());

  // every query finds nothing
  NavQuery query(navmesh);
  std::mt19937_64 rng(1);
  EXPECT_FALSE(query.snap({1, 0, 0}).has_value());
  EXPECT_FALSE(query.is_navigable({1, 0, 0}));
  EXPECT_EQ(query.island_of({1, 0, 0}), -1);
  EXPECT_EQ(query.path({1, 0, 0}, {3, 0, 0}).length, kInf);
  const std::vector<Eigen::Vector3f> targets = {{3, 0, 0}};
  EXPECT_EQ(query.geodesic_distance({1, 0, 0}, targets), kInf);
  EXPECT_FALSE(query.random_point(&rng).has_value());
}

TEST(NavMeshTest, FloorIsErodedByLedgeAndRadius) {
  // 4 x 4 m floor: navmesh [0.25, 3.75]^2 (see the top of the file), area 3.5^2
  const auto scene = make_scene({floor_mesh(0, 0, 4, 4)});
  const NavMesh& navmesh = scene->navmesh();
  ASSERT_EQ(navmesh.island_count(), 1);
  EXPECT_EQ(navmesh.largest_island(), 0);
  const Eigen::AlignedBox3f box = island_bounds(navmesh, 0);
  EXPECT_NEAR(box.min().x(), 0.25f, 1e-4f);
  EXPECT_NEAR(box.min().z(), 0.25f, 1e-4f);
  EXPECT_NEAR(box.max().x(), 3.75f, 1e-4f);
  EXPECT_NEAR(box.max().z(), 3.75f, 1e-4f);
  EXPECT_EQ(box.min().y(), 0.0f);  // the floor's height, not Recast's 0.2
  EXPECT_EQ(box.max().y(), 0.0f);
  EXPECT_NEAR(navmesh.island_area(0), 3.5f * 3.5f, 1e-3f);
  EXPECT_FLOAT_EQ(navmesh.params().agent_radius, 0.18f);
}

TEST(NavMeshTest, LCorridorGeodesicMatchesHandComputed) {
  // The inner corner of the L is C = (2, 8). Erosion keeps the navmesh 0.25 m from every floor
  // edge (1 ledge column + 4 columns of radius, see the top), so around C the shortest path
  // wraps a quarter disc of radius e = 0.25 centred on C: a tangent from A to that circle, an
  // arc, and a tangent to B. The path from A (foot of leg 1) to B (leg 2) turns by 40 deg.
  const auto scene = l_corridor();
  NavQuery query(scene->navmesh());
  const Eigen::Vector2d a(0.3, 0.3), b(3.7, 9.7), c(2, 8);
  const double e = 0.25;
  const Eigen::Vector2d ca = a - c, cb = b - c;
  // the arc runs on the walkable side of C: the long way round from CA to CB, less the two
  // angles between each tangent point and its end
  const double between = std::acos(ca.dot(cb) / (ca.norm() * cb.norm()));
  const double wrap = 2 * std::numbers::pi - between - std::acos(e / ca.norm()) -
                      std::acos(e / cb.norm());
  ASSERT_GT(wrap, 0);
  const double expected = std::sqrt(ca.squaredNorm() - e * e) +
                          std::sqrt(cb.squaredNorm() - e * e) + e * wrap;
  // Recast does not erode a perfect arc: its distance field is a 2-3 chamfer on 5 cm cells and
  // contours are simplified within 1.3 cells (6.5 cm), so its corner lies within about
  // delta = 7.5 cm of the arc. Moving the point a path bends around by delta changes the length
  // by at most 2 sin(turn / 2) delta (first order), 5.1 cm for this 40 deg turn.
  const double tolerance = 2 * std::sin(wrap / 2) * 0.075;

  const Eigen::Vector3f from(0.3f, 0, 0.3f), to(3.7f, 0, 9.7f);
  const Path path = query.path(from, to);
  EXPECT_NEAR(path.length, expected, tolerance);
  EXPECT_GT(path.length, (to - from).norm() + 0.1f);  // it did go round the corner
  ASSERT_GE(path.points.size(), 3u);
  EXPECT_NEAR(path.points.front().x(), from.x(), 1e-4f);
  EXPECT_NEAR(path.points.back().z(), to.z(), 1e-4f);
  for (const Eigen::Vector3f& p : path.points) EXPECT_TRUE(query.is_navigable(p)) << p.transpose();
  // geodesic_distance to the single point agrees with the path
  const std::vector<Eigen::Vector3f> targets = {to};
  EXPECT_FLOAT_EQ(query.geodesic_distance(from, targets), path.length);
}

TEST(NavMeshTest, DisconnectedFloorsAreSeparateIslands) {
  const auto scene = two_floors();
  const NavMesh& navmesh = scene->navmesh();
  ASSERT_EQ(navmesh.island_count(), 2);
  EXPECT_NEAR(navmesh.island_area(0), 12.25f, 1e-3f);
  EXPECT_NEAR(navmesh.island_area(1), 12.25f, 1e-3f);
  EXPECT_GE(navmesh.largest_island(), 0);

  NavQuery query(navmesh);
  const Eigen::Vector3f p(2, 0, 2), q(8, 0, 2);
  const int ip = query.island_of(p), iq = query.island_of(q);
  EXPECT_GE(ip, 0);
  EXPECT_GE(iq, 0);
  EXPECT_NE(ip, iq);
  const Path path = query.path(p, q);
  EXPECT_EQ(path.length, kInf);
  EXPECT_TRUE(path.points.empty());
  const std::vector<Eigen::Vector3f> targets = {q};
  EXPECT_EQ(query.geodesic_distance(p, targets), kInf);
  // on the same floor it is the straight line
  EXPECT_NEAR(query.path(p, {3, 0, 3}).length, std::sqrt(2.0f), 1e-4f);
}

TEST(NavMeshTest, GeodesicToSetIsMinOverSingleTargets) {
  // targets in both legs of the L, one on a separate floor, one off every navmesh
  Mesh m;
  add_horizontal_quad(0, 0, 2, 8, 0, true, kGrey, &m);
  add_horizontal_quad(0, 8, 10, 10, 0, true, kGrey, &m);
  add_horizontal_quad(20, 0, 24, 4, 0, true, kGrey, &m);
  const auto scene = make_scene({m});
  NavQuery query(scene->navmesh());
  const Eigen::Vector3f from(1, 0, 1);
  const std::vector<Eigen::Vector3f> targets = {
      {9, 0, 9}, {1, 0, 7}, {5, 0, 9.5f}, {22, 0, 2}, {50, 0, 50}, {1.2f, 0, 8.6f}};
  float best = kInf;
  for (const Eigen::Vector3f& t : targets) {
    best = std::min(best, query.geodesic_distance(from, std::span(&t, 1)));
  }
  EXPECT_NEAR(best, 6.0f, 1e-4f);  // (1, 7) is straight up leg 1
  EXPECT_FLOAT_EQ(query.geodesic_distance(from, targets), best);
  // only the unreachable ones: +inf; none: +inf
  const std::vector<Eigen::Vector3f> unreachable = {{22, 0, 2}, {50, 0, 50}};
  EXPECT_EQ(query.geodesic_distance(from, unreachable), kInf);
  EXPECT_EQ(query.geodesic_distance(from, std::span<const Eigen::Vector3f>()), kInf);
  // targets slightly off the navmesh (inside the eroded margin, or at floor height) are
  // snapped, not reported unreachable
  const std::vector<Eigen::Vector3f> margin = {{0.1f, 0, 5}};
  EXPECT_NEAR(query.geodesic_distance(from, margin), (Eigen::Vector2f(0.25f, 5) -
                                                      Eigen::Vector2f(1, 1)).norm(), 1e-3f);
}

// A goal's view points as the generator lays them: 7 x 7 points 0.15 m apart around each of
// `centres` random navmesh points, those on the navmesh (on the scene's surface)
std::vector<Eigen::Vector3f> dense_targets(const NavQuery& query, int centres, std::mt19937_64* rng) {
  std::vector<Eigen::Vector3f> targets;
  for (int c = 0; c < centres; ++c) {
    const std::optional<Eigen::Vector3f> centre = query.random_point(rng);
    ONAV_CHECK(centre.has_value());
    for (int dx = -3; dx <= 3; ++dx) {
      for (int dz = -3; dz <= 3; ++dz) {
        const Eigen::Vector3f p = *centre + Eigen::Vector3f(0.15f * static_cast<float>(dx), 0, 0.15f * static_cast<float>(dz));
        if (const std::optional<Eigen::Vector3f> s = query.snap(p, 0.05f, 0.5f)) targets.push_back(*s);
      }
    }
  }
  return targets;
}

// On a generated house (two storeys, stairs): a prepared set of dense targets (a goal's view
// points, 7 x 7 at 0.15 m around each of 6 centres) gives exactly the minimum over its targets
// asked one at a time. The prepared query skips points by the string-pulled length's
// 1-Lipschitz bound within a polygon; this shows it skips none that could win.
TEST(NavMeshTest, PreparedDenseTargetsGiveTheMinimumOverSingleTargetsOnAHouse) {
  const std::shared_ptr<const Scene> scene = Scene::build(generate_house(3));
  NavQuery query(scene->navmesh());
  std::mt19937_64 rng(5);
  const std::vector<Eigen::Vector3f> targets = dense_targets(query, 6, &rng);
  ASSERT_GT(targets.size(), 150u);
  const NavGoals goals = query.prepare_goals(targets);
  int finite = 0;
  for (int i = 0; i < 30; ++i) {
    const std::optional<Eigen::Vector3f> from = query.random_point(&rng);
    ASSERT_TRUE(from.has_value());
    float best = kInf;
    for (const Eigen::Vector3f& t : targets) best = std::min(best, query.geodesic_distance(*from, std::span(&t, 1)));
    EXPECT_FLOAT_EQ(query.geodesic_distance(*from, goals), best) << "from " << from->transpose();
    finite += std::isfinite(best) ? 1 : 0;
  }
  EXPECT_GT(finite, 20);
}

TEST(NavMeshTest, SnapAndIsNavigable) {
  const auto scene = make_scene({floor_mesh(0, 0, 4, 4)});
  NavQuery query(scene->navmesh());

  // on the mesh: snap keeps x and z and takes the floor's height (vertical tolerances count
  // from the floor, not from the navmesh 0.2 m above it)
  const std::optional<Eigen::Vector3f> on = query.snap({2, 0, 1.5f});
  ASSERT_TRUE(on.has_value());
  EXPECT_NEAR(on->x(), 2.0f, 1e-5f);
  EXPECT_NEAR(on->z(), 1.5f, 1e-5f);
  EXPECT_EQ(on->y(), 0.0f);
  EXPECT_TRUE(query.is_navigable({2, 0, 1.5f}));
  EXPECT_TRUE(query.is_navigable({2, 0.45f, 1.5f}));   // 0.45 m above the floor
  EXPECT_FALSE(query.is_navigable({2, 0.55f, 1.5f}));  // 0.55 m above it
  EXPECT_TRUE(query.is_navigable({2, 0.55f, 1.5f}, 1.0f));
  EXPECT_FALSE(query.is_navigable({2, -0.55f, 1.5f}));  // below the floor
  EXPECT_TRUE(query.is_navigable({2, -0.45f, 1.5f}));
  EXPECT_FALSE(query.snap({2, 0.3f, 1.5f}, 0.5f, 0.25f).has_value());
  ASSERT_TRUE(query.snap({2, 0.2f, 1.5f}, 0.5f, 0.25f).has_value());
  EXPECT_EQ(query.snap({2, 0.2f, 1.5f}, 0.5f, 0.25f)->y(), 0.0f);

  // in the eroded margin: not navigable; snap goes to the nearest edge point
  EXPECT_FALSE(query.is_navigable({0.1f, 0, 2}));
  EXPECT_FALSE(query.is_navigable({0.248f, 0, 2}));  // 2 mm off: past the 1 mm tolerance
  EXPECT_TRUE(query.is_navigable({0.2495f, 0, 2}));  // 0.5 mm off: within it
  const std::optional<Eigen::Vector3f> edge = query.snap({0.1f, 0, 2});
  ASSERT_TRUE(edge.has_value());
  EXPECT_NEAR(edge->x(), 0.25f, 1e-4f);
  EXPECT_NEAR(edge->z(), 2.0f, 1e-4f);
  EXPECT_TRUE(query.is_navigable(*edge));

  // far away: nothing within the box; a larger box finds it
  EXPECT_FALSE(query.snap({-1, 0, 2}).has_value());
  EXPECT_FALSE(query.is_navigable({-1, 0, 2}));
  EXPECT_EQ(query.island_of({-1, 0, 2}), -1);
  const std::optional<Eigen::Vector3f> far = query.snap({-1, 0, 2}, 1.5f, 1.0f);
  ASSERT_TRUE(far.has_value());
  EXPECT_NEAR(far->x(), 0.25f, 1e-4f);
  EXPECT_FALSE(query.snap({2, 3, 2}).has_value());      // 3 m above
  EXPECT_FALSE(query.snap({2, 1.05f, 2}).has_value());  // 1.05 m above
  EXPECT_TRUE(query.snap({2, 0.95f, 2}).has_value());
}

TEST(NavMeshTest, PointsLieOnTheSurfaceAtAnyHeight) {
  // a floor at y = 0 (the scene's lowest geometry), one at 0.137 (Recast puts its navmesh at
  // the next 20 cm layer, 0.2) and a second storey at 2.8 over that
  const float kFloors[] = {0.0f, 0.137f, 2.8f};
  const auto scene = make_scene({floor_mesh(6, 0, 10, 4, kFloors[0]),
                                 floor_mesh(0, 0, 4, 4, kFloors[1]),
                                 floor_mesh(0, 0, 4, 4, kFloors[2])});
  const NavMesh& navmesh = scene->navmesh();
  ASSERT_EQ(navmesh.island_count(), 3);
  NavQuery query(navmesh);
  auto on_a_floor = [&](const Eigen::Vector3f& p) {
    return std::any_of(std::begin(kFloors), std::end(kFloors),
                       [&](float y) { return std::abs(p.y() - y) < 1e-4f; });
  };

  // snapping a point on each floor gives that floor's height, even with a small vertical box
  const Eigen::Vector2f centres[] = {{8, 2}, {2, 2}, {2, 2}};
  for (int f = 0; f < 3; ++f) {
    const float y = kFloors[f];
    const Eigen::Vector3f p(centres[f].x(), y, centres[f].y());
    for (float vertical : {1.0f, 0.25f, 0.1f}) {
      const std::optional<Eigen::Vector3f> s = query.snap(p, 0.02f, vertical);
      ASSERT_TRUE(s.has_value()) << "floor " << y << ", vertical " << vertical;
      EXPECT_NEAR(s->y(), y, 1e-4f);
      EXPECT_NEAR(s->x(), p.x(), 1e-5f);
      EXPECT_NEAR(s->z(), p.z(), 1e-5f);
      EXPECT_TRUE(query.is_navigable(p, vertical));
    }
    // 0.15 m above or below the floor is outside a 0.1 m box
    EXPECT_FALSE(query.snap(p + Eigen::Vector3f(0, 0.15f, 0), 0.02f, 0.1f).has_value());
    EXPECT_FALSE(query.snap(p - Eigen::Vector3f(0, 0.15f, 0), 0.02f, 0.1f).has_value());
    EXPECT_FALSE(query.is_navigable(p + Eigen::Vector3f(0, 0.15f, 0), 0.1f));
    // from the eroded margin to the navmesh's edge, on the floor
    const std::optional<Eigen::Vector3f> edge =
        query.snap(Eigen::Vector3f(centres[f].x() - 1.9f, y, 1), 0.5f, 0.1f);
    ASSERT_TRUE(edge.has_value());
    EXPECT_NEAR(edge->x(), centres[f].x() - 1.75f, 1e-4f);
    EXPECT_NEAR(edge->y(), y, 1e-4f);
  }
  // the storeys are told apart
  EXPECT_NE(query.island_of({2, kFloors[1], 2}), query.island_of({2, kFloors[2], 2}));

  // random points, path points and the navmesh's triangles lie on the floors
  std::mt19937_64 rng(11);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3f p = *query.random_point(&rng);
    EXPECT_TRUE(on_a_floor(p)) << p.transpose();
    EXPECT_TRUE(query.is_navigable(p, 0.1f)) << p.transpose();
  }
  const Path path = query.path({0.5f, kFloors[1], 0.5f}, {3.5f, kFloors[1], 3.2f});
  ASSERT_GE(path.points.size(), 2u);
  for (const Eigen::Vector3f& p : path.points) EXPECT_NEAR(p.y(), kFloors[1], 1e-4f);
  EXPECT_NEAR(path.length, Eigen::Vector2f(3, 2.7f).norm(), 1e-4f);
  std::vector<Eigen::Vector3f> vertices;
  std::vector<int> islands;
  navmesh.triangles(&vertices, &islands);
  for (const Eigen::Vector3f& v : vertices) EXPECT_TRUE(on_a_floor(v)) << v.transpose();
}

TEST(NavMeshTest, RampPointsLieOnItsPlane) {
  // a ramp rising 1 m over 4 m along x (14 deg), 3 m wide: snapped points follow its plane
  Mesh m;
  m.positions = {{0, 0, 0}, {4, 1, 0}, {4, 1, 3}, {0, 0, 3}};
  m.indices = {0, 3, 2, 0, 2, 1};
  const auto scene = make_scene({m});
  NavQuery query(scene->navmesh());
  for (float x : {0.6f, 1.3f, 2.0f, 2.77f, 3.4f}) {
    const float y = x / 4;
    const std::optional<Eigen::Vector3f> s = query.snap({x, y, 1.5f}, 0.02f, 0.1f);
    ASSERT_TRUE(s.has_value()) << "x = " << x;
    EXPECT_NEAR(s->y(), y, 1e-4f);
  }
  std::mt19937_64 rng(3);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3f p = *query.random_point(&rng);
    EXPECT_NEAR(p.y(), p.x() / 4, 1e-4f) << p.transpose();
  }
}

TEST(NavMeshTest, RandomPointsLieOnTheRequestedIslandAndAreSeeded) {
  const auto scene = two_floors();
  const NavMesh& navmesh = scene->navmesh();
  NavQuery query(navmesh);
  ASSERT_EQ(navmesh.island_count(), 2);

  // restricted to each island: on the navmesh, on that island, inside its bounds
  for (int island = 0; island < 2; ++island) {
    const Eigen::AlignedBox3f box = island_bounds(navmesh, island);
    std::mt19937_64 rng(42);
    for (int i = 0; i < 500; ++i) {
      const std::optional<Eigen::Vector3f> p = query.random_point(&rng, island);
      ASSERT_TRUE(p.has_value());
      EXPECT_TRUE(query.is_navigable(*p)) << p->transpose();
      EXPECT_EQ(query.island_of(*p), island);
      EXPECT_TRUE(box.exteriorDistance(*p) < 1e-4f) << p->transpose();
    }
  }

  // over all: area-weighted, so two equal floors share the points about evenly
  std::mt19937_64 rng(7);
  int on_first = 0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    const std::optional<Eigen::Vector3f> p = query.random_point(&rng);
    ASSERT_TRUE(p.has_value());
    if (query.island_of(*p) == 0) ++on_first;
  }
  EXPECT_NEAR(static_cast<double>(on_first) / n, 0.5, 0.05);  // 4.5 sigma

  // the same seed gives the same points, another seed others
  std::mt19937_64 r1(123), r2(123), r3(124);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3f a = *query.random_point(&r1, 1);
    const Eigen::Vector3f b = *query.random_point(&r2, 1);
    const Eigen::Vector3f c = *query.random_point(&r3, 1);
    EXPECT_EQ(a, b);
    EXPECT_NE(a, c);
  }
}

TEST(NavMeshTest, LargeFloorBuildsInTilesAndPathsCrossThem) {
  // 40 x 40 m = 800 x 800 cells: with 256-cell tiles (12.8 m) that is 4 x 4 tiles
  NavMeshParams tiled;
  tiled.tile_size = 256;
  const auto scene = make_scene({floor_mesh(0, 0, 40, 40)}, tiled);
  const NavMesh& navmesh = scene->navmesh();
  ASSERT_EQ(navmesh.island_count(), 1);
  EXPECT_NEAR(navmesh.island_area(0), 39.5f * 39.5f, 0.05f);

  // polygons end on the tile borders x = 12.8, 25.6, 38.4; one big tile has fewer polygons
  std::vector<Eigen::Vector3f> vertices;
  std::vector<int> islands;
  navmesh.triangles(&vertices, &islands);
  for (float border : {12.8f, 25.6f, 38.4f}) {
    const bool found = std::any_of(vertices.begin(), vertices.end(), [&](const Eigen::Vector3f& v) {
      return std::abs(v.x() - border) < 1e-3f;
    });
    EXPECT_TRUE(found) << "no vertex on the tile border x = " << border;
  }
  // the default, habitat's one tile without a border, has fewer polygons and the same area
  const auto single = make_scene({floor_mesh(0, 0, 40, 40)});
  EXPECT_LT(single->navmesh().polygon_count(), navmesh.polygon_count());
  EXPECT_NEAR(single->navmesh().island_area(0), 39.5f * 39.5f, 0.05f);

  // a straight path across 3 x 3 tile borders is the straight line. Detour's A* picks the
  // corridor by polygon edge midpoints, so it may pass a tile corner beside the line (here
  // (12.8, 12.8), 2.4 cm off it) and add that corner as a point: the length is unchanged
  // to well within 1 mm
  NavQuery query(navmesh);
  const Eigen::Vector3f from(1, 0, 1.5f), to(39, 0, 38);
  const Path path = query.path(from, to);
  EXPECT_NEAR(path.length, (to - from).norm(), 1e-3f);
  const Eigen::Vector2f a(from.x(), from.z()), u = Eigen::Vector2f(to.x() - from.x(),
                                                                   to.z() - from.z()).normalized();
  for (const Eigen::Vector3f& p : path.points) {
    const Eigen::Vector2f d = Eigen::Vector2f(p.x(), p.z()) - a;
    EXPECT_LT(std::abs(d.x() * u.y() - d.y() * u.x()), 0.05f) << p.transpose();
  }
  const std::vector<Eigen::Vector3f> targets = {to};
  EXPECT_NEAR(query.geodesic_distance(from, targets), (to - from).norm(), 1e-3f);
  std::mt19937_64 rng(5);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3f p = *query.random_point(&rng);
    EXPECT_TRUE(query.is_navigable(p));
  }
}

// ---- habitat's motion over the navmesh (try_step) and its geodesic ----
//
// These points are the navmesh's own: a floor at y = 0 that is the scene's lowest geometry has
// its navmesh at Recast's next layer, y = 0.2 (the top of the file), and habitat's agent stands
// there. The 4 x 4 m floor's navmesh is the square [0.25, 3.75]^2.

constexpr float kNavY = 0.2f;  // the navmesh over a floor at y = 0

TEST(NavMeshTest, NavmeshPointIsThePolygonsHeight) {
  const auto scene = make_scene({floor_mesh(0, 0, 4, 4)});
  NavQuery query(scene->navmesh());
  // from the floor's surface or from above it: x/z kept, the navmesh's height
  for (const float y : {0.0f, 0.2f, 1.5f}) {
    const std::optional<Eigen::Vector3f> p = query.navmesh_point({2, y, 1.5f});
    ASSERT_TRUE(p.has_value());
    EXPECT_NEAR(p->x(), 2.0f, 1e-6f);
    EXPECT_NEAR(p->z(), 1.5f, 1e-6f);
    EXPECT_NEAR(p->y(), kNavY, 1e-6f);
  }
  // outside habitat's box (2 m in x/z): none
  EXPECT_FALSE(query.navmesh_point({6, 0, 2}).has_value());
  EXPECT_TRUE(query.navmesh_point({5.7f, 0, 2}).has_value());
}

TEST(NavMeshTest, TryStepInsideAPolygonGoesAllTheWay) {
  const auto scene = make_scene({floor_mesh(0, 0, 4, 4)});
  NavQuery query(scene->navmesh());
  for (const bool sliding : {false, true}) {
    const Eigen::Vector3f end = query.try_step({2, kNavY, 2}, {2, kNavY, 1.75f}, sliding);
    EXPECT_NEAR(end.x(), 2.0f, 1e-6f);
    EXPECT_NEAR(end.z(), 1.75f, 1e-6f);
    EXPECT_NEAR(end.y(), kNavY, 1e-6f);
  }
}

TEST(NavMeshTest, TryStepAcrossAnInternalEdgeGoesAllTheWay) {
  // The L corridor is not convex, so its navmesh has at least two polygons. A short step across
  // the middle of the longest edge two polygons share starts in one and ends in the other.
  const auto scene = l_corridor();
  const std::vector<std::vector<Eigen::Vector3f>> polys = scene->navmesh().polygons();
  ASSERT_GE(polys.size(), 2u);
  Eigen::Vector3f a = Eigen::Vector3f::Zero(), b = Eigen::Vector3f::Zero();
  for (size_t i = 0; i < polys.size(); ++i) {
    for (size_t j = 0; j < polys.size(); ++j) {
      if (i == j) continue;
      const auto& p = polys[i];
      const auto& q = polys[j];
      for (size_t k = 0; k < p.size(); ++k) {
        const Eigen::Vector3f& u = p[k];
        const Eigen::Vector3f& v = p[(k + 1) % p.size()];
        for (size_t l = 0; l < q.size(); ++l) {
          // a shared edge runs the other way round in the neighbour
          if ((q[l] - v).norm() < 1e-5f && (q[(l + 1) % q.size()] - u).norm() < 1e-5f &&
              (v - u).norm() > (b - a).norm()) {
            a = u;
            b = v;
          }
        }
      }
    }
  }
  ASSERT_GT((b - a).norm(), 0.5f) << "no internal edge found";
  const Eigen::Vector3f mid = 0.5f * (a + b);
  const Eigen::Vector3f n = Eigen::Vector3f(-(b - a).z(), 0, (b - a).x()).normalized();
  const Eigen::Vector3f from = mid - 0.1f * n, to = mid + 0.1f * n;
  for (const bool sliding : {false, true}) {
    const Eigen::Vector3f end = NavQuery(scene->navmesh()).try_step(from, to, sliding);
    EXPECT_NEAR(end.x(), to.x(), 1e-5f);
    EXPECT_NEAR(end.z(), to.z(), 1e-5f);
    EXPECT_NEAR(end.y(), kNavY, 1e-5f);
  }
}

TEST(NavMeshTest, TryStepIntoABoundaryEdgeStopsAtTheCrossing) {
  // From (0.5, 0.5) towards (0.1, 0.3), past the edge x = 0.25: the segment crosses it at
  // t = (0.5 - 0.25) / 0.4 = 0.625, z = 0.5 - 0.2 * 0.625 = 0.375. Without sliding the agent
  // stops there; with sliding it goes to the navmesh's point nearest the end, (0.25, 0.3).
  const auto scene = make_scene({floor_mesh(0, 0, 4, 4)});
  NavQuery query(scene->navmesh());
  const Eigen::Vector3f from(0.5f, kNavY, 0.5f), to(0.1f, kNavY, 0.3f);
  const Eigen::Vector3f stop = query.try_step(from, to, false);
  EXPECT_NEAR(stop.x(), 0.25f, 1e-4f);
  EXPECT_NEAR(stop.z(), 0.375f, 1e-4f);
  EXPECT_NEAR(stop.y(), kNavY, 1e-5f);
  const Eigen::Vector3f slide = query.try_step(from, to, true);
  EXPECT_NEAR(slide.x(), 0.25f, 1e-4f);
  EXPECT_NEAR(slide.z(), 0.3f, 1e-4f);
  // straight at the edge both stop at it: (2, 0.4) -> (2, 0.15) meets z = 0.25
  for (const bool sliding : {false, true}) {
    const Eigen::Vector3f end = query.try_step({2, kNavY, 0.4f}, {2, kNavY, 0.15f}, sliding);
    EXPECT_NEAR(end.x(), 2.0f, 1e-5f);
    EXPECT_NEAR(end.z(), 0.25f, 1e-4f);
  }
}

TEST(NavMeshTest, TryStepToAnotherIslandOrOffTheNavmeshStays) {
  // floors [0, 4] and [4.6, 8.6]: navmeshes [0.25, 3.75] and [4.85, 8.35] in x, 1.1 m apart
  const auto scene = make_scene({floor_mesh(0, 0, 4, 4), floor_mesh(4.6f, 0, 8.6f, 4)});
  NavQuery query(scene->navmesh());
  const Eigen::Vector3f from(3.5f, kNavY, 2);
  // (5, 2) snaps onto the other island: the agent stays exactly where it was
  const Eigen::Vector3f island_end(5, kNavY, 2);
  ASSERT_NE(query.island_of(island_end), query.island_of(from));
  for (const bool sliding : {false, true}) EXPECT_EQ(query.try_step(from, island_end, sliding), from);
  // an end nothing lies within 2 m of (x/z) does not snap: it stays too
  const auto lone = make_scene({floor_mesh(0, 0, 4, 4)});
  NavQuery lone_query(lone->navmesh());
  for (const bool sliding : {false, true}) {
    EXPECT_EQ(lone_query.try_step(from, {6, kNavY, 2}, sliding), from);
  }
  // nor does a start off every navmesh
  const Eigen::Vector3f nowhere(20, kNavY, 2);
  EXPECT_EQ(lone_query.try_step(nowhere, {20, kNavY, 1.75f}, false), nowhere);
}

TEST(NavMeshTest, TryStepOntoARampTakesThePolygonsHeight) {
  // a floor at y = 0 for x in [0, 4], a ramp up to y = 1 over x in [4, 8] (14 deg), a landing
  // at y = 1 for x in [8, 10]; z in [0, 4]. A step from the floor onto the ramp goes all the
  // way in x/z and ends at the navmesh's height there: the polygon height Detour gives, which
  // lies above the ramp's surface by no more than Recast's offsets (2 layers and the detail
  // mesh's error: 0.6 m), never below it.
  Mesh m;
  add_horizontal_quad(0, 0, 4, 4, 0, true, kGrey, &m);
  add_horizontal_quad(8, 0, 10, 4, 1, true, kGrey, &m);
  const auto base = static_cast<uint32_t>(m.positions.size());
  m.positions.insert(m.positions.end(), {{4, 0, 0}, {8, 1, 0}, {8, 1, 4}, {4, 0, 4}});
  if (!m.normals.empty()) m.normals.insert(m.normals.end(), 4, Eigen::Vector3f(-0.25f, 1, 0).normalized());
  if (!m.colors.empty()) m.colors.insert(m.colors.end(), 4, kGrey);
  // counter-clockwise seen from above (+y)
  m.indices.insert(m.indices.end(), {base, base + 2, base + 1, base, base + 3, base + 2});
  const auto scene = make_scene({m});
  NavQuery query(scene->navmesh());
  const std::optional<Eigen::Vector3f> start = query.navmesh_point({5, 0.25f, 2});
  ASSERT_TRUE(start.has_value());
  for (const bool sliding : {false, true}) {
    const Eigen::Vector3f to = *start + Eigen::Vector3f(0.25f, 0, 0);
    const Eigen::Vector3f end = query.try_step(*start, to, sliding);
    EXPECT_NEAR(end.x(), 5.25f, 1e-5f);
    EXPECT_NEAR(end.z(), 2.0f, 1e-5f);
    const float surface = (5.25f - 4) / 4;  // the ramp under the end
    EXPECT_GE(end.y(), surface - 1e-4f);
    EXPECT_LE(end.y(), surface + 0.6f);
    // exactly the polygon's height at the end
    EXPECT_NEAR(end.y(), query.navmesh_point(end)->y(), 1e-6f);
  }
  // a step from the flat floor up onto the ramp climbs
  const Eigen::Vector3f up = query.try_step({3.9f, kNavY, 2}, {4.9f, kNavY, 2}, false);
  EXPECT_NEAR(up.x(), 4.9f, 1e-5f);
  EXPECT_GT(up.y(), kNavY);
  EXPECT_NEAR(up.y(), query.navmesh_point(up)->y(), 1e-6f);
}

TEST(NavMeshTest, HabitatGeodesicLimitsAndUnsnappableTargets) {
  const auto scene = l_corridor();
  NavQuery query(scene->navmesh());
  const Eigen::Vector3f from(1, kNavY, 1);
  // one reachable target: the same as the exact search, up the straight leg (points at the
  // floor's height are lifted onto the navmesh, so no vertical part is added)
  const std::vector<Eigen::Vector3f> up = {{1, 0, 7}};
  const NavGoals goals = query.prepare_goals(up);
  EXPECT_TRUE(goals.all_snap_habitat());
  EXPECT_NEAR(query.habitat_geodesic_distance(from, goals), 6.0f, 1e-4f);
  EXPECT_NEAR(query.habitat_geodesic_distance({1, 0, 1}, goals), 6.0f, 1e-4f);
  // round the corner: within a few mm of the exact search (the same corridor here)
  const std::vector<Eigen::Vector3f> round = {{9, 0, 9}};
  EXPECT_NEAR(query.habitat_geodesic_distance(from, query.prepare_goals(round)),
              query.geodesic_distance(from, round), 1e-3f);
  // a target nothing lies within 2 m of: the exact search drops it, habitat's gives +inf
  const std::vector<Eigen::Vector3f> with_lost = {{1, 0, 7}, {30, 0, 30}};
  const NavGoals lost = query.prepare_goals(with_lost);
  EXPECT_FALSE(lost.all_snap_habitat());
  EXPECT_EQ(lost.size(), 1u);
  EXPECT_EQ(lost.requested(), 2u);
  EXPECT_NEAR(query.geodesic_distance(from, lost), 6.0f, 1e-4f);
  EXPECT_EQ(query.habitat_geodesic_distance(from, lost), kInf);
  // a start that does not snap, or no targets: +inf
  EXPECT_EQ(query.habitat_geodesic_distance({30, 0, 30}, goals), kInf);
  EXPECT_EQ(query.habitat_geodesic_distance(from, query.prepare_goals({})), kInf);
  // the same point: 0
  const std::vector<Eigen::Vector3f> here = {{1, 0, 1}};
  EXPECT_EQ(query.habitat_geodesic_distance(from, query.prepare_goals(here)), 0.0f);
}

// On generated houses (two storeys, stairs, rooms behind walls), from navmesh points to dense
// targets (7 x 7 at 0.15 m around each of 8 centres, on the scene's surface as view points
// are): habitat's geodesic skips targets by the link graph's lower bound once it has a path,
// and gives exactly what habitat's loop without that bound gives. That is not always the
// minimum over the targets asked one at a time (habitat's straight-line bound runs to the
// unsnapped point, so it can skip a nearer target), but never below it.
TEST(NavMeshTest, HabitatGeodesicsLinkBoundChangesNoDistanceOnHouses) {
  int finite = 0, points = 0;
  for (const uint64_t seed : {3u, 8u}) {
    const std::shared_ptr<const Scene> scene = Scene::build(generate_house(seed));
    NavQuery query(scene->navmesh());
    std::mt19937_64 rng(seed + 11);
    const std::vector<Eigen::Vector3f> targets = dense_targets(query, 8, &rng);
    ASSERT_GT(targets.size(), 200u);
    const NavGoals goals = query.prepare_goals(targets);
    ASSERT_TRUE(goals.all_snap_habitat());
    for (int i = 0; i < 200; ++i, ++points) {
      const std::optional<Eigen::Vector3f> p = query.random_point(&rng);
      ASSERT_TRUE(p.has_value());
      const std::optional<Eigen::Vector3f> from = query.navmesh_point(*p);
      ASSERT_TRUE(from.has_value());
      const float d = query.habitat_geodesic_distance(*from, goals);
      EXPECT_EQ(d, query.habitat_geodesic_distance_unpruned(*from, goals))
          << "house " << seed << " from " << from->transpose();
      if (i % 10 == 0) {
        float single = kInf;
        for (const Eigen::Vector3f& t : targets) {
          single = std::min(single, query.habitat_geodesic_distance(*from, query.prepare_goals(std::span(&t, 1))));
        }
        EXPECT_GE(d, single) << "house " << seed << " from " << from->transpose();
      }
      finite += std::isfinite(d) ? 1 : 0;
    }
  }
  EXPECT_GT(finite, points / 2);
}

TEST(NavMeshTest, HabitatGeodesicGivesUpPast256Polygons) {
  // A long zig-zag corridor needs a corridor of more polygons than habitat's 256: its search
  // ends partial and habitat reports +inf where the exact search finds the path. Strips
  // 0.8 m wide joined alternately at their ends make polygons of their own.
  Mesh m;
  constexpr int kStrips = 140;
  for (int i = 0; i < kStrips; ++i) {
    const float z0 = 1.2f * static_cast<float>(i);
    add_horizontal_quad(0, z0, 6, z0 + 0.8f, 0, true, kGrey, &m);
    if (i + 1 < kStrips) {
      const float x0 = i % 2 == 0 ? 5.2f : 0.0f;
      add_horizontal_quad(x0, z0 + 0.8f, x0 + 0.8f, z0 + 1.2f, 0, true, kGrey, &m);
    }
  }
  NavMeshParams params;
  params.tile_size = 64;  // small tiles: more polygons along the way
  const auto scene = make_scene({m}, params);
  NavQuery query(scene->navmesh());
  const Eigen::Vector3f from(3, kNavY, 0.4f);
  const std::vector<Eigen::Vector3f> far = {{3, 0, 1.2f * (kStrips - 1) + 0.4f}};
  const float exact = query.geodesic_distance(from, far);
  ASSERT_TRUE(std::isfinite(exact));
  EXPECT_GT(exact, 500.0f);
  EXPECT_EQ(query.habitat_geodesic_distance(from, query.prepare_goals(far)), kInf);
  // a near target along the same corridor is found by both
  const std::vector<Eigen::Vector3f> near = {{3, 0, 2.8f}};
  EXPECT_NEAR(query.habitat_geodesic_distance(from, query.prepare_goals(near)),
              query.geodesic_distance(from, near), 1e-3f);
}

}  // namespace
}  // namespace onav::sim
