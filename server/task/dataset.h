// ObjectNav episode datasets in habitat's v1 format (`*.json.gz`; spec/CHALLENGE.md, "Episode
// dataset format"): one file, or a top-level file with empty `episodes` plus one
// `content/<scene>.json.gz` per scene. Fields onav does not interpret (`shortest_paths`,
// `start_room`, `radius`, ...) are kept verbatim and written back, so a file round-trips.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace onav::task {

// A pose from which a goal object is visible, within 1 m of it.
struct ViewPoint {
  Eigen::Vector3f position = Eigen::Vector3f::Zero();          // world frame, metres
  Eigen::Quaternionf rotation = Eigen::Quaternionf::Identity(); // file order [x, y, z, w]
  float iou = 0;                                                // visible fraction (or score)
};

// One instance of a goal category in a scene.
struct GoalObject {
  uint32_t object_id = 0;            // the scene's instance id
  std::string object_name;           // "0_9_230"
  std::string object_category;       // "towel"
  Eigen::Vector3f position = Eigen::Vector3f::Zero();  // world frame, metres
  std::vector<ViewPoint> view_points;
  std::string extra_json;            // other fields of the goal, as a JSON object ("{}" if none)
};

struct Episode {
  std::string episode_id;
  std::string scene_id;              // as in the file: "mp3d/x8F5xyUWy9e/x8F5xyUWy9e.glb"
  Eigen::Vector3f start_position = Eigen::Vector3f::Zero();
  Eigen::Quaternionf start_rotation = Eigen::Quaternionf::Identity();
  std::string object_category;
  // `info`: what the generator measured (onav recomputes d0 live; these are informative)
  float geodesic_distance = 0;       // metres
  float euclidean_distance = 0;      // metres
  int64_t closest_goal_object_id = -1;
  std::string info_extra_json;       // other fields of `info` ("{}" if none)
  std::string extra_json;            // other fields of the episode ("{}" if none)
};

struct Dataset {
  std::vector<Episode> episodes;
  // keyed "<basename(scene_id)>_<category>", e.g. "x8F5xyUWy9e.glb_towel"
  std::map<std::string, std::vector<GoalObject>> goals_by_category;
  std::map<std::string, int> category_to_task_category_id;
  std::map<std::string, int> category_to_scene_category_id;
  // which key the scene category map had: "category_to_mp3d_category_id" (older files) or
  // "category_to_scene_annotation_category_id"
  std::string scene_category_key = "category_to_mp3d_category_id";
  std::string extra_json;            // other top-level fields ("{}" if none)
};

// "<basename(scene_id)>_<category>", the key of goals_by_category.
std::string goals_key(const std::string& scene_id, const std::string& category);

// The goal objects of an episode: every instance of its category in its scene. Empty when the
// dataset holds none (the episode is then unusable: see validate()).
const std::vector<GoalObject>& goals_of(const Dataset& dataset, const Episode& episode);

// Reads a dataset. A top-level file whose `episodes` is empty and which has a `content/`
// folder beside it is the per-scene layout: every `content/*.json.gz` is read (sorted by
// name) and merged. Throws onav::Error naming the file (and the episode, where there is
// one) for a missing, non-gzip, truncated or malformed file.
Dataset read_dataset(const std::filesystem::path& path);

enum class Layout { kSingleFile, kPerScene };

// Writes a dataset, gzip-compressed, atomically (temp file + rename). kPerScene writes
// `path` with empty episodes and the category maps, and `content/<scene>.json.gz` beside
// it, each with its scene's episodes and goals. Throws onav::Error when it cannot write.
void write_dataset(const Dataset& dataset, const std::filesystem::path& path,
                   Layout layout = Layout::kSingleFile);

// The problems of a dataset that make an episode unusable, one line each, naming the
// episode: no goals for its category in its scene, a goal with no view points, a category
// missing from category_to_task_category_id, a non-unit rotation, a duplicate episode_id.
std::vector<std::string> validate(const Dataset& dataset);

// Counts for `onav-dataset inspect`.
struct DatasetCounts {
  size_t episodes = 0, goal_instances = 0, view_points = 0;
  std::map<std::string, size_t> episodes_per_category, episodes_per_scene;
};
DatasetCounts count(const Dataset& dataset);

// A stable hash of the dataset's content (SHA-256 hex of its canonical JSON), for results
// files: the same episodes give the same hash whatever the layout or compression.
std::string dataset_hash(const Dataset& dataset);

}  // namespace onav::task
