#include "server/sim/body.h"

#include <ode/ode.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "common/check.h"
#include "server/sim/navmesh.h"
#include "server/sim/scene.h"

namespace onav::sim {

namespace {

static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float), "positions are passed as float[3]");
static_assert(sizeof(dTriIndex) == sizeof(uint32_t), "ODE built with 32-bit trimesh indices");

// the sweep samples the segment at most this far apart, then bisects to kBisectTolerance
constexpr float kSampleStep = 0.02f;       // metres
constexpr float kBisectTolerance = 1e-3f;  // metres
// contacts shallower than this are touching, not overlapping
constexpr dReal kMinDepth = 1e-4;
constexpr int kMaxContacts = 16;
// how far above or below a sample the floor (the surface under the navmesh) is searched for
constexpr float kFloorSearch = 0.5f;   // metres
// is_navigable's horizontal tolerance, used for the floor's own snap
constexpr float kOnMesh = 1e-3f;       // metres
// the navmesh boundary's normal is found from a point this far past the stop
constexpr float kBoundaryProbe = 0.02f;  // metres
// a slide shorter than this is not attempted
constexpr float kMinSlide = 1e-4f;     // metres

// ODE's library state: initialized once per process; collision data allocated per thread.
// Without ODE_EXT_mt_collisions (the Debian build) the trimesh colliders share one global
// cache, so collisions are serialized by a process-wide mutex.
std::once_flag g_ode_once;
bool g_mt_collisions = false;
std::mutex g_collide_mutex;

void ensure_ode_thread() {
  std::call_once(g_ode_once, [] {
    ONAV_CHECK_MSG(dInitODE2(0) != 0, "dInitODE2 failed");
    g_mt_collisions = dCheckConfiguration("ODE_EXT_mt_collisions") != 0;
  });
  thread_local bool allocated = false;
  if (!allocated) {
    ONAV_CHECK_MSG(dAllocateODEDataForThread(dAllocateMaskAll) != 0,
                   "dAllocateODEDataForThread failed");
    allocated = true;
  }
}

Eigen::Vector3f horizontal(Eigen::Vector3f v) {
  v.y() = 0;
  return v;
}

}  // namespace

struct BodyWorld::Impl {
  dTriMeshDataID data = nullptr;
  // the triangle indices ODE reads (ODE keeps pointers: these and the scene's positions must
  // live as long as the data): the scene's own, or both windings for open scans
  std::vector<dTriIndex> indices;

  ~Impl() {
    if (data) dGeomTriMeshDataDestroy(data);
  }
};

BodyWorld::BodyWorld(const Scene& scene, BodyParams params)
    : scene_(scene), params_(params), impl_(std::make_unique<Impl>()) {
  if (!(params_.radius > 0) || !(params_.step_height >= 0) ||
      !(params_.height > params_.step_height)) {
    throw Error("body parameters: need radius > 0 and height > step_height >= 0, got radius " +
                std::to_string(params_.radius) + ", height " + std::to_string(params_.height) +
                ", step_height " + std::to_string(params_.step_height));
  }
  const std::vector<Eigen::Vector3f>& positions = scene.all_positions();
  const std::vector<uint32_t>& indices = scene.all_indices();
  if (positions.empty() || indices.empty()) {
    throw Error("body: scene " + scene.name() + " has no triangles to collide with");
  }
  ensure_ode_thread();

  // ODE's cylinder-trimesh collider ignores triangles seen from behind: closed geometry is
  // used as it is, open scans (mixed winding) get each triangle in both windings
  impl_->indices.assign(indices.begin(), indices.end());
  if (!scene.data().closed_geometry) {
    impl_->indices.reserve(2 * indices.size());
    for (size_t t = 0; t + 2 < indices.size(); t += 3) {
      impl_->indices.insert(impl_->indices.end(), {indices[t], indices[t + 2], indices[t + 1]});
    }
  }
  impl_->data = dGeomTriMeshDataCreate();
  dGeomTriMeshDataBuildSingle(impl_->data, positions.data(), sizeof(Eigen::Vector3f),
                              static_cast<int>(positions.size()), impl_->indices.data(),
                              static_cast<int>(impl_->indices.size()), 3 * sizeof(dTriIndex));
}

