// Real scenes (sim::generate_house), the real renderer (Mesa llvmpipe via EGL here) and the
// real navmesh, no mocks: view points, goal objects, episodes and a whole split on disk.
#include "server/task/episode_generator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <string>

#include "common/check.h"
#include "common/log.h"
#include "common/categories.h"
#include "server/sim/house_generator.h"
#include "server/sim/navmesh.h"
#include "server/sim/pose.h"
#include "server/sim/scene_io.h"

namespace onav::task {
namespace {

namespace fs = std::filesystem;

// the low-resolution visibility check the tests use (the default is 160 x 120)
ViewPointOptions test_view_options() {
  ViewPointOptions o;
  o.render_width = 80;
  o.render_height = 60;
  return o;
}

// one renderer for the whole suite: contexts are cheap, but not free on llvmpipe
sim::Renderer& shared_renderer() {
  static sim::Renderer renderer({}, Log::silent());
  return renderer;
}

// a small single-storey house
sim::HouseOptions small_house() {
  sim::HouseOptions o;
  o.two_storey_probability = 0;
  o.min_rooms = 3;
  o.max_rooms = 4;
  o.min_width = 8;
  o.max_width = 9;
  o.min_depth = 7;
  o.max_depth = 8;
  return o;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// the small house and its goal objects, computed once for the suite
struct House {
  std::shared_ptr<const sim::Scene> scene;
  std::vector<GoalObject> goals;
  double seconds = 0;  // of goal_objects()
};

const House& house() {
  static const House h = [] {
    House out;
    out.scene = sim::Scene::build(sim::generate_house(3, small_house()));
    const auto t0 = std::chrono::steady_clock::now();
    out.goals = goal_objects(*out.scene, &shared_renderer(), test_view_options());
    out.seconds = seconds_since(t0);
    return out;
  }();
  return h;
}

float horizontal_distance(const Eigen::AlignedBox3f& box, const Eigen::Vector3f& p) {
  const float dx = std::max({box.min().x() - p.x(), 0.0f, p.x() - box.max().x()});
  const float dz = std::max({box.min().z() - p.z(), 0.0f, p.z() - box.max().z()});
  return std::hypot(dx, dz);
}

size_t pixels_of(const sim::Scene& scene, const ViewPoint& v, sim::InstanceId id, int width,
                 int height) {
  sim::CameraSpec camera;
  camera.width = width;
  camera.height = height;
  sim::Frame frame;
  shared_renderer().render(scene, sim::camera_pose({v.position, v.rotation}, 0), camera,
                           sim::kInstanceIds, &frame);
  return static_cast<size_t>(std::count(frame.ids.begin(), frame.ids.end(), id));
}

TEST(ViewPoints, AreNavigableNearTheObjectFacingItAndSeeIt) {
  const House& h = house();
  const sim::Scene& scene = *h.scene;
  ASSERT_FALSE(h.goals.empty());
  sim::NavQuery nav(scene.navmesh());
  const int island = scene.navmesh().largest_island();
  size_t total = 0;
  for (const GoalObject& goal : h.goals) {
    const sim::Instance* inst = scene.find(goal.object_id);
    ASSERT_NE(inst, nullptr);
    EXPECT_EQ(goal.object_name, inst->name);
    EXPECT_EQ(goal.object_category, onav::goal_category_name(inst->goal_category));
    EXPECT_TRUE(goal.position.isApprox(inst->bounds.center()));
    ASSERT_FALSE(goal.view_points.empty()) << goal.object_name;
    const Eigen::AlignedBox3f& box = inst->bounds;
    for (size_t k = 0; k < goal.view_points.size(); ++k) {
      const ViewPoint& v = goal.view_points[k];
      SCOPED_TRACE(goal.object_name + " view point " + std::to_string(k));
      // on the navmesh's main island, within 1 m of the box, outside its footprint
      EXPECT_TRUE(nav.is_navigable(v.position));
      EXPECT_EQ(nav.island_of(v.position), island);
      EXPECT_LE(horizontal_distance(box, v.position), 1.0f + 1e-4f);
      EXPECT_FALSE(v.position.x() > box.min().x() && v.position.x() < box.max().x() &&
                   v.position.z() > box.min().z() && v.position.z() < box.max().z());
      // a yaw about +y that looks at the object's centre
      EXPECT_NEAR(v.rotation.norm(), 1.0f, 1e-5f);
      EXPECT_NEAR(v.rotation.x(), 0.0f, 1e-6f);
      EXPECT_NEAR(v.rotation.z(), 0.0f, 1e-6f);
      const Eigen::Vector3f forward = v.rotation * Eigen::Vector3f(0, 0, -1);
      Eigen::Vector3f to = box.center() - v.position;
      to.y() = 0;
      EXPECT_GT(forward.dot(to.normalized()), 0.99999f);
      EXPECT_GT(v.iou, 0.0f);
      EXPECT_LE(v.iou, 1.0f);
    }
    // re-render every tenth point: the same fraction at the same view, and seen at 160 x 120
    for (size_t k = 0; k < goal.view_points.size(); k += 10) {
      const ViewPoint& v = goal.view_points[k];
      const size_t n = pixels_of(scene, v, goal.object_id, 80, 60);
      EXPECT_NEAR(static_cast<float>(n) / (80 * 60), v.iou, 1e-6f) << goal.object_name;
      EXPECT_GT(pixels_of(scene, v, goal.object_id, 160, 120), 0u) << goal.object_name;
    }
    total += goal.view_points.size();
  }
  std::printf("[ measured ] %zu goal objects, %zu view points (%.1f per object), %.1f s at 80x60\n",
              h.goals.size(), total, static_cast<double>(total) / static_cast<double>(h.goals.size()),
              h.seconds);
}

TEST(ViewPoints, DenseEnoughForAnOracleToStopWithin10cm) {
  // the view points of an object form a grid of 0.1 m steps: nearly every one has a neighbour
  // one step away (a lone point seen through a gap may stand apart; it only adds a target)
  const House& h = house();
  for (const GoalObject& goal : h.goals) {
    if (goal.view_points.size() < 4) continue;
    size_t with_neighbour = 0;
    for (const ViewPoint& a : goal.view_points) {
      float nearest = std::numeric_limits<float>::infinity();
      for (const ViewPoint& b : goal.view_points) {
        if (&a != &b) nearest = std::min(nearest, (a.position - b.position).norm());
      }
      EXPECT_GT(nearest, 0.0f) << goal.object_name << ": two view points in one place";
      with_neighbour += nearest < 0.15f;
    }
    EXPECT_GE(static_cast<double>(with_neighbour), 0.9 * static_cast<double>(goal.view_points.size()))
        << goal.object_name << ": " << with_neighbour << " of " << goal.view_points.size()
        << " view points have a neighbour within 0.15 m";
  }
}

TEST(GoalObjects, EveryGoalInstanceOfASmallHouseHasViewPoints) {
  const House& h = house();
  std::set<sim::InstanceId> with_points;
  for (const GoalObject& g : h.goals) with_points.insert(g.object_id);
  std::vector<std::string> missing;
  for (const sim::Instance& inst : h.scene->instances()) {
    if (inst.goal_category >= 0 && !with_points.count(inst.id)) missing.push_back(inst.name);
  }
  std::string names;
  for (const std::string& m : missing) names += " " + m;
  EXPECT_TRUE(missing.empty()) << "goal instances without view points:" << names;
}

TEST(GoalObjects, NonGoalInstancesAreNotGoals) {
  for (const GoalObject& g : house().goals) {
    EXPECT_GE(onav::goal_category_from_name(g.object_category).value_or(-1), 0);
  }
}

EpisodeOptions episode_options(int episodes, uint64_t seed) {
  EpisodeOptions o;
  o.episodes = episodes;
  o.seed = seed;
  return o;
}

TEST(Episodes, SatisfyTheFiltersStartOnTheMainIslandAndAreBalanced) {
  const House& h = house();
  const sim::Scene& scene = *h.scene;
  std::map<std::string, std::vector<const GoalObject*>> by_category;
  for (const GoalObject& g : h.goals) by_category[g.object_category].push_back(&g);
  const int n = 2 * static_cast<int>(by_category.size()) + 3;
  const EpisodeOptions options = episode_options(n, 11);
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<Episode> episodes = generate_episodes(scene, "houses/small.glb", h.goals, options);
  const double took = seconds_since(t0);
  std::printf("[ measured ] %d episodes in %.2f s over %zu categories\n", n, took, by_category.size());
  ASSERT_EQ(episodes.size(), static_cast<size_t>(n));

  sim::NavQuery nav(scene.navmesh());
  std::map<std::string, int> per_category;
  std::set<std::string> ids;
  for (const Episode& e : episodes) {
    SCOPED_TRACE(e.episode_id);
    EXPECT_TRUE(ids.insert(e.episode_id).second);
    EXPECT_EQ(e.episode_id.rfind(scene.name() + ":", 0), 0u);
    EXPECT_EQ(e.scene_id, "houses/small.glb");
    ASSERT_TRUE(by_category.count(e.object_category));
    ++per_category[e.object_category];

    // the start: navigable, on the main island, a unit yaw rotation
    EXPECT_TRUE(nav.is_navigable(e.start_position));
    EXPECT_EQ(nav.island_of(e.start_position), scene.navmesh().largest_island());
    EXPECT_NEAR(e.start_rotation.norm(), 1.0f, 1e-5f);
    EXPECT_NEAR(e.start_rotation.x(), 0.0f, 1e-6f);
    EXPECT_NEAR(e.start_rotation.z(), 0.0f, 1e-6f);

    // the distances, recomputed
    std::vector<Eigen::Vector3f> points;
    bool closest_is_of_category = false;
    for (const GoalObject* g : by_category[e.object_category]) {
      closest_is_of_category |= static_cast<int64_t>(g->object_id) == e.closest_goal_object_id;
      for (const ViewPoint& v : g->view_points) points.push_back(v.position);
    }
    EXPECT_TRUE(closest_is_of_category);
    const float geodesic = nav.geodesic_distance(e.start_position, points);
    EXPECT_NEAR(geodesic, e.geodesic_distance, 1e-4f);
    EXPECT_GE(e.geodesic_distance, options.min_geodesic);
    EXPECT_LE(e.geodesic_distance, options.max_geodesic);
    float euclid = std::numeric_limits<float>::infinity();
    for (const Eigen::Vector3f& p : points) euclid = std::min(euclid, (p - e.start_position).norm());
    EXPECT_NEAR(euclid, e.euclidean_distance, 1e-5f);
    EXPECT_GE(e.geodesic_distance / e.euclidean_distance, options.min_geodesic_ratio);
  }
  // round-robin: every category present, counts within one of each other
  EXPECT_EQ(per_category.size(), by_category.size());
  int lo = n, hi = 0;
  for (const auto& [name, count] : per_category) {
    lo = std::min(lo, count);
    hi = std::max(hi, count);
  }
  EXPECT_LE(hi - lo, 1);
}

TEST(Episodes, AreDeterministicInTheSeedAndTheScene) {
  const House& h = house();
  const auto a = generate_episodes(*h.scene, "s.glb", h.goals, episode_options(6, 5));
  const auto b = generate_episodes(*h.scene, "s.glb", h.goals, episode_options(6, 5));
  const auto c = generate_episodes(*h.scene, "s.glb", h.goals, episode_options(6, 6));
  const auto d = generate_episodes(*h.scene, "t.glb", h.goals, episode_options(6, 5));
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].episode_id, b[i].episode_id);
    EXPECT_EQ(a[i].object_category, b[i].object_category);
    EXPECT_EQ(a[i].start_position, b[i].start_position);
    EXPECT_EQ(a[i].start_rotation.coeffs(), b[i].start_rotation.coeffs());
    EXPECT_EQ(a[i].geodesic_distance, b[i].geodesic_distance);
    EXPECT_EQ(a[i].closest_goal_object_id, b[i].closest_goal_object_id);
  }
  const auto same_starts = [](const std::vector<Episode>& x, const std::vector<Episode>& y) {
    if (x.size() != y.size()) return false;
    for (size_t i = 0; i < x.size(); ++i) {
      if (x[i].start_position != y[i].start_position) return false;
    }
    return true;
  };
  EXPECT_FALSE(same_starts(a, c));
  EXPECT_FALSE(same_starts(a, d));
}

