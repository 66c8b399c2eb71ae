// Episodes for generated (or any) scenes (issue: the ObjectNav task): view points of every
// goal-category instance, start poses, balanced categories, the habitat v1 format.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "server/sim/house_generator.h"
#include "server/sim/renderer.h"
#include "server/sim/scene.h"
#include "server/task/dataset.h"

namespace onav::task {

struct ViewPointOptions {
  float max_distance = 1.0f;       // metres from the object's bounding box
  float grid = 0.1f;               // metres between candidate points
  float min_visible_fraction = 0.001f;  // of the frame's pixels that show the object
  int render_width = 160, render_height = 120;  // the visibility check's view
};

// The view points of one instance: navigable points on a grid within max_distance of its
// bounding box (on the same level), each facing the object's centre, from which the object
// is visible at the camera height (checked by rendering ids); iou = visible fraction.
std::vector<ViewPoint> view_points(const sim::Scene& scene, const sim::Instance& instance,
                                   sim::Renderer* renderer, const ViewPointOptions& options = {});

// Every goal-category instance of a scene with at least one view point.
std::vector<GoalObject> goal_objects(const sim::Scene& scene, sim::Renderer* renderer,
                                     const ViewPointOptions& options = {});

struct EpisodeOptions {
  int episodes = 50;                    // per scene
  float min_geodesic = 1.0f, max_geodesic = 30.0f;   // metres to the closest view point
  float min_geodesic_ratio = 1.05f;     // geodesic / euclidean, against trivial episodes
  float min_start_clearance = 0.0f;     // extra
  uint64_t seed = 0;
  int max_attempts_per_episode = 200;
};

// Episodes of one scene: categories present (those with goal objects) balanced round-robin,
// starts uniformly on the largest island, a random heading, the distance filters. `scene_id`
// is what episodes name (relative to the scenes directory); ids are "<scene>:<k>".
std::vector<Episode> generate_episodes(const sim::Scene& scene, const std::string& scene_id,
                                       const std::vector<GoalObject>& goals,
                                       const EpisodeOptions& options);

struct SplitOptions {
  int train_scenes = 8, val_scenes = 2, test_scenes = 2;
  int episodes_per_scene = 20;
  uint64_t seed = 0;                   // scene seeds: train from seed, val and test disjoint
  ViewPointOptions view_points;        // of every goal object
  // a curriculum (onav-dataset split --single-storey, --max-rooms, --min-start-distance,
  // --max-start-distance): the houses' generator options and the starts' geodesic distance to
  // the closest view point, metres
  sim::HouseOptions house;
  float min_start_distance = EpisodeOptions{}.min_geodesic;
  float max_start_distance = EpisodeOptions{}.max_geodesic;
};

// Generates scenes and episodes for train / val / test into `out`:
// out/scenes/<name>.glb (+ sidecar) and out/objectnav/<split>/<split>.json.gz. `progress`
// gets one line per scene.
void generate_split(const std::filesystem::path& out, const SplitOptions& options,
                    sim::Renderer* renderer,
                    const std::function<void(const std::string&)>& progress = {});

}  // namespace onav::task