BodyWorld::~BodyWorld() = default;

struct Body::Impl {
  dSpaceID space = nullptr;
  dGeomID mesh = nullptr;
  dGeomID cylinder = nullptr;
  dReal center_offset = 0;  // cylinder centre above the floor point, metres
  std::vector<dContactGeom> contacts = std::vector<dContactGeom>(kMaxContacts);

  ~Impl() {
    if (space) dSpaceDestroy(space);  // destroys the geoms it holds
  }

  // the contacts of the body standing at `floor`; only those deeper than kMinDepth
  int collide(const Eigen::Vector3f& floor) {
    dGeomSetPosition(cylinder, floor.x(), floor.y() + center_offset, floor.z());
    int n = 0;
    if (g_mt_collisions) {
      n = dCollide(cylinder, mesh, kMaxContacts, contacts.data(), sizeof(dContactGeom));
    } else {
      std::lock_guard<std::mutex> lock(g_collide_mutex);
      n = dCollide(cylinder, mesh, kMaxContacts, contacts.data(), sizeof(dContactGeom));
    }
    int deep = 0;
    for (int i = 0; i < n; ++i) {
      if (contacts[static_cast<size_t>(i)].depth > kMinDepth) {
        contacts[static_cast<size_t>(deep++)] = contacts[static_cast<size_t>(i)];
      }
    }
    return deep;
  }
};

Body::Body(const BodyWorld& world) : world_(world), impl_(std::make_unique<Impl>()) {
  ensure_ode_thread();
  const BodyParams& p = world_.params();
  impl_->space = dSimpleSpaceCreate(nullptr);
  impl_->mesh = dCreateTriMesh(impl_->space, world_.impl().data, nullptr, nullptr, nullptr);
  // ODE's cylinder axis is its local z: turn it onto y
  const dReal length = p.height - p.step_height;
  impl_->cylinder = dCreateCylinder(impl_->space, p.radius, length);
  dMatrix3 r;
  dRFromAxisAndAngle(r, 1, 0, 0, M_PI / 2);
  dGeomSetRotation(impl_->cylinder, r);
  impl_->center_offset = p.step_height + length / 2;
}

Body::~Body() = default;

bool Body::overlaps(const Eigen::Vector3f& position) const {
  ensure_ode_thread();
  return impl_->collide(position) > 0;
}

namespace {

enum class Sample { kValid, kOffMesh, kOverlap };

// one straight sweep's outcome
struct Sweep {
  Eigen::Vector3f end;       // the last valid floor point
  bool blocked = false;      // stopped before the full distance
  Sample cause = Sample::kValid;
  // the first invalid point found, at the height of the last valid one
  Eigen::Vector3f blocked_at = Eigen::Vector3f::Zero();
};

}  // namespace