TEST(Episodes, NoneWithoutGoals) {
  const House& h = house();
  EXPECT_TRUE(generate_episodes(*h.scene, "s.glb", {}, episode_options(5, 0)).empty());
  // filters no start can meet give no episode, not a wrong one
  EpisodeOptions impossible = episode_options(3, 0);
  impossible.min_geodesic = 1000;
  impossible.max_geodesic = 2000;
  impossible.max_attempts_per_episode = 20;
  EXPECT_TRUE(generate_episodes(*h.scene, "s.glb", h.goals, impossible).empty());
}

// a temporary directory, removed at the end
struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() /
           ("onav-episode-generator-test-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "-" + std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// one small split on disk for the split tests: one house per split, coarse view points
struct SplitFixture {
  TempDir dir;
  std::vector<std::string> lines;
  SplitOptions options;
  double seconds = 0;
};

const SplitFixture& split_on_disk() {
  static SplitFixture f;
  static const bool made = [] {
    f.options.train_scenes = 1;
    f.options.val_scenes = 1;
    f.options.test_scenes = 1;
    f.options.episodes_per_scene = 4;
    f.options.seed = 40;
    f.options.view_points.grid = 0.25f;
    f.options.view_points.render_width = 64;
    f.options.view_points.render_height = 48;
    const auto t0 = std::chrono::steady_clock::now();
    generate_split(f.dir.path, f.options, &shared_renderer(),
                   [](const std::string& line) { f.lines.push_back(line); });
    f.seconds = seconds_since(t0);
    return true;
  }();
  EXPECT_TRUE(made);
  return f;
}

TEST(Split, WritesTheHabitatLayoutThatReadsBack) {
  const SplitFixture& f = split_on_disk();
  std::printf("[ measured ] split of 3 houses in %.1f s\n", f.seconds);
  for (const std::string& line : f.lines) std::printf("[ progress ] %s\n", line.c_str());
  EXPECT_EQ(f.lines.size(), 3u);

  std::map<std::string, std::set<std::string>> scenes_of;
  for (const char* split : {"train", "val", "test"}) {
    SCOPED_TRACE(split);
    const fs::path file = f.dir.path / "objectnav" / split / (std::string(split) + ".json.gz");
    ASSERT_TRUE(fs::exists(file));
    const Dataset d = read_dataset(file);
    EXPECT_EQ(d.episodes.size(), 4u);
    EXPECT_EQ(d.category_to_task_category_id.size(), 21u);
    EXPECT_EQ(d.category_to_task_category_id.at("chair"), 0);
    EXPECT_EQ(d.category_to_task_category_id.at("clothes"), 20);
    EXPECT_EQ(d.category_to_scene_category_id.at("chair"), 3);
    EXPECT_EQ(d.category_to_scene_category_id.at("clothes"), 38);
    EXPECT_EQ(d.scene_category_key, "category_to_mp3d_category_id");
    EXPECT_TRUE(validate(d).empty());
    const DatasetCounts counts = count(d);
    EXPECT_EQ(counts.episodes, 4u);
    EXPECT_GT(counts.goal_instances, 0u);
    EXPECT_GE(counts.view_points, counts.goal_instances);
    for (const Episode& e : d.episodes) {
      EXPECT_FALSE(goals_of(d, e).empty());
      // scene ids are relative to out/scenes, and the scene is there, with its sidecar
      const fs::path glb = f.dir.path / "scenes" / e.scene_id;
      EXPECT_EQ(fs::path(e.scene_id).filename(), fs::path(e.scene_id));
      EXPECT_TRUE(fs::exists(glb)) << glb;
      EXPECT_TRUE(sim::is_onav_scene(glb)) << glb;
      scenes_of[split].insert(e.scene_id);
    }
  }
  // scenes are disjoint across splits
  for (const std::string& s : scenes_of["train"]) {
    EXPECT_FALSE(scenes_of["val"].count(s) || scenes_of["test"].count(s)) << s;
  }
  for (const std::string& s : scenes_of["val"]) EXPECT_FALSE(scenes_of["test"].count(s)) << s;
}

TEST(Split, BadCountsAreErrors) {
  TempDir dir;
  SplitOptions options;
  options.train_scenes = 1;
  options.val_scenes = 0;
  options.test_scenes = 0;
  options.episodes_per_scene = 0;
  EXPECT_THROW(generate_split(dir.path, options, &shared_renderer()), Error);
  options.episodes_per_scene = 1;
  options.val_scenes = -1;
  EXPECT_THROW(generate_split(dir.path, options, &shared_renderer()), Error);
}

#ifdef ONAV_DATASET_BIN
TEST(Cli, InspectJsonPrintsTheCounts) {
  const SplitFixture& f = split_on_disk();
  const fs::path file = f.dir.path / "objectnav" / "train" / "train.json.gz";
  const std::string command = std::string("'") + ONAV_DATASET_BIN + "' inspect --json '" + file.string() + "'";
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string out;
  char buffer[4096];
  while (size_t n = fread(buffer, 1, sizeof buffer, pipe)) out.append(buffer, n);
  EXPECT_EQ(pclose(pipe), 0) << out;
  const DatasetCounts counts = count(read_dataset(file));
  EXPECT_NE(out.find("\"episodes\":" + std::to_string(counts.episodes)), std::string::npos) << out;
  EXPECT_NE(out.find("\"goal_instances\":" + std::to_string(counts.goal_instances)), std::string::npos) << out;
  EXPECT_NE(out.find("\"view_points\":" + std::to_string(counts.view_points)), std::string::npos) << out;
  EXPECT_NE(out.find("\"per_category\":{"), std::string::npos) << out;
  EXPECT_NE(out.find("\"per_scene\":{"), std::string::npos) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << "one JSON object, one line";
}
#endif

}  // namespace
}  // namespace onav::task
