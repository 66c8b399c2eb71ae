#include "server/task/episode_generator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <map>
#include <random>
#include <string_view>

#include "common/categories.h"
#include "common/check.h"
#include "common/duration.h"
#include "common/hash.h"
#include "common/random.h"
#include "server/sim/house_generator.h"
#include "server/sim/navmesh.h"
#include "server/sim/pose.h"
#include "server/sim/scene_io.h"

namespace onav::task {

namespace {

// how far above or below the level's floor a navmesh point may lie to count as on it
constexpr float kFloorTolerance = 0.5f;
// view points closer than this are one point (two candidates snapped to one edge point)
constexpr float kSamePoint = 1e-3f;

constexpr float kPi = std::numbers::pi_v<float>;

size_t uniform_index(std::mt19937_64* rng, size_t n) {
  // rejection sampling: unbiased and the same on every machine
  const uint64_t limit = std::numeric_limits<uint64_t>::max() - std::numeric_limits<uint64_t>::max() % n;
  uint64_t x = (*rng)();
  while (x >= limit) x = (*rng)();
  return static_cast<size_t>(x % n);
}

// horizontal (x, z) distance from a point to a box's footprint; 0 inside it
float horizontal_distance(const Eigen::AlignedBox3f& box, const Eigen::Vector3f& p) {
  const float dx = std::max({box.min().x() - p.x(), 0.0f, p.x() - box.max().x()});
  const float dz = std::max({box.min().z() - p.z(), 0.0f, p.z() - box.max().z()});
  return std::hypot(dx, dz);
}

bool inside_footprint(const Eigen::AlignedBox3f& box, const Eigen::Vector3f& p) {
  return p.x() > box.min().x() && p.x() < box.max().x() && p.z() > box.min().z() &&
         p.z() < box.max().z();
}

// the rotation about +y whose -z axis points from `from` towards `to` (horizontally)
Eigen::Quaternionf facing(const Eigen::Vector3f& from, const Eigen::Vector3f& to) {
  const float dx = to.x() - from.x(), dz = to.z() - from.z();
  const float yaw = std::atan2(-dx, -dz);
  return Eigen::Quaternionf(std::cos(yaw / 2), 0, std::sin(yaw / 2), 0);
}

std::string format(const char* fmt, auto... args) {
  char buffer[512];
  std::snprintf(buffer, sizeof buffer, fmt, args...);
  return buffer;
}

}  // namespace

std::vector<ViewPoint> view_points(const sim::Scene& scene, const sim::Instance& instance,
                                   sim::Renderer* renderer, const ViewPointOptions& options) {
  ONAV_CHECK(renderer != nullptr);
  ONAV_CHECK(options.grid > 0 && options.max_distance >= 0);
  ONAV_CHECK(options.render_width > 0 && options.render_height > 0);
  std::vector<ViewPoint> points;
  const int island = scene.navmesh().largest_island();
  const Eigen::AlignedBox3f& box = instance.bounds;
  if (island < 0 || box.isEmpty()) return points;

  // the floor of the level the object stands on
  const std::span<const sim::Level> levels = scene.levels();
  const float floor_y = levels.empty()
                            ? box.min().y()
                            : levels[static_cast<size_t>(scene.level_at(box.min().y()))].floor_y;

  // the grid (aligned to the world's, so neighbouring objects share points) over the box
  // grown by max_distance
  const float g = options.grid, half = options.grid / 2;
  const auto lo = [&](float v) { return static_cast<long>(std::ceil((v - options.max_distance) / g)); };
  const auto hi = [&](float v) { return static_cast<long>(std::floor((v + options.max_distance) / g)); };
  const long ix0 = lo(box.min().x()), ix1 = hi(box.max().x());
  const long iz0 = lo(box.min().z()), iz1 = hi(box.max().z());

  sim::NavQuery nav(scene.navmesh());
  sim::CameraSpec camera;
  camera.width = options.render_width;
  camera.height = options.render_height;
  camera.hfov = sim::kDefaultHfovRad;
  sim::Frame frame;
  const Eigen::Vector3f centre = box.center();
  const double pixels = static_cast<double>(camera.width) * camera.height;

  for (long ix = ix0; ix <= ix1; ++ix) {
    for (long iz = iz0; iz <= iz1; ++iz) {
      const Eigen::Vector3f candidate(static_cast<float>(ix) * g, floor_y, static_cast<float>(iz) * g);
      if (horizontal_distance(box, candidate) > options.max_distance + half) continue;

      // the navmesh near the candidate: on it, on the level, on the main island
      const std::optional<Eigen::Vector3f> snapped = nav.snap(candidate, half, kFloorTolerance);
      if (!snapped) continue;
      const Eigen::Vector3f p = *snapped;
      if (std::hypot(p.x() - candidate.x(), p.z() - candidate.z()) > half + 1e-4f) continue;
      if (horizontal_distance(box, p) > options.max_distance || inside_footprint(box, p)) continue;
      if (nav.island_of(p) != island) continue;
      const bool duplicate = std::any_of(points.begin(), points.end(), [&](const ViewPoint& v) {
        return (v.position - p).squaredNorm() < kSamePoint * kSamePoint;
      });
      if (duplicate) continue;

      // facing the object's centre, count its pixels
      const sim::AgentPose pose{p, facing(p, centre)};
      renderer->render(scene, sim::camera_pose(pose, 0, sim::kCameraHeight), camera,
                       sim::kInstanceIds, &frame);
      const auto seen = std::count(frame.ids.begin(), frame.ids.end(), instance.id);
      const auto fraction = static_cast<float>(static_cast<double>(seen) / pixels);
      if (seen == 0 || fraction < options.min_visible_fraction) continue;
      points.push_back(ViewPoint{p, pose.rotation, fraction});
    }
  }
  return points;
}

std::vector<GoalObject> goal_objects(const sim::Scene& scene, sim::Renderer* renderer,
                                     const ViewPointOptions& options) {
  std::vector<GoalObject> goals;
  for (const sim::Instance& instance : scene.instances()) {
    if (instance.goal_category < 0) continue;
    std::vector<ViewPoint> points = view_points(scene, instance, renderer, options);
    if (points.empty()) continue;
    GoalObject goal;
    goal.object_id = instance.id;
    goal.object_name = instance.name;
    goal.object_category = std::string(onav::goal_category_name(instance.goal_category));
    goal.position = instance.bounds.center();
    goal.view_points = std::move(points);
    goal.extra_json = "{}";
    goals.push_back(std::move(goal));
  }
  return goals;
}

std::vector<Episode> generate_episodes(const sim::Scene& scene, const std::string& scene_id,
                                       const std::vector<GoalObject>& goals,
                                       const EpisodeOptions& options) {
  std::vector<Episode> episodes;
  const int island = scene.navmesh().largest_island();
  if (options.episodes <= 0 || island < 0) return episodes;

  // the categories with view points, each with its goals' view points (sorted by name, so
  // that the order of `goals` does not matter)
  struct Category {
    std::string name;
    std::vector<const GoalObject*> goals;
    std::vector<Eigen::Vector3f> points;        // every view point of every goal
    std::vector<size_t> first_point;            // goals[i]'s points start here
  };
  std::map<std::string, Category> by_name;
  for (const GoalObject& goal : goals) {
    if (goal.view_points.empty()) continue;
    Category& c = by_name[goal.object_category];
    c.name = goal.object_category;
    c.goals.push_back(&goal);
    c.first_point.push_back(c.points.size());
    for (const ViewPoint& v : goal.view_points) c.points.push_back(v.position);
  }
  if (by_name.empty()) return episodes;
  std::vector<const Category*> order;
  for (const auto& [name, c] : by_name) order.push_back(&c);

  // one generator per scene, from the run's seed and the scene id; the round-robin order
  std::mt19937_64 rng(mix64(options.seed ^ mix64(fnv1a64(scene_id))));
  for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[uniform_index(&rng, i)]);

