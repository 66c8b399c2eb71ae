// Navigability (Recast/Detour): the navmesh built with the challenge's parameters, and the
// queries the task needs: geodesic distance to the nearest of a set of points, shortest
// paths, snapping, random navigable points and islands (connected components).
//
// Recast rounds heights up to its cell_height layers, so its navmesh lies above the scene's
// floors: 0.2 m on a flat floor with the challenge's parameters, up to 0.65 m on stairs and
// ramps (2 layers and the detail mesh's error), and up to 0.25 m below them there. Every point
// the navmesh and its queries return is put back onto the scene's surface: the highest
// walkable triangle of the scene under the navmesh point within those offsets (the navmesh's
// own height where there is none, a rare Recast artefact). Query points are taken on the
// scene's surface too: vertical tolerances count from it.
//
// NavMesh is immutable after build and may be shared between threads. Queries keep scratch
// state, so each thread (each environment) owns its own NavQuery.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "server/sim/navmesh_params.h"

namespace onav::sim {

// A shortest path on the navmesh.
struct Path {
  std::vector<Eigen::Vector3f> points;  // world frame, metres, on the scene's surface; start
                                        // and end included
  float length = 0;                     // metres, along the navmesh; +inf when no path exists
};

class NavMesh {
 public:
  // Builds the navmesh over a triangle soup (world frame, y up; 3 indices per triangle).
  // Throws onav::Error when the geometry is empty or Recast/Detour fail; a scene with no
  // walkable surface gives a navmesh with no polygons (every query then finds nothing).
  static std::unique_ptr<NavMesh> build(std::span<const Eigen::Vector3f> positions,
                                        std::span<const uint32_t> indices,
                                        const NavMeshParams& params = {});
  ~NavMesh();
  NavMesh(const NavMesh&) = delete;
  NavMesh& operator=(const NavMesh&) = delete;

  const NavMeshParams& params() const;
  int polygon_count() const;
  // The memory the navmesh holds (Detour's tiles, the island and sampling tables, the surface
  // grid), bytes; what caches bound.
  size_t bytes() const;
  // Number of islands (connected components of polygons).
  int island_count() const;
  // Walkable area of an island, m^2.
  float island_area(int island) const;
  // The island with the largest area (-1 when there are no polygons).
  int largest_island() const;
  // The navmesh's triangles (for drawing maps and tests): world positions, 3 per triangle,
  // and each triangle's island. Each vertex is put onto the scene's surface (see the top).
  void triangles(std::vector<Eigen::Vector3f>* vertices, std::vector<int>* islands) const;

  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  explicit NavMesh(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Targets snapped onto the navmesh once, for repeated geodesic queries to the nearest of them
// (an episode's view points, asked after every move). Made by NavQuery::prepare_goals; valid
// for the NavMesh it was made on. Targets that do not snap are left out.
class NavGoals {
 public:
  NavGoals();
  ~NavGoals();
  NavGoals(const NavGoals&);
  NavGoals& operator=(const NavGoals&);
  size_t size() const;   // targets that snapped
  bool empty() const { return size() == 0; }

  struct Impl;

 private:
  friend class NavQuery;
  std::shared_ptr<const Impl> impl_;
};

// One thread's queries on a NavMesh (owns Detour's query scratch). The NavMesh must outlive it.
class NavQuery {
 public:
  explicit NavQuery(const NavMesh& navmesh);
  ~NavQuery();
  NavQuery(const NavQuery&) = delete;
  NavQuery& operator=(const NavQuery&) = delete;

  // The nearest point of the navmesh to `p` within +-`horizontal` m in x and z, on the scene's
  // surface, and no more than `vertical` m above or below `p`; nullopt when there is none.
  std::optional<Eigen::Vector3f> snap(const Eigen::Vector3f& p, float horizontal = 0.5f,
                                      float vertical = 1.0f) const;
  // Whether `p` lies on the navmesh: a polygon directly under or over it whose surface point
  // is within `vertical` m of `p` (no horizontal tolerance beyond 1 mm).
  bool is_navigable(const Eigen::Vector3f& p, float vertical = 0.5f) const;
  // The island of the polygon nearest to `p` (within the snap box), or -1.
  int island_of(const Eigen::Vector3f& p) const;

  // The shortest path from `from` to `to`, both snapped first (0.5 m horizontally, 1 m
  // vertically). length is +inf when either does not snap or they lie on different islands.
  Path path(const Eigen::Vector3f& from, const Eigen::Vector3f& to) const;
  // The geodesic distance from `from` to the nearest of `targets` (metres, all snapped as
  // path's ends), +inf when none is reachable or `targets` is empty. Exact: targets are tried
  // in order of Euclidean distance and the search stops once no remaining target can be nearer.
  float geodesic_distance(const Eigen::Vector3f& from,
                          std::span<const Eigen::Vector3f> targets) const;
  // The same against prepared targets: the snapping is done once, and targets on one polygon
  // share one corridor search (a path to each is then a string-pull along it).
  float geodesic_distance(const Eigen::Vector3f& from, const NavGoals& goals) const;
  NavGoals prepare_goals(std::span<const Eigen::Vector3f> targets) const;
  // A uniformly random point of the navmesh (by area), on the scene's surface, restricted to
  // `island` when >= 0. nullopt when the navmesh (or that island) is empty.
  std::optional<Eigen::Vector3f> random_point(std::mt19937_64* rng, int island = -1) const;

 private:
  const NavMesh& navmesh_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace onav::sim