MoveResult Body::move_forward(const AgentPose& pose, float distance, bool sliding,
                              const NavQuery& nav) const {
  ensure_ode_thread();
  MoveResult result;
  result.pose = pose;
  auto finish = [&](const Eigen::Vector3f& start) {
    result.moved = horizontal(result.pose.position - start).norm();
    result.collided = result.moved * result.moved + 1e-5f < distance * distance;
    return result;
  };

  // the floor under a point (the scene's surface where the navmesh is) and whether the body
  // may stand there: one snap in a 1 mm box, is_navigable's test
  auto check = [&](const Eigen::Vector3f& p, Eigen::Vector3f* floor) {
    const std::optional<Eigen::Vector3f> on = nav.snap(p, kOnMesh, kFloorSearch);
    if (!on) return Sample::kOffMesh;
    const float dx = on->x() - p.x(), dz = on->z() - p.z();
    if (dx * dx + dz * dz > kOnMesh * kOnMesh) return Sample::kOffMesh;
    *floor = Eigen::Vector3f(p.x(), on->y(), p.z());
    return impl_->collide(*floor) > 0 ? Sample::kOverlap : Sample::kValid;
  };

  // sweeps `length` metres along the unit horizontal `dir` from the valid floor point `from`
  auto sweep = [&](const Eigen::Vector3f& from, const Eigen::Vector3f& dir, float length) {
    Sweep s;
    s.end = from;
    const int n = std::max(1, static_cast<int>(std::ceil(length / kSampleStep)));
    float lo = 0;
    for (int i = 1; i <= n; ++i) {
      const float t = length * static_cast<float>(i) / static_cast<float>(n);
      Eigen::Vector3f floor;
      Eigen::Vector3f p = from + dir * t;
      p.y() = s.end.y();
      const Sample sample = check(p, &floor);
      if (sample == Sample::kValid) {
        s.end = floor;
        lo = t;
        continue;
      }
      // bisect between the last valid sample and this one
      float hi = t;
      Sample cause = sample;
      while (hi - lo > kBisectTolerance) {
        const float mid = 0.5f * (lo + hi);
        Eigen::Vector3f q = from + dir * mid;
        q.y() = s.end.y();
        const Sample m = check(q, &floor);
        if (m == Sample::kValid) {
          s.end = floor;
          lo = mid;
        } else {
          hi = mid;
          cause = m;
        }
      }
      s.blocked = true;
      s.cause = cause;
      s.blocked_at = from + dir * hi;
      s.blocked_at.y() = s.end.y();
      break;
    }
    return s;
  };

  // the horizontal heading of the body's -z
  const Eigen::Vector3f start = pose.position;
  Eigen::Vector3f dir = horizontal(pose.rotation * Eigen::Vector3f(0, 0, -1));
  if (!(distance > 0) || dir.norm() < 1e-6f) return finish(start);
  dir.normalize();

  // a start that is off the navmesh or inside geometry does not move
  Eigen::Vector3f floor;
  if (check(start, &floor) != Sample::kValid) {
    result.collided = true;
    result.moved = 0;
    return result;
  }

  Sweep s = sweep(floor, dir, distance);
  if (s.blocked && sliding) {
    // the obstacle's horizontal normal: from the contacts, or towards the navmesh from past
    // its boundary
    Eigen::Vector3f normal = Eigen::Vector3f::Zero();
    if (s.cause == Sample::kOverlap) {
      const int n = impl_->collide(s.blocked_at);
      for (int i = 0; i < n; ++i) {
        const dContactGeom& c = impl_->contacts[static_cast<size_t>(i)];
        const Eigen::Vector3f n_xz(static_cast<float>(c.normal[0]), 0,
                                   static_cast<float>(c.normal[2]));
        normal += static_cast<float>(c.depth) * n_xz;
      }
    } else {
      const Eigen::Vector3f out = s.blocked_at + dir * kBoundaryProbe;
      if (const std::optional<Eigen::Vector3f> in = nav.snap(out, 0.25f, kFloorSearch)) {
        normal = horizontal(*in - out);
      }
    }

    // the blocked remainder projected onto the tangent, tried once
    if (normal.norm() > 1e-6f) {
      normal.normalize();
      if (normal.dot(dir) > 0) normal = -normal;  // it opposes the motion that met it
      const float travelled = horizontal(s.end - floor).norm();
      const Eigen::Vector3f rest = dir * std::max(0.0f, distance - travelled);
      const Eigen::Vector3f slide = rest - rest.dot(normal) * normal;
      const float slide_len = slide.norm();
      if (slide_len > kMinSlide) {
        const Eigen::Vector3f slide_from = s.end;
        s = sweep(slide_from, slide / slide_len, slide_len);
      }
    }
  }

  // the end, its height snapped to the scene's surface under the navmesh
  Eigen::Vector3f end = s.end;
  if (const std::optional<Eigen::Vector3f> snapped = nav.snap(end, kOnMesh, kFloorSearch)) {
    end.y() = snapped->y();
  }
  result.pose.position = end;
  return finish(start);
}

}  // namespace onav::sim
