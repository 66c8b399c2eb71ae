#include "server/sim/navmesh.h"

#include <DetourCommon.h>
#include <DetourNavMesh.h>
#include <DetourNavMeshBuilder.h>
#include <DetourNavMeshQuery.h>
#include <Recast.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <numbers>
#include <numeric>
#include <string>

#include <Eigen/Geometry>

#include "common/check.h"
#include "common/random.h"

namespace onav::sim {

namespace {

static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float), "positions are passed as float[3]");

constexpr float kInf = std::numeric_limits<float>::infinity();
// Detour's node pool is indexed by 16 bits: 65535 is the most a query can hold
constexpr int kMaxNodes = 65535;
// polygons in one path corridor (a corridor never holds more polygons than the search visits)
constexpr int kMaxPathPolys = kMaxNodes;
// the snap box for the ends of paths and for targets: 0.5 m horizontally, 1.0 m vertically
constexpr float kSnapHorizontal = 0.5f;
constexpr float kSnapVertical = 1.0f;
// is_navigable's horizontal tolerance
constexpr float kOnMeshTolerance = 1e-3f;
// the margin on the navmesh's offsets from the scene's surface (see NavMesh::Impl)
constexpr float kSurfaceMargin = 0.05f;  // metres
// the surface grid's cell edge, grown when a scene would need more than kMaxSurfaceCells
constexpr float kSurfaceCell = 0.5f;  // metres
constexpr long long kMaxSurfaceCells = 1 << 22;
// barycentric tolerance: points on a shared edge belong to both triangles
constexpr double kInsideTolerance = 1e-6;
// polygon flag of every walkable polygon (dtQueryFilter's default includes all flags)
constexpr unsigned short kWalkableFlag = 1;

// habitat-sim 0.1.7's limits (PathFinder.cpp): its query's node pool, the polygons of one
// corridor and the points of one straight path, its snap box's half-extents (projectToPoly)
constexpr int kHabitatMaxNodes = 2048;
constexpr int kHabitatMaxPolys = 256;
constexpr float kHabitatSnapBox[3] = {2, 4, 2};
// tryStep's nudge off an edge between two islands (an infinitely thin wall), metres
constexpr float kHabitatNudge = 1e-4f;
// Detour's moveAlongSurface: its tiny node pool and its search queue
constexpr int kMoveMaxNodes = 64;
constexpr int kMoveMaxQueue = 48;
// Eigen's isApprox precision for float, which habitat's trivial-path test uses
constexpr float kApproxPrecision = 1e-5f;
// how far a link-graph lower bound must exceed the best path before a target is skipped
// (float sums over hundreds of edges, and Detour's funnel tolerances), metres
constexpr float kLinkBoundMargin = 0.01f;
// the link graph's pieces of an edge: at most this long, at most this many
constexpr float kLinkPiece = 0.5f;  // metres
constexpr int kMaxLinkPieces = 8;

// collects Recast's error messages so that exceptions can quote them
class RecastLog : public rcContext {
 public:
  RecastLog() : rcContext(true) {}
  std::string last_error() const { return last_error_.empty() ? "no detail" : last_error_; }

 protected:
  void doLog(const rcLogCategory category, const char* msg, const int len) override {
    if (category == RC_LOG_ERROR) last_error_.assign(msg, static_cast<size_t>(len));
  }

 private:
  std::string last_error_;
};

struct HeightfieldDeleter {
  void operator()(rcHeightfield* p) const { rcFreeHeightField(p); }
};
struct CompactHeightfieldDeleter {
  void operator()(rcCompactHeightfield* p) const { rcFreeCompactHeightfield(p); }
};
struct ContourSetDeleter {
  void operator()(rcContourSet* p) const { rcFreeContourSet(p); }
};
struct PolyMeshDeleter {
  void operator()(rcPolyMesh* p) const { rcFreePolyMesh(p); }
};
struct PolyMeshDetailDeleter {
  void operator()(rcPolyMeshDetail* p) const { rcFreePolyMeshDetail(p); }
};
struct DetourDataDeleter {
  void operator()(unsigned char* p) const { dtFree(p); }
};
struct NavMeshDeleter {
  void operator()(dtNavMesh* p) const { dtFreeNavMesh(p); }
};
struct QueryDeleter {
  void operator()(dtNavMeshQuery* p) const { dtFreeNavMeshQuery(p); }
};

// one tile's Detour data, built and waiting to be added to the navmesh
struct TileData {
  std::unique_ptr<unsigned char, DetourDataDeleter> data;
  int size = 0;
  int polys = 0;
};

// Recast's configuration from the challenge's parameters, converted from metres to cells
// exactly as Recast's demo and habitat-sim do
rcConfig recast_config(const NavMeshParams& p) {
  rcConfig cfg;
  std::memset(&cfg, 0, sizeof(cfg));
  cfg.cs = p.cell_size;
  cfg.ch = p.cell_height;
  cfg.walkableSlopeAngle = p.agent_max_slope_deg;
  cfg.walkableHeight = static_cast<int>(std::ceil(p.agent_height / cfg.ch));
  cfg.walkableClimb = static_cast<int>(std::floor(p.agent_max_climb / cfg.ch));
  cfg.walkableRadius = static_cast<int>(std::ceil(p.agent_radius / cfg.cs));
  cfg.maxEdgeLen = static_cast<int>(p.edge_max_len / cfg.cs);
  cfg.maxSimplificationError = p.edge_max_error;
  cfg.minRegionArea = static_cast<int>(rcSqr(p.region_min_size));
  cfg.mergeRegionArea = static_cast<int>(rcSqr(p.region_merge_size));
  cfg.maxVertsPerPoly = p.verts_per_poly;
  // one tile (habitat's build: no border; its size is the scene's grid, set by the caller) or
  // tiles with Recast's border of the radius and 3 cells
  cfg.tileSize = p.tile_size;
  cfg.borderSize = p.tile_size == 0 ? 0 : cfg.walkableRadius + 3;
  cfg.width = cfg.tileSize + 2 * cfg.borderSize;
  cfg.height = cfg.tileSize + 2 * cfg.borderSize;
  cfg.detailSampleDist = p.detail_sample_dist < 0.9f ? 0 : cfg.cs * p.detail_sample_dist;
  cfg.detailSampleMaxError = cfg.ch * p.detail_sample_max_error;
  return cfg;
}

void validate(const NavMeshParams& p) {
  auto fail = [](const std::string& what) { throw Error("navmesh parameters: " + what); };
  if (!(p.cell_size > 0)) fail("cell_size must be > 0, got " + std::to_string(p.cell_size));
  if (!(p.cell_height > 0)) fail("cell_height must be > 0, got " + std::to_string(p.cell_height));
  if (!(p.agent_height > 0)) fail("agent_height must be > 0");
  if (p.agent_radius < 0) fail("agent_radius must be >= 0");
  if (p.agent_max_climb < 0) fail("agent_max_climb must be >= 0");
  if (p.verts_per_poly < 3 || p.verts_per_poly > DT_VERTS_PER_POLYGON) {
    fail("verts_per_poly must be in 3.." + std::to_string(DT_VERTS_PER_POLYGON) + ", got " +
         std::to_string(p.verts_per_poly));
  }
  if (p.tile_size != 0 && (p.tile_size < 16 || p.tile_size > 4096)) {
    fail("tile_size must be 0 (one tile) or in 16..4096 cells, got " + std::to_string(p.tile_size));
  }
}