  sim::NavQuery nav(scene.navmesh());
  const auto clear_around = [&](const Eigen::Vector3f& p) {
    if (options.min_start_clearance <= 0) return true;
    for (int k = 0; k < 8; ++k) {
      const float a = static_cast<float>(k) * kPi / 4;
      const Eigen::Vector3f q = p + options.min_start_clearance *
                                        Eigen::Vector3f(std::cos(a), 0, std::sin(a));
      if (!nav.is_navigable(q)) return false;
    }
    return true;
  };

  for (int k = 0; k < options.episodes; ++k) {
    const Category& category = *order[static_cast<size_t>(k) % order.size()];
    for (int attempt = 0; attempt < options.max_attempts_per_episode; ++attempt) {
      // a start on the main island and a heading; the file holds the navmesh's point there
      // (habitat's files do, and reset plays it exactly), and the distances are from it
      const std::optional<Eigen::Vector3f> surface = nav.random_point(&rng, island);
      if (!surface) break;
      const float yaw = static_cast<float>((2 * uniform01(&rng) - 1) * kPi);
      if (!clear_around(*surface)) continue;
      const std::optional<Eigen::Vector3f> start = nav.navmesh_point(*surface);
      if (!start) continue;

      // the distance filters, against the nearest view point of the category
      const float geodesic = nav.geodesic_distance(*start, category.points);
      if (!(geodesic >= options.min_geodesic && geodesic <= options.max_geodesic)) continue;
      float euclid = std::numeric_limits<float>::infinity();
      for (const Eigen::Vector3f& q : category.points) euclid = std::min(euclid, (q - *start).norm());
      if (!(euclid > 0) || geodesic / euclid < options.min_geodesic_ratio) continue;

      // which goal the nearest view point belongs to
      const GoalObject* closest = category.goals.front();
      if (category.goals.size() > 1) {
        float best = std::numeric_limits<float>::infinity();
        for (size_t g = 0; g < category.goals.size(); ++g) {
          const size_t end = g + 1 < category.goals.size() ? category.first_point[g + 1]
                                                           : category.points.size();
          const std::span<const Eigen::Vector3f> points(category.points.data() + category.first_point[g],
                                                        end - category.first_point[g]);
          const float d = nav.geodesic_distance(*start, points);
          if (d < best) {
            best = d;
            closest = category.goals[g];
          }
        }
      }

      Episode e;
      e.episode_id = scene.name() + ":" + std::to_string(k);
      e.scene_id = scene_id;
      e.start_position = *start;
      e.start_rotation = Eigen::Quaternionf(std::cos(yaw / 2), 0, std::sin(yaw / 2), 0);
      e.object_category = category.name;
      e.geodesic_distance = geodesic;
      e.euclidean_distance = euclid;
      e.closest_goal_object_id = closest->object_id;
      e.info_extra_json = "{}";
      e.extra_json = "{}";
      episodes.push_back(std::move(e));
      break;
    }
  }
  return episodes;
}

