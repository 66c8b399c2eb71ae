// The sim suite: rendering (against the naive one-draw baseline), geodesic queries, forward
// moves, on a generated house, from poses along walks through it.
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "server/sim/body.h"
#include "server/sim/house_generator.h"
#include "server/sim/navmesh.h"
#include "server/sim/renderer.h"
#include "server/sim/scene.h"
#include "tests/bench/bare_draw.h"
#include "tests/bench/bench.h"

namespace onav::bench {

namespace {

// Body poses every 0.25 m along shortest paths between random navigable points, facing along
// the path (what an agent's camera sees while it walks).
std::vector<sim::AgentPose> walk(const sim::NavQuery& nav, int island, size_t count, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<sim::AgentPose> poses;
  while (poses.size() < count) {
    const auto a = nav.random_point(&rng, island), b = nav.random_point(&rng, island);
    if (!a || !b) break;
    const sim::Path path = nav.path(*a, *b);
    if (!std::isfinite(path.length)) continue;
    for (size_t i = 1; i < path.points.size() && poses.size() < count; ++i) {
      const Eigen::Vector3f p = path.points[i - 1], q = path.points[i];
      const Eigen::Vector3f d = q - p;
      const float len = Eigen::Vector2f(d.x(), d.z()).norm();
      if (len < 1e-3f) continue;
      const float yaw = std::atan2(-d.x(), -d.z());
      for (float s = 0; s < len && poses.size() < count; s += 0.25f) {
        poses.push_back({p + d * (s / len), sim::yaw_rotation(yaw)});
      }
    }
  }
  return poses;
}

}  // namespace

int run_sim(const Options& options) {
  const std::string suite = "sim";
  const double budget = options.quick ? 2.0 : 8.0;  // seconds per measurement

  Clock::time_point t0 = Clock::now();
  sim::SceneData data = sim::generate_house(options.seed);
  emit(suite, "generate_house_ms", 1e3 * seconds_since(t0), "ms", data.name);
  t0 = Clock::now();
  const std::shared_ptr<const sim::Scene> scene = sim::Scene::build(std::move(data));
  emit(suite, "scene_build_ms", 1e3 * seconds_since(t0), "ms", "validation + navmesh");
  emit(suite, "scene_triangles", static_cast<double>(scene->triangle_count()), "triangles");
  std::fprintf(stderr, "onav-bench sim: %s, %zu instances, %zu triangles, %d navmesh polygons\n",
               scene->name().c_str(), scene->instances().size(), scene->triangle_count(),
               scene->navmesh().polygon_count());

  sim::NavQuery nav(scene->navmesh());
  const int island = scene->navmesh().largest_island();
  const std::vector<sim::AgentPose> poses = walk(nav, island, options.quick ? 200 : 600, options.seed);
  if (poses.empty()) {
    std::fprintf(stderr, "onav-bench sim: no navigable poses in %s\n", scene->name().c_str());
    return 1;
  }

  // rendering: colour + depth + ids read back, against one naive draw into RGBA8
  sim::Renderer renderer({}, Log::silent());
  std::fprintf(stderr, "onav-bench sim: renderer %s\n", renderer.description().c_str());
  renderer.upload(*scene);
  double fps_240 = 0, bare_240 = 0;
  for (const auto& [w, h] : {std::pair{320, 240}, std::pair{640, 480}}) {
    sim::CameraSpec camera;
    camera.width = w;
    camera.height = h;
    sim::Frame frame;
    size_t k = 0;
    double triangles = 0;
    int frames = 0;
    const double fps = rate([&] {
      renderer.render(*scene, sim::camera_pose(poses[k++ % poses.size()], 0), camera, sim::kAllOutputs, &frame);
      triangles += static_cast<double>(renderer.last_stats().triangles_drawn);
      ++frames;
    }, budget);
    const std::string size = std::to_string(h) + "x" + std::to_string(w);
    emit(suite, "render_" + size + "_fps", fps, "fps", "rgb + depth + ids read back");
    if (h == 240) {
      fps_240 = fps;
      emit(suite, "render_triangles_drawn_per_frame", triangles / frames, "triangles",
           "after frustum culling, of " + std::to_string(scene->triangle_count()));
      BareDraw bare;
      std::vector<uint8_t> rgba;
      k = 0;
      bare_240 = rate([&] {
        bare.render(*scene, sim::camera_pose(poses[k++ % poses.size()], 0), camera, &rgba);
      }, budget);
      emit(suite, "bare_egl_240x320_fps", bare_240, "fps",
           "all triangles, non-indexed, one draw, RGBA8 read back");
    }
  }
  emit(suite, "render_vs_bare", fps_240 / bare_240, "ratio", "render_240x320_fps / bare_egl_240x320_fps");

  // a scan's two passes: the same house with its geometry again as a textured render mesh
  // (a 1024 x 1024 texture, planar x/z coordinates), colour and depth from it, ids from the
  // instances, at the challenge's size, against the one lit pass above
  {
    sim::SceneData scan_data = scene->data();
    sim::Texture texture{1024, 1024, std::vector<uint8_t>(size_t{3} << 20)};
    for (size_t i = 0; i < texture.rgb.size(); ++i) texture.rgb[i] = static_cast<uint8_t>((i * 2654435761u) >> 24);
    scan_data.textures.push_back(std::move(texture));
    for (const sim::Mesh& m : scan_data.meshes) {
      sim::TexturedMesh t;
      t.positions = m.positions;
      t.indices = m.indices;
      t.texture = 0;
      for (const Eigen::Vector3f& p : m.positions) t.uvs.emplace_back(p.x() / 4, p.z() / 4);
      scan_data.render_meshes.push_back(std::move(t));
    }
    scan_data.closed_geometry = false;
    const std::shared_ptr<const sim::Scene> scan = sim::Scene::build(std::move(scan_data));
    sim::CameraSpec camera;
    sim::Frame frame;
    size_t k = 0;
    auto fps_of = [&](const sim::Scene& s) {
      k = 0;
      return rate([&] {
        renderer.render(s, sim::camera_pose(poses[k++ % poses.size()], 0), camera, sim::kAllOutputs, &frame);
      }, budget);
    };
    const double lit = fps_of(*scene), two_pass = fps_of(*scan);
    emit(suite, "render_scan_480x640_fps", two_pass, "fps",
         "textured render mesh (colour, depth) + instances (ids): two passes");
    emit(suite, "render_scan_vs_one_pass", two_pass / lit, "ratio",
         "render_scan_480x640_fps / the house's one pass, the same run");
  }

  // geodesic distance between random navigable points of the main island
  {
    std::mt19937_64 rng(options.seed + 1);
    std::vector<Eigen::Vector3f> points;
    for (int i = 0; i < 512; ++i) {
      if (auto p = nav.random_point(&rng, island)) points.push_back(*p);
    }
    size_t k = 0;
    float sink = 0;
    const double qps = rate([&] {
      const Eigen::Vector3f target[] = {points[(k + 1) % points.size()]};
      sink += nav.geodesic_distance(points[k % points.size()], target);
      k += 2;
    }, budget / 2, 50);
    emit(suite, "geodesic_qps", qps, "queries/s", "one target, random pairs on the main island");
    if (sink < 0) std::fprintf(stderr, "?\n");
  }

  // forward moves from the walk's poses, turned at random
  {
    sim::BodyWorld world(*scene);
    sim::Body body(world);
    std::mt19937_64 rng(options.seed + 2);
    std::uniform_real_distribution<float> yaw(-std::numbers::pi_v<float>, std::numbers::pi_v<float>);
    size_t k = 0;
    int collided = 0, moves = 0;
    const double per_s = rate([&] {
      sim::AgentPose pose = poses[k++ % poses.size()];
      pose.rotation = sim::yaw_rotation(yaw(rng));
      collided += body.move_forward(pose, 0.25f, false, nav).collided;
      ++moves;
    }, budget / 2, 50);
    emit(suite, "move_forward_per_s", per_s, "moves/s", "0.25 m, sliding off, random headings");
    emit(suite, "move_forward_collided_fraction", static_cast<double>(collided) / moves, "fraction");
  }
  return 0;
}

}  // namespace onav::bench