// the area of a convex polygon in 3-D (a fan from its first vertex), m^2
double polygon_area(const float* verts, const unsigned short* idx, int n) {
  const Eigen::Vector3d a = Eigen::Vector3f(&verts[idx[0] * 3]).cast<double>();
  double area = 0;
  for (int k = 1; k + 1 < n; ++k) {
    const Eigen::Vector3d b = Eigen::Vector3f(&verts[idx[k] * 3]).cast<double>();
    const Eigen::Vector3d c = Eigen::Vector3f(&verts[idx[k + 1] * 3]).cast<double>();
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  return area;
}

// The scene's walkable triangles (either winding) in a uniform grid over x/z, to put points
// back onto the surface that Recast quantised: its heights are rounded up to the next
// cell_height layer, so Detour's points lie above the real floor.
struct SurfaceGrid {
  // one walkable triangle: corners in x/z, heights, and its height range
  struct Tri {
    float x[3], z[3], y[3];
    float ymin, ymax;
  };
  float x0 = 0, z0 = 0;     // the grid's minimum corner, metres
  float inv_cell = 1;       // 1 / cell edge, 1/m
  int nx = 0, nz = 0;       // cells along x and z
  std::vector<int> start;   // (nx * nz + 1) cell c holds cell_tris[start[c] .. start[c + 1])
  std::vector<int> cell_tris;
  std::vector<Tri> tris;

  // the highest surface over (x, z) with a height in [lo, hi]; `fallback` when there is none
  float height(float x, float z, float lo, float hi, float fallback) const {
    if (nx == 0) return fallback;
    const int cx = static_cast<int>(std::floor((x - x0) * inv_cell));
    const int cz = static_cast<int>(std::floor((z - z0) * inv_cell));
    if (cx < 0 || cz < 0 || cx >= nx || cz >= nz) return fallback;
    const auto c = static_cast<size_t>(cz * nx + cx);
    float best = -kInf;
    for (int k = start[c]; k < start[c + 1]; ++k) {
      const Tri& t = tris[static_cast<size_t>(cell_tris[static_cast<size_t>(k)])];
      if (t.ymax < lo || t.ymin > hi || t.ymax <= best) continue;
      // barycentric coordinates in x/z (the triangle is not vertical: it is walkable)
      const double ax = t.x[0], az = t.z[0];
      const double e1x = t.x[1] - ax, e1z = t.z[1] - az, e2x = t.x[2] - ax, e2z = t.z[2] - az;
      const double px = x - ax, pz = z - az;
      const double det = e1x * e2z - e2x * e1z;
      const double w1 = (px * e2z - e2x * pz) / det;
      const double w2 = (e1x * pz - px * e1z) / det;
      if (w1 < -kInsideTolerance || w2 < -kInsideTolerance || w1 + w2 > 1 + kInsideTolerance) {
        continue;
      }
      // relative to the first corner, so that a flat triangle gives its height exactly
      const auto y = static_cast<float>(t.y[0] + w1 * (static_cast<double>(t.y[1]) - t.y[0]) +
                                        w2 * (static_cast<double>(t.y[2]) - t.y[0]));
      if (y >= lo && y <= hi && y > best) best = y;
    }
    return best > -kInf ? best : fallback;
  }
};

// the walkable triangles of a soup (normal's |y| >= cos(max slope)) binned into a SurfaceGrid
SurfaceGrid build_surface_grid(std::span<const Eigen::Vector3f> positions,
                               std::span<const uint32_t> indices, float max_slope_deg) {
  SurfaceGrid g;
  const float min_normal_y = std::cos(max_slope_deg / 180.0f * std::numbers::pi_v<float>);
  Eigen::AlignedBox2f bounds;
  for (size_t t = 0; t + 2 < indices.size(); t += 3) {
    const Eigen::Vector3f& a = positions[indices[t]];
    const Eigen::Vector3f& b = positions[indices[t + 1]];
    const Eigen::Vector3f& c = positions[indices[t + 2]];
    const Eigen::Vector3f n = (b - a).cross(c - a);
    const float len = n.norm();
    if (!(len > 0) || std::abs(n.y()) < min_normal_y * len) continue;
    SurfaceGrid::Tri tri;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3f& v = positions[indices[t + static_cast<size_t>(k)]];
      tri.x[k] = v.x();
      tri.y[k] = v.y();
      tri.z[k] = v.z();
      bounds.extend(Eigen::Vector2f(v.x(), v.z()));
    }
    tri.ymin = std::min({tri.y[0], tri.y[1], tri.y[2]});
    tri.ymax = std::max({tri.y[0], tri.y[1], tri.y[2]});
    g.tris.push_back(tri);
  }
  if (g.tris.empty()) return g;

  // the grid: kSurfaceCell cells, coarser for very large scenes
  float cell = kSurfaceCell;
  const Eigen::Vector2f size = bounds.sizes();
  auto cells = [&](float extent) { return static_cast<long long>(extent / cell) + 1; };
  while (cells(size.x()) * cells(size.y()) > kMaxSurfaceCells) cell *= 2;
  g.x0 = bounds.min().x();
  g.z0 = bounds.min().y();
  g.inv_cell = 1 / cell;
  g.nx = static_cast<int>(cells(size.x()));
  g.nz = static_cast<int>(cells(size.y()));

  // each triangle into every cell its x/z bounds overlap: count, then fill
  auto range = [&](const float* c, float origin, int n, int* lo, int* hi) {
    const float mn = std::min({c[0], c[1], c[2]}), mx = std::max({c[0], c[1], c[2]});
    *lo = std::clamp(static_cast<int>(std::floor((mn - origin) * g.inv_cell)), 0, n - 1);
    *hi = std::clamp(static_cast<int>(std::floor((mx - origin) * g.inv_cell)), 0, n - 1);
  };
  g.start.assign(static_cast<size_t>(g.nx) * static_cast<size_t>(g.nz) + 1, 0);
  std::vector<int> fill;
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      std::partial_sum(g.start.begin(), g.start.end(), g.start.begin());
      g.cell_tris.resize(static_cast<size_t>(g.start.back()));
      fill.assign(g.start.begin(), g.start.end() - 1);
    }
    for (size_t t = 0; t < g.tris.size(); ++t) {
      int x0, x1, z0, z1;
      range(g.tris[t].x, g.x0, g.nx, &x0, &x1);
      range(g.tris[t].z, g.z0, g.nz, &z0, &z1);
      for (int z = z0; z <= z1; ++z) {
        for (int x = x0; x <= x1; ++x) {
          const auto c = static_cast<size_t>(z * g.nx + x);
          if (pass == 0) {
            ++g.start[c + 1];
          } else {
            g.cell_tris[static_cast<size_t>(fill[c]++)] = static_cast<int>(t);
          }
        }
      }
    }
  }
  return g;
}

}  // namespace

struct NavMesh::Impl {
  NavMeshParams params;
  std::unique_ptr<dtNavMesh, NavMeshDeleter> nav;
  // global polygon index g of (tile index it, polygon ip) is tile_base[it] + ip
  std::vector<int> tile_base;
  std::vector<dtPolyRef> poly_ref;     // (npoly) Detour reference of each polygon
  std::vector<int> poly_island;        // (npoly) island of each polygon
  std::vector<double> poly_area;       // (npoly) m^2
  std::vector<double> island_area;     // (nisland) m^2
  int largest_island = -1;
  // area-weighted sampling tables: cumulative areas over all polygons, and per island
  std::vector<double> cumulative_area;                  // (npoly) m^2
  std::vector<std::vector<int>> island_polys;           // (nisland) global polygon indices
  std::vector<std::vector<double>> island_cumulative;   // (nisland) m^2

  // The link graph: lower bounds, in x/z, on any path through the navmesh (habitat's geodesic
  // skips the view points it cannot reach in less than its best path). A node per link: the
  // crossing from its polygon into polygon link_to over the polygon's edge (link_a, link_b),
  // which holds the link's portal. From a node, an arc to every link of the polygon it
  // enters, costing the distance between the two edges: a path that crosses both is at least
  // that long between the crossings. Nodes by polygon: polygon g's links are
  // [link_begin[g], link_begin[g + 1]), the arcs of node n [arc_begin[n], arc_begin[n + 1])
  // in the order of link_to[n]'s links, and the links entering g entering[enter_begin[g]..].
  std::vector<int> link_begin;                    // (npoly + 1)
  std::vector<int> link_to;                       // (nlink) global polygon index
  std::vector<Eigen::Vector2f> link_a, link_b;    // (nlink) x/z
  std::vector<int> arc_begin;                     // (nlink + 1)
  std::vector<float> arc_cost;                    // metres
  std::vector<int> enter_begin;                   // (npoly + 1)
  std::vector<int> entering;                      // (nlink) nodes

  int global_index(dtPolyRef ref) const {
    unsigned int salt = 0, it = 0, ip = 0;
    nav->decodePolyId(ref, salt, it, ip);
    return tile_base[it] + static_cast<int>(ip);
  }
  int island_of(dtPolyRef ref) const { return ref ? poly_island[global_index(ref)] : -1; }

  // The scene's walkable surface, and how far the navmesh may sit above and below it.
  // Above: Recast rounds a surface up to the next cell_height layer (a whole layer when it
  // lies on a layer boundary), lifts the detail mesh's sample vertices by one more layer
  // ("Is this offset necessary?" in rcBuildPolyMeshDetail) and lets the detail mesh stray by
  // detail_sample_max_error layers from its samples. Below: that stray alone.
  SurfaceGrid surface;
  float nav_above = 0;  // metres
  float nav_below = 0;  // metres

  // the height of the scene's surface at (x, z) under a navmesh point at height y_nav: the
  // highest walkable triangle there within [y_nav - nav_above, y_nav + nav_below]; y_nav
  // where there is none
  float surface_height(float x, float z, float y_nav) const {
    return surface.height(x, z, y_nav - nav_above, y_nav + nav_below, y_nav);
  }
  Eigen::Vector3f on_surface(const Eigen::Vector3f& p) const {
    return Eigen::Vector3f(p.x(), surface_height(p.x(), p.z(), p.y()), p.z());
  }
};

