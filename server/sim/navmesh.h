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
  // The navmesh's polygons (for tests and maps): each one's corners in Detour's order, world
  // frame, at the navmesh's own height (not put onto the scene's surface).
  std::vector<std::vector<Eigen::Vector3f>> polygons() const;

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
  // Whether every target snapped in habitat's box (NavQuery::habitat_geodesic_distance is
  // +inf otherwise), and how many were given.
  bool all_snap_habitat() const;
  size_t requested() const;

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
  // ---- habitat-sim 0.1.7's navmesh queries (spec/CHALLENGE.md), on the navmesh itself ----
  // These take and return points at the navmesh's own height (Detour's polygon height), as
  // habitat's agent stands there; they snap with habitat's box, half-extents (2, 4, 2) m
  // around the point.

  // The navmesh point under `p`: p's x/z at its polygon's height when p lies over the
  // polygon Detour finds nearest in habitat's box, else the nearest point of that polygon;
  // nullopt when nothing lies in the box.
  std::optional<Eigen::Vector3f> navmesh_point(const Eigen::Vector3f& p) const;

  // Where a straight move from `from` to `to` ends, as habitat's PathFinder::tryStep
  // (sliding) or tryStepNoSliding: `from` is put on its polygon; without sliding the search
  // crosses only the polygon edges that the segment from..to crosses (in x/z) and ends at
  // `to` inside a reached polygon, else where the segment crosses a boundary edge (the
  // crossing nearest to `to`); with sliding it is Detour's moveAlongSurface (the point of
  // the reached polygons nearest to `to`). The end's height is its polygon's. `from` is
  // returned unchanged when either end does not snap, they lie on different islands, or the
  // search reaches no end.
  Eigen::Vector3f try_step(const Eigen::Vector3f& from, const Eigen::Vector3f& to,
                           bool sliding) const;

  // The geodesic distance as habitat-sim 0.1.7 computed it (PathFinder::findPath over a
  // MultiGoalShortestPath): +inf when `from` or **any** prepared target did not snap in
  // habitat's box; Detour's search limited to 2,048 nodes, corridors and straight paths to
  // 256 polygons / points, a search that ends partial or runs out of room finds nothing; the
  // straight path runs between the requested points (targets and `from` lifted to the
  // navmesh's height where they lie over their polygon: onav's files store points on the
  // scene's surface, habitat's on the navmesh). Targets are tried in order of Euclidean
  // distance and skipped when that exceeds the best path so far (habitat's bound).
  // Once it has a path it also skips a target whose lower bound over the navmesh's polygon
  // graph (x/z distances between the edges a path must cross) exceeds the best: such a target
  // could not have lowered it, so the distance is the same, found with far fewer corridors.
  float habitat_geodesic_distance(const Eigen::Vector3f& from, const NavGoals& goals) const;
  // The same without that second bound: habitat's loop as written, for checking the bound.
  float habitat_geodesic_distance_unpruned(const Eigen::Vector3f& from, const NavGoals& goals) const;

  // A uniformly random point of the navmesh (by area), on the scene's surface, restricted to
  // `island` when >= 0. nullopt when the navmesh (or that island) is empty.
  std::optional<Eigen::Vector3f> random_point(std::mt19937_64* rng, int island = -1) const;

 private:
  float habitat_geodesic(const Eigen::Vector3f& from, const NavGoals& goals, bool link_bound) const;

  const NavMesh& navmesh_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace onav::sim