void generate_split(const std::filesystem::path& out, const SplitOptions& options,
                    sim::Renderer* renderer,
                    const std::function<void(const std::string&)>& progress) {
  ONAV_CHECK(renderer != nullptr);
  constexpr uint64_t kSplitStride = 1000000;  // scene seeds of consecutive splits
  struct Split {
    const char* name;
    int scenes;
    uint64_t first_seed;
  };
  const Split splits[] = {{"train", options.train_scenes, options.seed},
                          {"val", options.val_scenes, options.seed + kSplitStride},
                          {"test", options.test_scenes, options.seed + 2 * kSplitStride}};
  for (const Split& split : splits) {
    if (split.scenes < 0 || static_cast<uint64_t>(split.scenes) > kSplitStride) {
      throw Error(format("--%s-scenes: must be in 0..%llu, got %d", split.name,
                         static_cast<unsigned long long>(kSplitStride), split.scenes));
    }
  }
  if (options.episodes_per_scene < 1) {
    throw Error(format("--episodes-per-scene: must be at least 1, got %d", options.episodes_per_scene));
  }

  if (options.house.max_rooms < 2) {
    throw Error(format("--max-rooms: must be at least 2, got %d", options.house.max_rooms));
  }
  if (!(options.min_start_distance > 0) || !(options.max_start_distance > options.min_start_distance)) {
    throw Error(format("--min-start-distance %.2f, --max-start-distance %.2f: need 0 < min < max (metres)",
                       options.min_start_distance, options.max_start_distance));
  }
  const std::filesystem::path scenes_dir = out / "scenes";
  std::filesystem::create_directories(scenes_dir);
  EpisodeOptions episode_options;
  episode_options.episodes = options.episodes_per_scene;
  episode_options.seed = options.seed;
  episode_options.min_geodesic = options.min_start_distance;
  episode_options.max_geodesic = options.max_start_distance;

  for (const Split& split : splits) {
    if (split.scenes == 0) continue;
    Dataset dataset;
    for (int t = 0; t < onav::kNumGoalCategories; ++t) {
      const std::string name(onav::goal_category_name(t));
      dataset.category_to_task_category_id[name] = t;
      dataset.category_to_scene_category_id[name] = onav::goal_category_mpcat40(t);
    }
    dataset.scene_category_key = "category_to_mp3d_category_id";
    dataset.extra_json = "{}";

    for (int i = 0; i < split.scenes; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      // the scene: its files, then the model
      sim::SceneData data = sim::generate_house(split.first_seed + static_cast<uint64_t>(i), options.house);
      const std::string scene_id = data.name + ".glb";
      const std::filesystem::path glb = scenes_dir / scene_id;
      sim::write_scene(data, glb);
      const std::shared_ptr<const sim::Scene> scene = sim::Scene::build(std::move(data), {}, glb.string());

      // its goals and episodes
      const std::vector<GoalObject> goals = goal_objects(*scene, renderer, options.view_points);
      const auto t1 = std::chrono::steady_clock::now();
      std::vector<Episode> episodes = generate_episodes(*scene, scene_id, goals, episode_options);
      renderer->forget(*scene);
      const auto t2 = std::chrono::steady_clock::now();

      size_t points = 0;
      for (const GoalObject& goal : goals) {
        points += goal.view_points.size();
        dataset.goals_by_category[goals_key(scene_id, goal.object_category)].push_back(goal);
      }
      const size_t made = episodes.size();
      for (Episode& e : episodes) dataset.episodes.push_back(std::move(e));
      if (progress) {
        const size_t skipped = static_cast<size_t>(options.episodes_per_scene) - made;
        progress(format("%s [%d/%d] %s: %zu goal objects, %zu view points (%.1f s), %zu/%d episodes%s (%.1f s)",
                        split.name, i + 1, split.scenes, scene->name().c_str(), goals.size(), points,
                        seconds_between(t0, t1), made, options.episodes_per_scene,
                        skipped == 0   ? ""
                        : goals.empty() ? ", all skipped: no goal object has a view point"
                                        : format(", %zu skipped: no start met the distance filters in %d tries",
                                                 skipped, episode_options.max_attempts_per_episode)
                                              .c_str(),
                        seconds_between(t1, t2)));
      }
    }
    if (dataset.episodes.empty()) {
      throw Error(format("split %s: no episode could be generated in its %d scene(s)", split.name, split.scenes));
    }
    const std::filesystem::path file = out / "objectnav" / split.name / (std::string(split.name) + ".json.gz");
    std::filesystem::create_directories(file.parent_path());
    write_dataset(dataset, file, Layout::kSingleFile);
  }
}

}  // namespace onav::task