namespace {

// rasterizes and builds one tile; the empty optional when it holds no walkable polygon
std::optional<TileData> build_tile(const rcConfig& base, const NavMeshParams& params,
                                   const float* bmin, const float* bmax, int tx, int ty,
                                   const float* verts, int nverts, const std::vector<int>& tris,
                                   const std::vector<unsigned char>& areas, RecastLog* log) {
  auto fail = [&](const char* step) -> std::optional<TileData> {
    throw Error("navmesh: Recast failed to " + std::string(step) + " in tile (" +
                std::to_string(tx) + ", " + std::to_string(ty) + "): " + log->last_error());
  };
  rcConfig cfg = base;
  if (cfg.tileSize == 0) {
    // the one tile: the scene's bounds, its grid (cfg.width and height) set by the caller
    rcVcopy(cfg.bmin, bmin);
    rcVcopy(cfg.bmax, bmax);
  } else {
    const float tcs = static_cast<float>(cfg.tileSize) * cfg.cs;
    const float border = static_cast<float>(cfg.borderSize) * cfg.cs;
    cfg.bmin[0] = bmin[0] + static_cast<float>(tx) * tcs - border;
    cfg.bmin[1] = bmin[1];
    cfg.bmin[2] = bmin[2] + static_cast<float>(ty) * tcs - border;
    cfg.bmax[0] = bmin[0] + static_cast<float>(tx + 1) * tcs + border;
    cfg.bmax[1] = bmax[1];
    cfg.bmax[2] = bmin[2] + static_cast<float>(ty + 1) * tcs + border;
  }

  // rasterize the tile's triangles (with their walkable marks) into a heightfield
  std::unique_ptr<rcHeightfield, HeightfieldDeleter> solid(rcAllocHeightfield());
  if (!solid) return fail("allocate a heightfield");
  if (!rcCreateHeightfield(log, *solid, cfg.width, cfg.height, cfg.bmin, cfg.bmax, cfg.cs,
                           cfg.ch)) {
    return fail("create the heightfield");
  }
  const int ntris = static_cast<int>(tris.size() / 3);
  if (!rcRasterizeTriangles(log, verts, nverts, tris.data(), areas.data(), ntris, *solid,
                            cfg.walkableClimb)) {
    return fail("rasterize triangles");
  }

  // filter as habitat-sim does: low hanging obstacles, ledges, spans too low to stand in
  rcFilterLowHangingWalkableObstacles(log, cfg.walkableClimb, *solid);
  rcFilterLedgeSpans(log, cfg.walkableHeight, cfg.walkableClimb, *solid);
  rcFilterWalkableLowHeightSpans(log, cfg.walkableHeight, *solid);

  // compact heightfield, eroded by the agent's radius
  std::unique_ptr<rcCompactHeightfield, CompactHeightfieldDeleter> chf(
      rcAllocCompactHeightfield());
  if (!chf) return fail("allocate a compact heightfield");
  if (!rcBuildCompactHeightfield(log, cfg.walkableHeight, cfg.walkableClimb, *solid, *chf)) {
    return fail("build the compact heightfield");
  }
  solid.reset();
  if (!rcErodeWalkableArea(log, cfg.walkableRadius, *chf)) return fail("erode the walkable area");

  // watershed regions, contours, polygons and the height detail
  if (!rcBuildDistanceField(log, *chf)) return fail("build the distance field");
  if (!rcBuildRegions(log, *chf, cfg.borderSize, cfg.minRegionArea, cfg.mergeRegionArea)) {
    return fail("build regions");
  }
  std::unique_ptr<rcContourSet, ContourSetDeleter> cset(rcAllocContourSet());
  if (!cset) return fail("allocate a contour set");
  if (!rcBuildContours(log, *chf, cfg.maxSimplificationError, cfg.maxEdgeLen, *cset)) {
    return fail("build contours");
  }
  if (cset->nconts == 0) return std::nullopt;
  std::unique_ptr<rcPolyMesh, PolyMeshDeleter> pmesh(rcAllocPolyMesh());
  if (!pmesh) return fail("allocate a polygon mesh");
  if (!rcBuildPolyMesh(log, *cset, cfg.maxVertsPerPoly, *pmesh)) return fail("build polygons");
  if (pmesh->npolys == 0) return std::nullopt;
  if (pmesh->nverts >= 0xffff) {
    throw Error("navmesh: tile (" + std::to_string(tx) + ", " + std::to_string(ty) + ") has " +
                std::to_string(pmesh->nverts) +
                " vertices, more than Detour's 65535: build it in tiles (NavMeshParams::tile_size, e.g. 256)");
  }
  std::unique_ptr<rcPolyMeshDetail, PolyMeshDetailDeleter> dmesh(rcAllocPolyMeshDetail());
  if (!dmesh) return fail("allocate a detail mesh");
  if (!rcBuildPolyMeshDetail(log, *pmesh, *chf, cfg.detailSampleDist, cfg.detailSampleMaxError,
                             *dmesh)) {
    return fail("build the detail mesh");
  }

  // every walkable polygon passes the default query filter
  for (int i = 0; i < pmesh->npolys; ++i) {
    pmesh->flags[i] = pmesh->areas[i] == RC_WALKABLE_AREA ? kWalkableFlag : 0;
  }

  // Detour's tile data
  dtNavMeshCreateParams create;
  std::memset(&create, 0, sizeof(create));
  create.verts = pmesh->verts;
  create.vertCount = pmesh->nverts;
  create.polys = pmesh->polys;
  create.polyAreas = pmesh->areas;
  create.polyFlags = pmesh->flags;
  create.polyCount = pmesh->npolys;
  create.nvp = pmesh->nvp;
  create.detailMeshes = dmesh->meshes;
  create.detailVerts = dmesh->verts;
  create.detailVertsCount = dmesh->nverts;
  create.detailTris = dmesh->tris;
  create.detailTriCount = dmesh->ntris;
  create.walkableHeight = params.agent_height;
  create.walkableRadius = params.agent_radius;
  create.walkableClimb = params.agent_max_climb;
  create.tileX = tx;
  create.tileY = ty;
  create.tileLayer = 0;
  rcVcopy(create.bmin, pmesh->bmin);
  rcVcopy(create.bmax, pmesh->bmax);
  create.cs = cfg.cs;
  create.ch = cfg.ch;
  create.buildBvTree = true;
  unsigned char* data = nullptr;
  int size = 0;
  if (!dtCreateNavMeshData(&create, &data, &size)) {
    throw Error("navmesh: Detour could not create the data of tile (" + std::to_string(tx) +
                ", " + std::to_string(ty) + ")");
  }
  TileData tile;
  tile.data.reset(data);
  tile.size = size;
  tile.polys = pmesh->npolys;
  return tile;
}

// triangles per tile in compressed rows: tile b holds tris[start[b] .. start[b + 1])
struct TileBins {
  std::vector<int> start;  // (ntiles + 1)
  std::vector<int> tris;   // triangle indices
};

// bins each triangle into every tile whose bounds, widened by `border`, its xz bounds overlap
TileBins bin_triangles(const float* verts, const std::vector<int>& tris, const float* bmin,
                       float tcs, float border, int tw, int th) {
  const int ntris = static_cast<int>(tris.size() / 3);
  auto range = [&](int t, int axis, int n, int* lo, int* hi) {
    float mn = kInf, mx = -kInf;
    for (int k = 0; k < 3; ++k) {
      const float c = verts[tris[static_cast<size_t>(3 * t + k)] * 3 + axis];
      mn = std::min(mn, c);
      mx = std::max(mx, c);
    }
    *lo = std::clamp(static_cast<int>(std::floor((mn - bmin[axis] - border) / tcs)), 0, n - 1);
    *hi = std::clamp(static_cast<int>(std::floor((mx - bmin[axis] + border) / tcs)), 0, n - 1);
  };
  TileBins bins;
  bins.start.assign(static_cast<size_t>(tw * th) + 1, 0);
  // count, then fill
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<int> fill;
    if (pass == 1) {
      std::partial_sum(bins.start.begin(), bins.start.end(), bins.start.begin());
      bins.tris.resize(static_cast<size_t>(bins.start.back()));
      fill.assign(bins.start.begin(), bins.start.end() - 1);
    }
    for (int t = 0; t < ntris; ++t) {
      int x0, x1, z0, z1;
      range(t, 0, tw, &x0, &x1);
      range(t, 2, th, &z0, &z1);
      for (int z = z0; z <= z1; ++z) {
        for (int x = x0; x <= x1; ++x) {
          const auto b = static_cast<size_t>(z * tw + x);
          if (pass == 0) {
            ++bins.start[b + 1];
          } else {
            bins.tris[static_cast<size_t>(fill[b]++)] = t;
          }
        }
      }
    }
  }
  return bins;
}

int find_root(std::vector<int>* parent, int i) {
  std::vector<int>& p = *parent;
  while (p[static_cast<size_t>(i)] != i) {
    p[static_cast<size_t>(i)] = p[static_cast<size_t>(p[static_cast<size_t>(i)])];
    i = p[static_cast<size_t>(i)];
  }
  return i;
}

// islands, polygon areas and the sampling tables of a built navmesh
void index_polygons(NavMesh::Impl* m) {
  const dtNavMesh& nav = *m->nav;
  m->tile_base.assign(static_cast<size_t>(nav.getMaxTiles()), 0);
  int npoly = 0;
  for (int i = 0; i < nav.getMaxTiles(); ++i) {
    const dtMeshTile* tile = nav.getTile(i);
    m->tile_base[static_cast<size_t>(i)] = npoly;
    if (!tile || !tile->header) continue;
    npoly += tile->header->polyCount;
  }
  m->poly_ref.resize(static_cast<size_t>(npoly));
  m->poly_area.resize(static_cast<size_t>(npoly));
  std::vector<int> parent(static_cast<size_t>(npoly));
  std::iota(parent.begin(), parent.end(), 0);

  // polygon references, areas and the union of polygons joined by links
  for (int i = 0; i < nav.getMaxTiles(); ++i) {
    const dtMeshTile* tile = nav.getTile(i);
    if (!tile || !tile->header) continue;
    const dtPolyRef base = nav.getPolyRefBase(tile);
    for (int ip = 0; ip < tile->header->polyCount; ++ip) {
      const dtPoly& poly = tile->polys[ip];
      const int g = m->tile_base[static_cast<size_t>(i)] + ip;
      m->poly_ref[static_cast<size_t>(g)] = base | static_cast<dtPolyRef>(ip);
      m->poly_area[static_cast<size_t>(g)] =
          poly.getType() == DT_POLYTYPE_GROUND
              ? polygon_area(tile->verts, poly.verts, poly.vertCount)
              : 0.0;
      for (unsigned int k = poly.firstLink; k != DT_NULL_LINK; k = tile->links[k].next) {
        const dtPolyRef other = tile->links[k].ref;
        if (!other) continue;
        const int a = find_root(&parent, g), b = find_root(&parent, m->global_index(other));
        if (a != b) parent[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
      }
    }
  }

  // islands numbered in the order of their first polygon
  std::vector<int> island_of_root(static_cast<size_t>(npoly), -1);
  m->poly_island.resize(static_cast<size_t>(npoly));
  int nisland = 0;
  for (int g = 0; g < npoly; ++g) {
    int& island = island_of_root[static_cast<size_t>(find_root(&parent, g))];
    if (island < 0) island = nisland++;
    m->poly_island[static_cast<size_t>(g)] = island;
  }

  // per-island areas and the cumulative tables for sampling
  m->island_area.assign(static_cast<size_t>(nisland), 0.0);
  m->island_polys.assign(static_cast<size_t>(nisland), {});
  m->island_cumulative.assign(static_cast<size_t>(nisland), {});
  m->cumulative_area.resize(static_cast<size_t>(npoly));
  double total = 0;
  for (int g = 0; g < npoly; ++g) {
    const double a = m->poly_area[static_cast<size_t>(g)];
    const auto island = static_cast<size_t>(m->poly_island[static_cast<size_t>(g)]);
    total += a;
    m->cumulative_area[static_cast<size_t>(g)] = total;
    m->island_area[island] += a;
    m->island_polys[island].push_back(g);
    m->island_cumulative[island].push_back(m->island_area[island]);
  }
  m->largest_island = -1;
  for (int i = 0; i < nisland; ++i) {
    if (m->largest_island < 0 ||
        m->island_area[static_cast<size_t>(i)] >
            m->island_area[static_cast<size_t>(m->largest_island)]) {
      m->largest_island = i;
    }
  }
}

// x/z distance between a point and a segment
float distance_to_segment(const Eigen::Vector2f& p, const Eigen::Vector2f& a, const Eigen::Vector2f& b) {
  const Eigen::Vector2f ab = b - a;
  const float len2 = ab.squaredNorm();
  const float t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0f, 1.0f) : 0.0f;
  return (a + t * ab - p).norm();
}

// x/z distance between two edges of convex polygons: they meet at most at their ends (edges of
// one polygon, or edges of neighbours), so the nearest points include an end of one of them
float distance_between_edges(const Eigen::Vector2f& a0, const Eigen::Vector2f& a1,
                             const Eigen::Vector2f& b0, const Eigen::Vector2f& b1) {
  return std::min(std::min(distance_to_segment(a0, b0, b1), distance_to_segment(a1, b0, b1)),
                  std::min(distance_to_segment(b0, a0, a1), distance_to_segment(b1, a0, a1)));
}

// the link graph of an indexed navmesh (NavMesh::Impl::link_to)
void build_link_graph(NavMesh::Impl* m) {
  const dtNavMesh& nav = *m->nav;
  const size_t npoly = m->poly_ref.size();
  m->link_begin.assign(npoly + 1, 0);
  m->link_to.clear();
  m->link_a.clear();
  m->link_b.clear();
  for (size_t g = 0; g < npoly; ++g) {
    const dtMeshTile* tile = nullptr;
    const dtPoly* poly = nullptr;
    nav.getTileAndPolyByRefUnsafe(m->poly_ref[g], &tile, &poly);
    m->link_begin[g] = static_cast<int>(m->link_to.size());
    for (unsigned int k = poly->firstLink; k != DT_NULL_LINK; k = tile->links[k].next) {
      const dtLink& link = tile->links[k];
      if (!link.ref || link.edge >= poly->vertCount) continue;
      const float* va = &tile->verts[3 * poly->verts[link.edge]];
      const float* vb = &tile->verts[3 * poly->verts[(link.edge + 1) % poly->vertCount]];
      // the edge in pieces: a path crosses one of them, and the distances between pieces
      // bound a path through a large polygon far tighter than those between whole edges
      const Eigen::Vector2f a(va[0], va[2]), b(vb[0], vb[2]);
      const int pieces = std::clamp(static_cast<int>(std::ceil((b - a).norm() / kLinkPiece)), 1, kMaxLinkPieces);
      for (int i = 0; i < pieces; ++i) {
        m->link_to.push_back(m->global_index(link.ref));
        m->link_a.push_back(a + (b - a) * (static_cast<float>(i) / static_cast<float>(pieces)));
        m->link_b.push_back(a + (b - a) * (static_cast<float>(i + 1) / static_cast<float>(pieces)));
      }
    }
  }
  m->link_begin[npoly] = static_cast<int>(m->link_to.size());
  const size_t nlink = m->link_to.size();
  m->arc_begin.assign(nlink + 1, 0);
  m->arc_cost.clear();
  m->enter_begin.assign(npoly + 1, 0);
  for (size_t from = 0; from < npoly; ++from) {  // the polygon node n leaves
    for (auto n = static_cast<size_t>(m->link_begin[from]); n < static_cast<size_t>(m->link_begin[from + 1]); ++n) {
      m->arc_begin[n] = static_cast<int>(m->arc_cost.size());
      const auto to = static_cast<size_t>(m->link_to[n]);
      for (int l = m->link_begin[to]; l < m->link_begin[to + 1]; ++l) {
        const auto ul = static_cast<size_t>(l);
        // none straight back through the same edge: a shortest path never takes one (two
        // convex polygons share one edge, and the segment along it is no longer), and since
        // the pieces of an edge touch, such arcs would let a bound slide along the edge for
        // nothing (on a house, to 42 % of the straight line on a path of 7.6 m)
        m->arc_cost.push_back(static_cast<size_t>(m->link_to[ul]) == from
                                  ? kInf
                                  : distance_between_edges(m->link_a[n], m->link_b[n], m->link_a[ul], m->link_b[ul]));
      }
      ++m->enter_begin[to + 1];
    }
  }
  m->arc_begin[nlink] = static_cast<int>(m->arc_cost.size());
  std::partial_sum(m->enter_begin.begin(), m->enter_begin.end(), m->enter_begin.begin());
  m->entering.assign(nlink, 0);
  std::vector<int> fill(m->enter_begin.begin(), m->enter_begin.end() - 1);
  for (size_t n = 0; n < nlink; ++n) {
    m->entering[static_cast<size_t>(fill[static_cast<size_t>(m->link_to[n])]++)] = static_cast<int>(n);
  }
}
}  // namespace

std::unique_ptr<NavMesh> NavMesh::build(std::span<const Eigen::Vector3f> positions,
                                        std::span<const uint32_t> indices,
                                        const NavMeshParams& params) {
  validate(params);
  if (positions.empty() || indices.empty()) {
    throw Error("navmesh: empty geometry (" + std::to_string(positions.size()) + " vertices, " +
                std::to_string(indices.size() / 3) + " triangles)");
  }
  if (indices.size() % 3 != 0) {
    throw Error("navmesh: " + std::to_string(indices.size()) + " indices, not a multiple of 3");
  }
  if (positions.size() > static_cast<size_t>(std::numeric_limits<int>::max()) ||
      indices.size() > static_cast<size_t>(std::numeric_limits<int>::max())) {
    throw Error("navmesh: geometry too large for Recast (" + std::to_string(positions.size()) +
                " vertices)");
  }
  const int nverts = static_cast<int>(positions.size());
  const int ntris = static_cast<int>(indices.size() / 3);
  const float* verts = positions.data()->data();

  // Recast's int indices (checked against the vertices), finite vertices, bounds
  std::vector<int> tris(indices.size());
  for (size_t k = 0; k < indices.size(); ++k) {
    if (indices[k] >= positions.size()) {
      throw Error("navmesh: " + std::to_string(positions.size()) + " vertices but index " +
                  std::to_string(indices[k]) + " (at " + std::to_string(k) + ")");
    }
    tris[k] = static_cast<int>(indices[k]);
  }
  for (int v = 0; v < nverts; ++v) {
    if (!positions[static_cast<size_t>(v)].allFinite()) {
      throw Error("navmesh: vertex " + std::to_string(v) + " is not finite");
    }
  }
  float bmin[3], bmax[3];
  rcCalcBounds(verts, nverts, bmin, bmax);

  // walkable marks by slope
  RecastLog log;
  std::vector<unsigned char> areas(static_cast<size_t>(ntris), 0);
  rcMarkWalkableTriangles(&log, params.agent_max_slope_deg, verts, nverts, tris.data(), ntris,
                          areas.data());

  // the tile grid: one tile of the scene's whole grid, or tiles of tile_size cells
  rcConfig cfg = recast_config(params);
  int gw = 0, gh = 0;
  rcCalcGridSize(bmin, bmax, cfg.cs, &gw, &gh);
  const bool one_tile = cfg.tileSize == 0;
  if (one_tile) {
    cfg.width = std::max(gw, 1);  // a scene flat in x or z still gets a grid
    cfg.height = std::max(gh, 1);
  }
  const int tw = one_tile ? 1 : std::max(1, (gw + cfg.tileSize - 1) / cfg.tileSize);
  const int th = one_tile ? 1 : std::max(1, (gh + cfg.tileSize - 1) / cfg.tileSize);
  constexpr int kMaxTiles = 1 << 14;
  if (static_cast<long long>(tw) * th > kMaxTiles) {
    throw Error("navmesh: the scene needs " + std::to_string(tw) + " x " + std::to_string(th) +
                " tiles, more than " + std::to_string(kMaxTiles) + ": use a larger tile_size");
  }

  // bin the triangles into the tiles their xz bounds (with the tile border) overlap; the one
  // tile takes them all
  const float tcs = static_cast<float>(cfg.tileSize) * cfg.cs;
  const float border = static_cast<float>(cfg.borderSize) * cfg.cs;
  TileBins bins;
  if (one_tile) {
    bins.start = {0, ntris};
    bins.tris.resize(static_cast<size_t>(ntris));
    std::iota(bins.tris.begin(), bins.tris.end(), 0);
  } else {
    bins = bin_triangles(verts, tris, bmin, tcs, border, tw, th);
  }

  // build every tile from its bin
  std::vector<TileData> tiles;
  std::vector<int> tile_tris;
  std::vector<unsigned char> tile_areas;
  int max_polys = 1;
  for (int z = 0; z < th; ++z) {
    for (int x = 0; x < tw; ++x) {
      const auto b = static_cast<size_t>(z * tw + x);
      tile_tris.clear();
      tile_areas.clear();
      for (int k = bins.start[b]; k < bins.start[b + 1]; ++k) {
        const auto t = static_cast<size_t>(bins.tris[static_cast<size_t>(k)]);
        tile_tris.insert(tile_tris.end(), &tris[3 * t], &tris[3 * t] + 3);
        tile_areas.push_back(areas[t]);
      }
      if (tile_areas.empty()) continue;
      std::optional<TileData> tile = build_tile(cfg, params, bmin, bmax, x, z, verts, nverts,
                                                tile_tris, tile_areas, &log);
      if (!tile) continue;
      max_polys = std::max(max_polys, tile->polys);
      tiles.push_back(std::move(*tile));
    }
  }

  // the Detour navmesh over all tiles (32-bit references: tile and polygon bits share 22)
  std::unique_ptr<dtNavMesh, NavMeshDeleter> nav(dtAllocNavMesh());
  if (!nav) throw Error("navmesh: Detour could not allocate the navmesh");
  dtNavMeshParams np;
  std::memset(&np, 0, sizeof(np));
  rcVcopy(np.orig, bmin);
  np.tileWidth = one_tile ? std::max(bmax[0] - bmin[0], cfg.cs) : tcs;
  np.tileHeight = one_tile ? std::max(bmax[2] - bmin[2], cfg.cs) : tcs;
  np.maxTiles = tw * th;
  np.maxPolys = max_polys;
  if (dtStatusFailed(nav->init(&np))) {
    throw Error("navmesh: Detour cannot index " + std::to_string(tw * th) + " tiles of up to " +
                std::to_string(max_polys) + " polygons with 32-bit references: change tile_size");
  }
  for (TileData& tile : tiles) {
    const dtStatus status = nav->addTile(tile.data.get(), tile.size, DT_TILE_FREE_DATA, 0, nullptr);
    if (dtStatusFailed(status)) {
      throw Error("navmesh: Detour could not add a tile (status " + std::to_string(status) + ")");
    }
    (void)tile.data.release();  // the navmesh frees it now
  }

  auto impl = std::make_unique<Impl>();
  impl->params = params;
  impl->nav = std::move(nav);
  index_polygons(impl.get());
  build_link_graph(impl.get());
  impl->surface = build_surface_grid(positions, indices, params.agent_max_slope_deg);
  const float detail_error = params.cell_height * params.detail_sample_max_error;
  impl->nav_above = 2 * params.cell_height + detail_error + kSurfaceMargin;
  impl->nav_below = detail_error + kSurfaceMargin;
  return std::unique_ptr<NavMesh>(new NavMesh(std::move(impl)));
}

NavMesh::NavMesh(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
NavMesh::~NavMesh() = default;

const NavMeshParams& NavMesh::params() const { return impl_->params; }
int NavMesh::polygon_count() const { return static_cast<int>(impl_->poly_ref.size()); }

namespace {
template <class T>
size_t vector_bytes(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}
}  // namespace

size_t NavMesh::bytes() const {
  const Impl& m = *impl_;
  size_t n = sizeof(Impl);
  const dtNavMesh* nav = m.nav.get();
  for (int i = 0; i < nav->getMaxTiles(); ++i) {
    const dtMeshTile* tile = nav->getTile(i);
    if (tile != nullptr && tile->header != nullptr) n += static_cast<size_t>(tile->dataSize);
  }
  n += vector_bytes(m.tile_base) + vector_bytes(m.poly_ref) + vector_bytes(m.poly_island) +
       vector_bytes(m.poly_area) + vector_bytes(m.island_area) + vector_bytes(m.cumulative_area);
  for (const auto& v : m.island_polys) n += vector_bytes(v);
  for (const auto& v : m.island_cumulative) n += vector_bytes(v);
  n += vector_bytes(m.surface.start) + vector_bytes(m.surface.cell_tris) + vector_bytes(m.surface.tris);
  return n;
}

int NavMesh::island_count() const { return static_cast<int>(impl_->island_area.size()); }

float NavMesh::island_area(int island) const {
  ONAV_CHECK(island >= 0 && island < island_count());
  return static_cast<float>(impl_->island_area[static_cast<size_t>(island)]);
}

int NavMesh::largest_island() const { return impl_->largest_island; }

void NavMesh::triangles(std::vector<Eigen::Vector3f>* vertices, std::vector<int>* islands) const {
  vertices->clear();
  islands->clear();
  const dtNavMesh& nav = *impl_->nav;
  for (int i = 0; i < nav.getMaxTiles(); ++i) {
    const dtMeshTile* tile = nav.getTile(i);
    if (!tile || !tile->header) continue;
    for (int ip = 0; ip < tile->header->polyCount; ++ip) {
      const dtPoly& poly = tile->polys[ip];
      if (poly.getType() != DT_POLYTYPE_GROUND) continue;
      const int island = impl_->poly_island[static_cast<size_t>(
          impl_->tile_base[static_cast<size_t>(i)] + ip)];
      // detail triangles index the polygon's own vertices first, then its detail vertices;
      // each goes onto the scene's surface
      const dtPolyDetail& pd = tile->detailMeshes[ip];
      for (int j = 0; j < pd.triCount; ++j) {
        const unsigned char* t = &tile->detailTris[(pd.triBase + static_cast<unsigned int>(j)) * 4];
        for (int k = 0; k < 3; ++k) {
          const float* v = t[k] < poly.vertCount
                               ? &tile->verts[poly.verts[t[k]] * 3]
                               : &tile->detailVerts[(pd.vertBase + t[k] - poly.vertCount) * 3];
          vertices->push_back(impl_->on_surface(Eigen::Vector3f(v[0], v[1], v[2])));
        }
        islands->push_back(island);
      }
    }
  }
}

std::vector<std::vector<Eigen::Vector3f>> NavMesh::polygons() const {
  std::vector<std::vector<Eigen::Vector3f>> out;
  const dtNavMesh& nav = *impl_->nav;
  for (int i = 0; i < nav.getMaxTiles(); ++i) {
    const dtMeshTile* tile = nav.getTile(i);
    if (!tile || !tile->header) continue;
    for (int ip = 0; ip < tile->header->polyCount; ++ip) {
      const dtPoly& poly = tile->polys[ip];
      if (poly.getType() != DT_POLYTYPE_GROUND) continue;
      std::vector<Eigen::Vector3f>& corners = out.emplace_back();
      for (int k = 0; k < poly.vertCount; ++k) corners.emplace_back(&tile->verts[poly.verts[k] * 3]);
    }
  }
  return out;
}

struct NavQuery::Impl {
  const NavMesh::Impl* mesh = nullptr;
  std::unique_ptr<dtNavMeshQuery, QueryDeleter> query;
  dtQueryFilter filter;
  std::vector<dtPolyRef> corridor;  // (kMaxPathPolys) findPath's output
  std::vector<float> straight;      // findStraightPath's output, grown to fit the corridor
  // geodesic_distance's targets: Euclidean distance from the start, snapped point (on the
  // navmesh), polygon
  struct Target {
    float euclid;
    Eigen::Vector3f point;
    dtPolyRef ref;
  };
  std::vector<Target> targets;

  // The nearest polygon to `p` (a point on the scene's surface) within +-horizontal in x/z
  // and +-vertical in y, and the nearest point on it: `nav_point` as Detour has it,
  // `surface_point` put back onto the surface. 0 when there is none or when the surface
  // point lies more than `vertical` from p.
  dtPolyRef nearest(const Eigen::Vector3f& p, float horizontal, float vertical,
                    Eigen::Vector3f* nav_point, Eigen::Vector3f* surface_point) const {
    // Detour's box covers the navmesh over the surface points within +-vertical of p (it lies
    // from nav_below under to nav_above over them), and the BV tree bounds a polygon by its
    // detail vertices, up to one more cell_height higher
    const float lo = p.y() - vertical - mesh->nav_below;
    const float hi = p.y() + vertical + mesh->nav_above + mesh->params.cell_height;
    // the centre where the navmesh over p typically lies, for Detour's choice between polygons
    const float centre_y = p.y() + 0.5f * (mesh->nav_above - mesh->nav_below);
    const float centre[3] = {p.x(), centre_y, p.z()};
    const float half[3] = {horizontal, std::max(centre_y - lo, hi - centre_y), horizontal};
    dtPolyRef ref = 0;
    float out[3];
    if (dtStatusFailed(query->findNearestPoly(centre, half, &filter, &ref, out)) || !ref) {
      return 0;
    }
    *nav_point = Eigen::Vector3f(out[0], out[1], out[2]);
    *surface_point = mesh->on_surface(*nav_point);
    if (!(std::abs(surface_point->y() - p.y()) <= vertical)) return 0;
    return ref;
  }

  // the corridor of polygons from a to b into `corridor`; its length, 0 when b is not reached
  int find_corridor(dtPolyRef a, const Eigen::Vector3f& pa, dtPolyRef b, const Eigen::Vector3f& pb) {
    int n = 0;
    const dtStatus status = query->findPath(a, b, pa.data(), pb.data(), &filter, corridor.data(),
                                            &n, kMaxPathPolys);
    if (dtStatusFailed(status) || dtStatusDetail(status, DT_PARTIAL_RESULT) || n == 0 ||
        corridor[static_cast<size_t>(n - 1)] != b) {
      return 0;
    }
    return n;
  }

  // the length of the string-pulled path from pa to pb along the first n polygons of
  // `corridor` (+inf when Detour fails); its corners, on the scene's surface, go to `points`
  float straight_length(const Eigen::Vector3f& pa, const Eigen::Vector3f& pb, int n,
                        std::vector<Eigen::Vector3f>* points) {
    // a straight path has at most one corner per portal plus its ends: n + 1 points
    const int max_straight = 2 * (n + 2);
    if (straight.size() < static_cast<size_t>(3 * max_straight)) {
      straight.resize(static_cast<size_t>(3 * max_straight));
    }
    int ns = 0;
    const dtStatus sstatus =
        query->findStraightPath(pa.data(), pb.data(), corridor.data(), n, straight.data(),
                                nullptr, nullptr, &ns, max_straight);
    if (dtStatusFailed(sstatus) || dtStatusDetail(sstatus, DT_BUFFER_TOO_SMALL) || ns == 0) {
      return kInf;
    }
    // sum the corners' 3-D segments (on the navmesh)
    float length = 0;
    for (int i = 0; i + 1 < ns; ++i) {
      const Eigen::Vector3f p(&straight[static_cast<size_t>(3 * i)]);
      const Eigen::Vector3f q(&straight[static_cast<size_t>(3 * (i + 1))]);
      length += (q - p).norm();
    }
    if (points) {
      points->clear();
      for (int i = 0; i < ns; ++i) {
        points->push_back(mesh->on_surface(Eigen::Vector3f(&straight[static_cast<size_t>(3 * i)])));
      }
    }
    return length;
  }

  // the length of the shortest path between two navmesh points on polygons a and b (+inf
  // when b is not reached); its corners, on the scene's surface, go to `points` when given
  float path_length(dtPolyRef a, const Eigen::Vector3f& pa, dtPolyRef b,
                    const Eigen::Vector3f& pb, std::vector<Eigen::Vector3f>* points) {
    const int n = find_corridor(a, pa, b, pb);
    return n ? straight_length(pa, pb, n, points) : kInf;
  }

  // prepared goals grouped by polygon: (group, lower bound) of the current query
  std::vector<std::pair<float, size_t>> group_order;
  std::vector<std::pair<size_t, float>> pulled;  // geodesic_distance: a group's string-pulled points

  // habitat's query: its own node pool of kHabitatMaxNodes, its corridor and straight path
  std::unique_ptr<dtNavMeshQuery, QueryDeleter> habitat_query;
  std::vector<dtPolyRef> habitat_corridor = std::vector<dtPolyRef>(kHabitatMaxPolys);
  std::vector<float> habitat_straight = std::vector<float>(3 * kHabitatMaxPolys);
  std::vector<std::pair<float, size_t>> habitat_keys;        // (straight line, target), sorted only by the fallback
  std::vector<std::pair<float, size_t>> habitat_candidates;  // (lower bound, target)
  std::vector<std::pair<float, size_t>> habitat_irregular;   // (straight line, target)
  std::vector<float> habitat_length;                         // (target) its path this query

  // Lower bounds from one start over the link graph (NavMesh::Impl::link_to), Dijkstra's
  // search up to a limit: bounds[n] is valid where stamps[n] == search_id; nodes beyond the
  // limit stay unreached (+inf).
  std::vector<float> bounds;
  std::vector<uint32_t> stamps;
  uint32_t search_id = 0;
  std::vector<std::pair<float, int>> heap;
  int bound_start = -1;         // global polygon index of the search's start
  Eigen::Vector2f bound_from = Eigen::Vector2f::Zero();  // its start point, x/z

  float node_bound(size_t n) const { return stamps[n] == search_id ? bounds[n] : kInf; }

  // settles every node whose lower bound from `from` (on polygon `start`, global index) is
  // at most `limit`
  void search_bounds(int start, const Eigen::Vector2f& from, float limit) {
    const NavMesh::Impl& m = *mesh;
    if (stamps.size() != m.link_to.size()) {
      bounds.assign(m.link_to.size(), kInf);
      stamps.assign(m.link_to.size(), 0);
      search_id = 0;
      heap.reserve(m.arc_cost.size() + m.link_to.size());  // a push per relaxed arc at most
    }
    if (++search_id == 0) {  // wrapped: forget every stamp
      std::fill(stamps.begin(), stamps.end(), 0u);
      search_id = 1;
    }
    bound_start = start;
    bound_from = from;
    heap.clear();
    auto relax = [&](int n, float d) {
      const auto un = static_cast<size_t>(n);
      if (d > limit || d >= node_bound(un)) return;
      bounds[un] = d;
      stamps[un] = search_id;
      heap.emplace_back(d, n);
      std::push_heap(heap.begin(), heap.end(), std::greater<>());
    };
    const auto us = static_cast<size_t>(start);
    for (int n = m.link_begin[us]; n < m.link_begin[us + 1]; ++n) {
      const auto un = static_cast<size_t>(n);
      relax(n, distance_to_segment(from, m.link_a[un], m.link_b[un]));
    }
    while (!heap.empty()) {
      std::pop_heap(heap.begin(), heap.end(), std::greater<>());
      const auto [d, n] = heap.back();
      heap.pop_back();
      const auto un = static_cast<size_t>(n);
      if (d > bounds[un]) continue;
      const auto to = static_cast<size_t>(m.link_to[un]);
      const int arcs = m.arc_begin[un];
      for (int l = m.link_begin[to]; l < m.link_begin[to + 1]; ++l) {
        relax(l, d + m.arc_cost[static_cast<size_t>(arcs + l - m.link_begin[to])]);
      }
    }
  }

  // the last search's lower bound on a path from its start to `to` (x/z) on polygon `poly`
  // (global index): +inf where no node entering it was reached
  float bound_to(int poly, const Eigen::Vector2f& to) const {
    const NavMesh::Impl& m = *mesh;
    if (poly == bound_start) return (to - bound_from).norm();
    float best = kInf;
    const auto up = static_cast<size_t>(poly);
    for (int e = m.enter_begin[up]; e < m.enter_begin[up + 1]; ++e) {
      const auto n = static_cast<size_t>(m.entering[static_cast<size_t>(e)]);
      const float d = node_bound(n);
      if (d < best) best = std::min(best, d + distance_to_segment(to, m.link_a[n], m.link_b[n]));
    }
    return best;
  }

  // habitat's projectToPoly: the nearest polygon in its box around p and the nearest point
  // on it (at the detail mesh's height); 0 when there is none
  dtPolyRef project(const Eigen::Vector3f& p, Eigen::Vector3f* out) const {
    dtPolyRef ref = 0;
    float pt[3] = {std::numeric_limits<float>::quiet_NaN(), 0, 0};
    if (dtStatusFailed(query->findNearestPoly(p.data(), kHabitatSnapBox, &filter, &ref, pt)) ||
        std::isnan(pt[0])) {
      return 0;
    }
    *out = Eigen::Vector3f(pt[0], pt[1], pt[2]);
    return ref;
  }

  // p at the height of polygon `ref` where p lies over it; p unchanged elsewhere
  Eigen::Vector3f lift(dtPolyRef ref, const Eigen::Vector3f& p) const {
    float h = 0;
    if (dtStatusSucceed(query->getPolyHeight(ref, p.data(), &h))) return {p.x(), h, p.z()};
    return p;
  }

  // The search of the fork's moveAlongSurface without sliding (tryStepNoSliding), over
  // Detour's public structures: breadth first from `start`, entering a neighbour only
  // through an edge that the segment a..b crosses (in x/z) and that lies within the circle
  // around the segment's middle; it ends at b inside a reached polygon, else at the crossing
  // of a boundary edge nearest to b. The end goes to `out`; returns its polygon, 0 when the
  // search found no end. The node pool and queue have Detour's sizes, so a search Detour
  // would cut short is cut short here.
  dtPolyRef move_no_sliding(dtPolyRef start, const float* a, const float* b, float* out) const {
    const dtNavMesh& nav = *mesh->nav;
    // the node pool: polygons met (closed once queued), in the order met
    dtPolyRef met[kMoveMaxNodes];
    bool closed[kMoveMaxNodes];
    int nmet = 0;
    auto node = [&](dtPolyRef ref) -> int {
      for (int i = 0; i < nmet; ++i) {
        if (met[i] == ref) return i;
      }
      if (nmet == kMoveMaxNodes) return -1;
      met[nmet] = ref;
      closed[nmet] = false;
      return nmet++;
    };
    // first in, first out; at most kMoveMaxQueue waiting
    dtPolyRef queue[kMoveMaxNodes];
    int head = 0, tail = 0;
    closed[node(start)] = true;
    queue[tail++] = start;

    float centre[3];
    dtVlerp(centre, a, b, 0.5f);
    const float radius_sq = dtSqr(dtVdist(a, b) / 2.0f + 0.001f);
    float best[3];
    dtVcopy(best, a);
    float best_dist = std::numeric_limits<float>::max();
    dtPolyRef best_ref = 0;
    float verts[3 * DT_VERTS_PER_POLYGON];
    while (head < tail) {
      const dtPolyRef cur = queue[head++];
      const dtMeshTile* tile = nullptr;
      const dtPoly* poly = nullptr;
      nav.getTileAndPolyByRefUnsafe(cur, &tile, &poly);
      const int nv = poly->vertCount;
      for (int i = 0; i < nv; ++i) dtVcopy(&verts[3 * i], &tile->verts[poly->verts[i] * 3]);
      // the end inside this polygon: the move ends there
      if (dtPointInPolygon(b, verts, nv)) {
        dtVcopy(best, b);
        best_ref = cur;
        break;
      }
      for (int i = 0, j = nv - 1; i < nv; j = i++) {
        const float* vj = &verts[3 * j];
        const float* vi = &verts[3 * i];
        // the neighbours across edge j (one inside a tile, several across tile borders)
        constexpr int kMaxNeighbours = 8;
        dtPolyRef neighbours[kMaxNeighbours];
        int nn = 0;
        for (unsigned int k = poly->firstLink; k != DT_NULL_LINK; k = tile->links[k].next) {
          const dtLink& link = tile->links[k];
          if (link.edge != j || link.ref == 0 || nn == kMaxNeighbours) continue;
          const dtMeshTile* ntile = nullptr;
          const dtPoly* npoly = nullptr;
          nav.getTileAndPolyByRefUnsafe(link.ref, &ntile, &npoly);
          (void)ntile;
          // dtQueryFilter::passFilter's test (Debian's library does not export it)
          if ((npoly->flags & filter.getIncludeFlags()) != 0 &&
              (npoly->flags & filter.getExcludeFlags()) == 0) {
            neighbours[nn++] = link.ref;
          }
        }
        float s = 0, t = 0;
        const bool crosses = dtIntersectSegSeg2D(vj, vi, a, b, s, t) && s >= 0 && s <= 1 &&
                             t >= 0 && t <= 1;
        if (nn == 0) {
          // a boundary edge the segment crosses: a candidate end at the crossing
          if (!crosses) continue;
          float p[3];
          dtVlerp(p, vj, vi, s);
          const float d = dtVdist2DSqr(p, b);
          if (d < best_dist) {
            dtVcopy(best, p);
            best_dist = d;
            best_ref = cur;
          }
          continue;
        }
        for (int k = 0; k < nn; ++k) {
          const int n = node(neighbours[k]);
          if (n < 0 || closed[n]) continue;
          float tseg = 0;
          if (dtDistancePtSegSqr2D(centre, vj, vi, tseg) > radius_sq) continue;
          if (!crosses) continue;
          if (tail - head < kMoveMaxQueue) {
            closed[n] = true;
            queue[tail++] = neighbours[k];
          }
        }
      }
    }
    if (!best_ref) return 0;
    dtVcopy(out, best);
    return best_ref;
  }
};

// Prepared targets: grouped by polygon, each group's points in one run of `points`.
struct NavGoals::Impl {
  struct Group {
    dtPolyRef ref = 0;
    int island = -1;
    size_t begin = 0, end = 0;   // into points
  };
  std::vector<Group> groups;
  std::vector<Eigen::Vector3f> points;  // on the navmesh
  // habitat's view of the same targets, in the order given: each snapped in its box
  struct HabitatTarget {
    dtPolyRef ref = 0;
    int island = -1;
    Eigen::Vector3f snapped;    // on the polygon (findNearestPoly's point)
    Eigen::Vector3f requested;  // the target, at the polygon's height when over it
    Eigen::Vector2f end;        // x/z of where a straight path to it ends: requested put on
                                // its polygon (Detour's closestPointOnPolyBoundary)
    int poly = -1;              // global index of ref
    bool regular = false;       // the straight paths end at `requested` itself
  };
  std::vector<HabitatTarget> habitat;
  bool habitat_all = true;      // every target snapped
};

NavGoals::NavGoals() = default;
NavGoals::~NavGoals() = default;
NavGoals::NavGoals(const NavGoals&) = default;
NavGoals& NavGoals::operator=(const NavGoals&) = default;
size_t NavGoals::size() const { return impl_ ? impl_->points.size() : 0; }
bool NavGoals::all_snap_habitat() const { return impl_ && impl_->habitat_all; }
size_t NavGoals::requested() const { return impl_ ? impl_->habitat.size() : 0; }

NavQuery::NavQuery(const NavMesh& navmesh) : navmesh_(navmesh), impl_(std::make_unique<Impl>()) {
  impl_->mesh = &navmesh_.impl();
  impl_->query.reset(dtAllocNavMeshQuery());
  ONAV_CHECK(impl_->query);
  ONAV_CHECK(!dtStatusFailed(impl_->query->init(navmesh_.impl().nav.get(), kMaxNodes)));
  impl_->corridor.resize(kMaxPathPolys);
  impl_->straight.resize(3 * 256);
  impl_->habitat_query.reset(dtAllocNavMeshQuery());
  ONAV_CHECK(impl_->habitat_query);
  ONAV_CHECK(!dtStatusFailed(impl_->habitat_query->init(navmesh_.impl().nav.get(), kHabitatMaxNodes)));
}

NavQuery::~NavQuery() = default;

std::optional<Eigen::Vector3f> NavQuery::snap(const Eigen::Vector3f& p, float horizontal,
                                              float vertical) const {
  Eigen::Vector3f on_nav, out;
  if (!impl_->nearest(p, horizontal, vertical, &on_nav, &out)) return std::nullopt;
  return out;
}

bool NavQuery::is_navigable(const Eigen::Vector3f& p, float vertical) const {
  // the nearest point in a box 1 mm wide: over a polygon it is p at the surface's height
  Eigen::Vector3f on_nav, out;
  if (!impl_->nearest(p, kOnMeshTolerance, vertical, &on_nav, &out)) return false;
  const float dx = out.x() - p.x(), dz = out.z() - p.z();
  return dx * dx + dz * dz <= kOnMeshTolerance * kOnMeshTolerance;
}

int NavQuery::island_of(const Eigen::Vector3f& p) const {
  Eigen::Vector3f on_nav, out;
  return navmesh_.impl().island_of(
      impl_->nearest(p, kSnapHorizontal, kSnapVertical, &on_nav, &out));
}

Path NavQuery::path(const Eigen::Vector3f& from, const Eigen::Vector3f& to) const {
  Path path;
  path.length = kInf;
  // snap both ends; different islands cannot be joined
  Eigen::Vector3f a, b, surface;
  const dtPolyRef ra = impl_->nearest(from, kSnapHorizontal, kSnapVertical, &a, &surface);
  const dtPolyRef rb = impl_->nearest(to, kSnapHorizontal, kSnapVertical, &b, &surface);
  if (!ra || !rb) return path;
  const NavMesh::Impl& m = navmesh_.impl();
  if (m.island_of(ra) != m.island_of(rb)) return path;
  path.length = impl_->path_length(ra, a, rb, b, &path.points);
  if (!std::isfinite(path.length)) path.points.clear();
  return path;
}

NavGoals NavQuery::prepare_goals(std::span<const Eigen::Vector3f> targets) const {
  // snap every target once; group them by polygon
  std::vector<std::pair<dtPolyRef, Eigen::Vector3f>> snapped;
  snapped.reserve(targets.size());
  Eigen::Vector3f on_nav, surface;
  for (const Eigen::Vector3f& t : targets) {
    const dtPolyRef ref = impl_->nearest(t, kSnapHorizontal, kSnapVertical, &on_nav, &surface);
    if (ref) snapped.emplace_back(ref, on_nav);
  }
  std::stable_sort(snapped.begin(), snapped.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  auto impl = std::make_shared<NavGoals::Impl>();
  const NavMesh::Impl& m = navmesh_.impl();
  for (const auto& [ref, point] : snapped) {
    if (impl->groups.empty() || impl->groups.back().ref != ref) {
      impl->groups.push_back({ref, m.island_of(ref), impl->points.size(), impl->points.size()});
    }
    impl->points.push_back(point);
    impl->groups.back().end = impl->points.size();
  }
  // habitat's snapping of the same targets: one that fails makes its distance +inf
  impl->habitat.reserve(targets.size());
  for (const Eigen::Vector3f& t : targets) {
    NavGoals::Impl::HabitatTarget& h = impl->habitat.emplace_back();
    h.ref = impl_->project(t, &h.snapped);
    h.island = m.island_of(h.ref);
    h.requested = h.ref ? impl_->lift(h.ref, t) : t;
    if (!h.ref) {
      impl->habitat_all = false;
      continue;
    }
    float end[3];
    const bool clamped = dtStatusSucceed(impl_->query->closestPointOnPolyBoundary(h.ref, h.requested.data(), end));
    if (!clamped) dtVcopy(end, h.requested.data());
    h.end = Eigen::Vector2f(end[0], end[2]);
    h.poly = m.global_index(h.ref);
    // a straight path to it ends at the requested point itself: the straight line to it
    // bounds every path there
    h.regular = clamped && Eigen::Vector3f(end[0], end[1], end[2]) == h.requested;
  }
  NavGoals goals;
  goals.impl_ = std::move(impl);
  return goals;
}

std::optional<Eigen::Vector3f> NavQuery::navmesh_point(const Eigen::Vector3f& p) const {
  // findNearestPoly's point is p's x/z at the detail height when p lies over the polygon
  Eigen::Vector3f out;
  if (!impl_->project(p, &out)) return std::nullopt;
  return out;
}

Eigen::Vector3f NavQuery::try_step(const Eigen::Vector3f& from, const Eigen::Vector3f& to,
                                   bool sliding) const {
  const NavMesh::Impl& m = navmesh_.impl();
  // both ends must snap, onto one island
  Eigen::Vector3f start, ignored;
  const dtPolyRef ra = impl_->project(from, &start);
  const dtPolyRef rb = impl_->project(to, &ignored);
  if (!ra || !rb || m.island_of(ra) != m.island_of(rb)) return from;

  // the search over the polygons
  float end[3];
  dtPolyRef last = 0;
  if (sliding) {
    dtPolyRef visited[kHabitatMaxPolys];
    int n = 0;
    impl_->query->moveAlongSurface(ra, start.data(), to.data(), &impl_->filter, end, visited, &n,
                                   kHabitatMaxPolys);
    if (n == 0) return from;
    last = visited[n - 1];
  } else {
    last = impl_->move_no_sliding(ra, start.data(), to.data(), end);
    if (!last) return from;
  }

  // the end at its polygon's height (the nearest point of its detail mesh on an edge Detour
  // does not count as inside)
  float h = 0;
  if (dtStatusSucceed(impl_->query->getPolyHeight(last, end, &h))) {
    end[1] = h;
  } else {
    float closest[3];
    if (dtStatusSucceed(impl_->query->closestPointOnPoly(last, end, closest, nullptr))) {
      end[1] = closest[1];
    }
  }
  Eigen::Vector3f result(end[0], end[1], end[2]);

  // an end on an edge shared with another island (an infinitely thin wall): nudged towards
  // the centre of its polygon, as tryStep does
  if (m.island_of(impl_->project(result, &ignored)) != m.island_of(ra)) {
    const dtMeshTile* tile = nullptr;
    const dtPoly* poly = nullptr;
    m.nav->getTileAndPolyByRefUnsafe(last, &tile, &poly);
    Eigen::Vector3f centre = Eigen::Vector3f::Zero();
    for (int i = 0; i < poly->vertCount; ++i) centre += Eigen::Vector3f(&tile->verts[poly->verts[i] * 3]);
    centre /= static_cast<float>(poly->vertCount);
    result += kHabitatNudge * (centre - result).normalized();
  }
  return result;
}

float NavQuery::habitat_geodesic_distance(const Eigen::Vector3f& from, const NavGoals& goals) const {
  return habitat_geodesic(from, goals, true);
}

float NavQuery::habitat_geodesic_distance_unpruned(const Eigen::Vector3f& from,
                                                   const NavGoals& goals) const {
  return habitat_geodesic(from, goals, false);
}

float NavQuery::habitat_geodesic(const Eigen::Vector3f& from, const NavGoals& goals,
                                 bool link_bound) const {
  // no targets, or any that did not snap: +inf
  if (!goals.impl_ || goals.impl_->habitat.empty() || !goals.impl_->habitat_all) return kInf;
  Eigen::Vector3f start_on_poly;
  const dtPolyRef ra = impl_->project(from, &start_on_poly);
  if (!ra) return kInf;
  const Eigen::Vector3f start = impl_->lift(ra, from);
  const NavMesh::Impl& m = navmesh_.impl();
  const std::vector<NavGoals::Impl::HabitatTarget>& targets = goals.impl_->habitat;

  // each target's straight-line distance, a lower bound of any path to it; habitat's loop
  // meets them in the order of (distance, index): key[i] < key[j] when i comes before j
  std::vector<std::pair<float, size_t>>& key = impl_->habitat_keys;
  // room for every target in each buffer, so that a step after an episode's first query (its
  // reset's) allocates nothing whichever branch it takes
  for (auto* buffer : {&key, &impl_->habitat_candidates, &impl_->habitat_irregular}) buffer->reserve(targets.size());
  impl_->habitat_length.reserve(targets.size());
  key.clear();
  for (size_t i = 0; i < targets.size(); ++i) key.emplace_back((targets[i].requested - start).norm(), i);

  // the straight paths start where Detour puts `start` on its polygon
  float clamped[3];
  if (dtStatusFailed(impl_->query->closestPointOnPolyBoundary(ra, start.data(), clamped))) {
    dtVcopy(clamped, start.data());
  }
  const Eigen::Vector2f from_xz(clamped[0], clamped[2]);

  dtNavMeshQuery& q = *impl_->habitat_query;
  // the same point at both ends (Eigen's isApprox): a path of length 0
  auto same_point = [&](const NavGoals::Impl::HabitatTarget& t) {
    const float d2 = (start_on_poly - t.snapped).squaredNorm();
    return d2 <= kApproxPrecision * kApproxPrecision *
                     std::min(start_on_poly.squaredNorm(), t.snapped.squaredNorm());
  };
  // habitat's path to one target: the corridor between the snapped points (complete, within
  // the limits, or nothing), then the straight path between the requested points; +inf when
  // either fails
  auto length_to = [&](const NavGoals::Impl::HabitatTarget& t) {
    int n = 0;
    if (q.findPath(ra, t.ref, start_on_poly.data(), t.snapped.data(), &impl_->filter,
                   impl_->habitat_corridor.data(), &n, kHabitatMaxPolys) != DT_SUCCESS ||
        n == 0) {
      return kInf;
    }
    int ns = 0;
    if (q.findStraightPath(start.data(), t.requested.data(), impl_->habitat_corridor.data(), n,
                           impl_->habitat_straight.data(), nullptr, nullptr, &ns,
                           kHabitatMaxPolys) != DT_SUCCESS ||
        ns == 0) {
      return kInf;
    }
    float length = 0;
    for (int k = 0; k + 1 < ns; ++k) {
      length += (Eigen::Vector3f(&impl_->habitat_straight[static_cast<size_t>(3 * (k + 1))]) -
                 Eigen::Vector3f(&impl_->habitat_straight[static_cast<size_t>(3 * k)]))
                    .norm();
    }
    return length;
  };
  const int island = m.island_of(ra);

  // A target is regular when its straight paths end at its requested point (it lies over its
  // polygon, as view points mostly do) and the start lies over its own: then the straight line
  // bounds every path to it, so whether habitat's loop searches it or skips it never changes
  // the result. Habitat's answer is then the shortest path of all regular targets, found in any
  // order (here nearest lower bound first: the larger of the straight line and the link
  // graph's), with the irregular targets (a view point on a polygon's edge, whose path ends at
  // the edge's height) played in habitat's order against what habitat's best was when it met
  // them. Far fewer corridors; the same distance. (Strictly, up to float rounding: a path whose
  // corners lie within ~1e-6 m of its straight line could sum a hair below it, and habitat would
  // then skip it only if its best fell in that hair's width; never seen on 12 houses x 1,000
  // points.)
  const bool start_regular = Eigen::Vector3f(clamped[0], clamped[1], clamped[2]) == start;
  if (link_bound && start_regular) {
    std::vector<float>& length = impl_->habitat_length;  // (target) its path, NaN until searched
    length.assign(targets.size(), std::numeric_limits<float>::quiet_NaN());
    auto path_of = [&](size_t i) {
      if (std::isnan(length[i])) {
        const NavGoals::Impl::HabitatTarget& t = targets[i];
        length[i] = same_point(t) ? 0.0f : t.island == island ? length_to(t) : kInf;
      }
      return length[i];
    };
    // a first path, from the regular targets on the start's island in habitat's order (the
    // first of them mostly has one): the link graph's search reaches that far
    float limit = kInf;
    {
      size_t first = targets.size();
      for (size_t i = 0; i < targets.size(); ++i) {
        if (targets[i].regular && targets[i].island == island && (first == targets.size() || key[i] < key[first])) first = i;
      }
      if (first < targets.size()) limit = path_of(first);
      if (!std::isfinite(limit) && first < targets.size()) {
        std::vector<std::pair<float, size_t>>& rest = impl_->habitat_candidates;
        rest.clear();
        for (size_t i = 0; i < targets.size(); ++i) {
          if (targets[i].regular && targets[i].island == island) rest.push_back(key[i]);
        }
        std::sort(rest.begin(), rest.end());
        for (size_t r = 1; r < rest.size() && !std::isfinite(limit); ++r) limit = path_of(rest[r].second);
      }
    }
    if (std::isfinite(limit)) {
      // beyond the search's reach a bound exceeds the best by more than the margin
      const float reach = limit + 2 * kLinkBoundMargin;
      impl_->search_bounds(m.global_index(ra), from_xz, reach);
      // the regular targets by their lower bound (then habitat's order), those up to the first
      // path (no shorter one lies beyond), all of them only when an irregular target needs it
      std::vector<std::pair<float, size_t>>& regular = impl_->habitat_candidates;  // (bound, target)
      auto collect = [&](bool all) {
        regular.clear();
        for (size_t i = 0; i < targets.size(); ++i) {
          const NavGoals::Impl::HabitatTarget& t = targets[i];
          if (!t.regular || (!all && key[i].first > limit + kLinkBoundMargin)) continue;
          const float link = t.island == island ? impl_->bound_to(t.poly, t.end) : kInf;
          const float bound = same_point(t) ? 0.0f : std::max(key[i].first, std::min(link, reach));
          if (all || bound <= limit + kLinkBoundMargin) regular.emplace_back(bound, i);
        }
        std::sort(regular.begin(), regular.end(), [&](const auto& x, const auto& y) {
          return x.first < y.first || (x.first == y.first && key[x.second] < key[y.second]);
        });
      };
      collect(false);
      bool collected_all = false;
      // the shortest of them all, and the first of those in habitat's order
      float best_regular = kInf;
      size_t best = targets.size();
      for (const auto& [bound, i] : regular) {
        if (bound > best_regular + kLinkBoundMargin) break;
        const float l = path_of(i);
        if (l < best_regular || (l == best_regular && best < targets.size() && key[i] < key[best])) {
          best_regular = l;
          best = i;
        }
      }
      // whether a regular target before `before` in habitat's order has a path shorter than
      // `than`: the shortest one, mostly
      auto shorter_before = [&](size_t before, float than) {
        if (best < targets.size() && key[best] < key[before] && best_regular < than) return true;
        if (than > limit && !collected_all) {
          collect(true);
          collected_all = true;
        }
        for (const auto& [bound, i] : regular) {
          if (bound > than + kLinkBoundMargin) return false;
          if (key[i] < key[before] && path_of(i) < than) return true;
        }
        return false;
      };
      // the irregular ones as habitat's loop meets them: searched unless their straight line
      // exceeds its best then, the shortest of the searched irregular ones and of every regular
      // one before
      std::vector<std::pair<float, size_t>>& irregular = impl_->habitat_irregular;
      irregular.clear();
      for (size_t i = 0; i < targets.size(); ++i) {
        if (!targets[i].regular) irregular.push_back(key[i]);
      }
      std::sort(irregular.begin(), irregular.end());
      float best_irregular = kInf;
      for (const auto& [e, i] : irregular) {
        if (e > best_irregular) continue;
        if (e > best_regular && shorter_before(i, e)) continue;
        best_irregular = std::min(best_irregular, path_of(i));
      }
      return std::min(best_regular, best_irregular);
    }
  }

  // Otherwise habitat's loop as written, in its order; once a path is found it also skips a
  // target by the link graph's bound. That bound never exceeds the length of a path Detour
  // strings along any corridor, so a target it skips could not have lowered the best (nor
  // changed which later targets habitat's straight-line bound skips).
  std::vector<std::pair<float, size_t>>& order = key;
  std::sort(order.begin(), order.end());
  bool searched = false;
  float best = kInf;
  for (const auto& [bound, i] : order) {
    if (bound > best) continue;
    const NavGoals::Impl::HabitatTarget& t = targets[i];
    if (same_point(t)) {
      best = std::min(best, 0.0f);
      continue;
    }
    if (island != t.island) continue;
    if (link_bound && std::isfinite(best)) {
      if (!searched) {
        impl_->search_bounds(m.global_index(ra), from_xz, best + kLinkBoundMargin);
        searched = true;
      }
      if (impl_->bound_to(t.poly, t.end) > best + kLinkBoundMargin) continue;
    }
    best = std::min(best, length_to(t));
  }
  return best;
}

float NavQuery::geodesic_distance(const Eigen::Vector3f& from,
                                  std::span<const Eigen::Vector3f> targets) const {
  return geodesic_distance(from, prepare_goals(targets));
}

float NavQuery::geodesic_distance(const Eigen::Vector3f& from, const NavGoals& goals) const {
  Eigen::Vector3f a, surface;
  const dtPolyRef ra = impl_->nearest(from, kSnapHorizontal, kSnapVertical, &a, &surface);
  if (!ra || goals.empty()) return kInf;
  const NavMesh::Impl& m = navmesh_.impl();
  const int island = m.island_of(ra);
  const NavGoals::Impl& g = *goals.impl_;

  // the groups on the start's island, by their nearest point (a lower bound of any path)
  std::vector<std::pair<float, size_t>>& order = impl_->group_order;
  order.clear();
  for (size_t k = 0; k < g.groups.size(); ++k) {
    const NavGoals::Impl::Group& group = g.groups[k];
    if (group.island != island) continue;
    float nearest = kInf;
    for (size_t i = group.begin; i < group.end; ++i) nearest = std::min(nearest, (g.points[i] - a).norm());
    order.emplace_back(nearest, k);
  }
  std::sort(order.begin(), order.end());

  // a path is never shorter than the straight line: stop once no target can beat the best;
  // one corridor per polygon, then a string-pull to each of its points. Within the corridor's
  // last polygon (convex) the string-pulled length is 1-Lipschitz in its end, so a point p
  // within |p - q| of a pulled point q is no shorter than D(q) - |p - q|: such points are
  // skipped when that bound, less a margin for the lengths being 3-D sums of a 2-D funnel's
  // corners (slopes), cannot beat the best (most of a goal's view points, on a distant goal)
  constexpr float kLipschitzMargin = 0.01f;  // m
  std::vector<std::pair<size_t, float>>& pulled = impl_->pulled;  // (point, its length)
  float best = kInf;
  for (const auto& [bound, k] : order) {
    if (bound >= best) break;
    const NavGoals::Impl::Group& group = g.groups[k];
    const int n = impl_->find_corridor(ra, a, group.ref, g.points[group.begin]);
    if (n == 0) continue;
    pulled.clear();
    for (size_t i = group.begin; i < group.end; ++i) {
      const Eigen::Vector3f& p = g.points[i];
      if ((p - a).norm() >= best) continue;
      bool beaten = false;
      for (const auto& [q, dq] : pulled) {
        if (dq - (p - g.points[q]).norm() - kLipschitzMargin >= best) {
          beaten = true;
          break;
        }
      }
      if (beaten) continue;
      const float d = impl_->straight_length(a, p, n, nullptr);
      if (d < kInf) pulled.emplace_back(i, d);
      best = std::min(best, d);
    }
  }
  return best;
}

std::optional<Eigen::Vector3f> NavQuery::random_point(std::mt19937_64* rng, int island) const {
  const NavMesh::Impl& m = navmesh_.impl();
  ONAV_CHECK(island < static_cast<int>(m.island_area.size()));
  const std::vector<double>& cum = island >= 0 ? m.island_cumulative[static_cast<size_t>(island)]
                                               : m.cumulative_area;
  if (cum.empty() || !(cum.back() > 0)) return std::nullopt;

  // a polygon by area, then a uniform point in it
  const double u = uniform01(rng) * cum.back();
  const auto k = static_cast<size_t>(
      std::min<std::ptrdiff_t>(std::upper_bound(cum.begin(), cum.end(), u) - cum.begin(),
                               static_cast<std::ptrdiff_t>(cum.size()) - 1));
  const int g = island >= 0 ? m.island_polys[static_cast<size_t>(island)][k] : static_cast<int>(k);
  const dtPolyRef ref = m.poly_ref[static_cast<size_t>(g)];
  const dtMeshTile* tile = nullptr;
  const dtPoly* poly = nullptr;
  m.nav->getTileAndPolyByRefUnsafe(ref, &tile, &poly);
  float verts[3 * DT_VERTS_PER_POLYGON];
  for (int j = 0; j < poly->vertCount; ++j) {
    dtVcopy(&verts[3 * j], &tile->verts[poly->verts[j] * 3]);
  }
  const auto s = static_cast<float>(uniform01(rng));
  const auto t = static_cast<float>(uniform01(rng));
  float scratch[DT_VERTS_PER_POLYGON];
  float pt[3];
  dtRandomPointInConvexPoly(verts, poly->vertCount, scratch, s, t, pt);

  // the height of the detail mesh there, then of the scene's surface under it
  float h = 0;
  if (dtStatusSucceed(impl_->query->getPolyHeight(ref, pt, &h))) {
    pt[1] = h;
  } else {
    float closest[3];
    impl_->query->closestPointOnPoly(ref, pt, closest, nullptr);
    dtVcopy(pt, closest);
  }
  return m.on_surface(Eigen::Vector3f(pt[0], pt[1], pt[2]));
}

}  // namespace onav::sim
