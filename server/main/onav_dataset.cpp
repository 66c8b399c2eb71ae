// onav-dataset: make and look at scenes.
//   onav-dataset scenes --count N --seed S --out DIR     procedural houses as .glb + sidecar
//   onav-dataset preview --scene FILE --out DIR [...]    top-down map and rendered views (PNG)
//   onav-dataset episodes --scenes DIR --out FILE [...]  ObjectNav episodes for every scene in DIR
//   onav-dataset split --out DIR [...]                   generated train / val / test splits
//   onav-dataset inspect FILE [--json]                   counts and problems of an episode file
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/check.h"
#include "common/log.h"
#include "common/categories.h"
#include "server/sim/house_generator.h"
#include "server/sim/navmesh.h"
#include "server/sim/renderer.h"
#include "server/sim/scene_io.h"
#include "server/sim/scene_loader.h"
#include "server/sim/topdown.h"
#include "server/task/dataset.h"
#include "server/task/episode_generator.h"

namespace fs = std::filesystem;

namespace onav {
namespace {

struct ScenesArgs {
  int count = 4;
  uint64_t seed = 0;
  fs::path out;
};

int run_scenes(const ScenesArgs& args) {
  if (args.count < 1) throw Error("--count: must be at least 1, got " + std::to_string(args.count));
  fs::create_directories(args.out);
  for (int i = 0; i < args.count; ++i) {
    const uint64_t seed = args.seed + static_cast<uint64_t>(i);
    const sim::SceneData data = sim::generate_house(seed);
    const fs::path glb = args.out / (data.name + ".glb");
    sim::write_scene(data, glb);
    size_t triangles = 0;
    for (const sim::Mesh& m : data.meshes) triangles += m.triangle_count();
    std::fprintf(stderr, "[%d/%d] %s: %zu rooms, %zu levels, %zu instances, %zu triangles\n", i + 1,
                 args.count, glb.string().c_str(), data.rooms.size(), data.levels.size(),
                 data.instances.size(), triangles);
  }
  return 0;
}

struct PreviewArgs {
  fs::path scene;
  fs::path out;
  int views = 4;
  int width = 640, height = 480;
  uint64_t seed = 0;
};

int run_preview(const PreviewArgs& args) {
  const std::shared_ptr<const sim::Scene> scene = sim::load_scene(args.scene);
  fs::create_directories(args.out);
  const std::string stem = scene->name();
  for (size_t level = 0; level < std::max<size_t>(1, scene->levels().size()); ++level) {
    sim::TopDownOptions top;
    top.level = static_cast<int>(level);
    const fs::path png = args.out / (stem + "_level" + std::to_string(level) + "_topdown.png");
    sim::write_topdown_png(*scene, top, png);
    std::fprintf(stderr, "wrote %s\n", png.string().c_str());
  }

  // views from random navigable poses of the main island, looking along a random heading
  sim::NavQuery nav(scene->navmesh());
  sim::Renderer renderer;
  sim::CameraSpec camera;
  camera.width = args.width;
  camera.height = args.height;
  std::mt19937_64 rng(args.seed);
  std::uniform_real_distribution<float> yaw(-std::numbers::pi_v<float>, std::numbers::pi_v<float>);
  const int island = scene->navmesh().largest_island();
  for (int k = 0; k < args.views; ++k) {
    const std::optional<Eigen::Vector3f> p = nav.random_point(&rng, island);
    if (!p) throw Error(args.scene.string() + ": the navmesh has no navigable point to look from");
    const sim::AgentPose pose{*p, sim::yaw_rotation(yaw(rng))};
    sim::Frame frame;
    renderer.render(*scene, sim::camera_pose(pose, 0), camera, sim::kAllOutputs, &frame);
    const fs::path view = args.out / (stem + "_view" + std::to_string(k));
    sim::write_view_pngs(*scene, frame, view);
    std::fprintf(stderr, "wrote %s_{rgb,depth,sem}.png (from %.2f %.2f %.2f)\n", view.string().c_str(),
                 p->x(), p->y(), p->z());
  }
  return 0;
}


struct EpisodesArgs {
  fs::path scenes;
  fs::path out;
  int episodes_per_scene = 20;
  uint64_t seed = 0;
};

// the habitat category maps: the 21 goal categories and their mpcat40 ids
void set_categories(task::Dataset* dataset) {
  for (int t = 0; t < onav::kNumGoalCategories; ++t) {
    const std::string name(onav::goal_category_name(t));
    dataset->category_to_task_category_id[name] = t;
    dataset->category_to_scene_category_id[name] = onav::goal_category_mpcat40(t);
  }
  dataset->scene_category_key = "category_to_mp3d_category_id";
}

// the scene files under a directory, sorted: every .glb but HM3D's semantic meshes
std::vector<fs::path> scene_files(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw Error(dir.string() + ": not a directory");
  std::vector<fs::path> files;
  for (const fs::directory_entry& e : fs::recursive_directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    const auto ends_with = [&](const std::string& suffix) {
      return name.size() >= suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
    };
    if (e.is_regular_file() && ends_with(".glb") && !ends_with(".semantic.glb")) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

int run_episodes(const EpisodesArgs& args) {
  if (args.episodes_per_scene < 1) {
    throw Error("--episodes-per-scene: must be at least 1, got " + std::to_string(args.episodes_per_scene));
  }
  const std::vector<fs::path> files = scene_files(args.scenes);
  if (files.empty()) throw Error(args.scenes.string() + ": no scene (.glb) in it");

  task::Dataset dataset;
  set_categories(&dataset);
  task::EpisodeOptions options;
  options.episodes = args.episodes_per_scene;
  options.seed = args.seed;
  sim::Renderer renderer;
  for (size_t i = 0; i < files.size(); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::string scene_id = fs::relative(files[i], args.scenes).generic_string();
    std::shared_ptr<const sim::Scene> scene;
    try {
      scene = sim::load_scene(files[i]);
    } catch (const Error& e) {
      std::fprintf(stderr, "[%zu/%zu] %s: skipped: %s\n", i + 1, files.size(), scene_id.c_str(), e.what());
      continue;
    }
    const std::vector<task::GoalObject> goals = task::goal_objects(*scene, &renderer);
    std::vector<task::Episode> episodes = task::generate_episodes(*scene, scene_id, goals, options);
    renderer.forget(*scene);
    size_t points = 0;
    for (const task::GoalObject& g : goals) {
      points += g.view_points.size();
      dataset.goals_by_category[task::goals_key(scene_id, g.object_category)].push_back(g);
    }
    std::fprintf(stderr, "[%zu/%zu] %s: %zu goal objects, %zu view points, %zu/%d episodes (%.1f s)\n", i + 1,
                 files.size(), scene_id.c_str(), goals.size(), points, episodes.size(),
                 args.episodes_per_scene,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    for (task::Episode& e : episodes) dataset.episodes.push_back(std::move(e));
  }
  if (dataset.episodes.empty()) throw Error(args.scenes.string() + ": no episode could be generated");
  if (args.out.has_parent_path()) fs::create_directories(args.out.parent_path());
  task::write_dataset(dataset, args.out, task::Layout::kSingleFile);
  std::fprintf(stderr, "wrote %s: %zu episodes\n", args.out.string().c_str(), dataset.episodes.size());
  return 0;
}

int run_split(const fs::path& out, const task::SplitOptions& options) {
  sim::Renderer renderer;
  task::generate_split(out, options, &renderer,
                       [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); });
  // only the splits asked for (a split of 0 scenes is not written)
  std::string written;
  for (const auto& [name, scenes] : {std::pair{"train", options.train_scenes}, std::pair{"val", options.val_scenes},
                                     std::pair{"test", options.test_scenes}}) {
    if (scenes > 0) written += std::string(written.empty() ? "" : ", ") + name;
  }
  std::fprintf(stderr, "wrote %s/objectnav/ %s\n", out.string().c_str(),
               written.empty() ? "(no split: every --*-scenes is 0)" : written.c_str());
  return 0;
}

struct InspectArgs {
  fs::path file;
  bool json = false;
};

int run_inspect(const InspectArgs& args) {
  const task::Dataset dataset = task::read_dataset(args.file);
  const task::DatasetCounts counts = task::count(dataset);
  const std::vector<std::string> problems = task::validate(dataset);
  if (args.json) {
    nlohmann::json j;
    j["file"] = args.file.string();
    j["episodes"] = counts.episodes;
    j["goal_instances"] = counts.goal_instances;
    j["view_points"] = counts.view_points;
    j["per_category"] = counts.episodes_per_category;
    j["per_scene"] = counts.episodes_per_scene;
    j["problems"] = problems.size();
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("%s\n  episodes: %zu\n  goal instances: %zu\n  view points: %zu\n", args.file.string().c_str(),
                counts.episodes, counts.goal_instances, counts.view_points);
    std::printf("  episodes per category:\n");
    for (const auto& [name, n] : counts.episodes_per_category) std::printf("    %-18s %zu\n", name.c_str(), n);
    std::printf("  episodes per scene:\n");
    for (const auto& [name, n] : counts.episodes_per_scene) std::printf("    %s %zu\n", name.c_str(), n);
  }
  for (const std::string& p : problems) std::fprintf(stderr, "%s: %s\n", args.file.string().c_str(), p.c_str());
  if (!problems.empty()) std::fprintf(stderr, "%zu problem(s)\n", problems.size());
  return 0;
}

}  // namespace
}  // namespace onav

int main(int argc, char** argv) {
  CLI::App app{"onav-dataset: generate scenes and look at them"};
  app.require_subcommand(1);

  onav::ScenesArgs scenes;
  CLI::App* s = app.add_subcommand("scenes", "write procedural houses as .glb + .semantic.json");
  s->add_option("--count", scenes.count, "how many houses")->capture_default_str();
  s->add_option("--seed", scenes.seed, "the first house's seed (house k has seed S + k)")->capture_default_str();
  s->add_option("--out", scenes.out, "output directory")->required();

  onav::PreviewArgs preview;
  CLI::App* p = app.add_subcommand("preview", "write a top-down map and rendered views as PNG");
  p->add_option("--scene", preview.scene, "a scene file (.glb of onav, MP3D or HM3D)")->required();
  p->add_option("--out", preview.out, "output directory")->required();
  p->add_option("--views", preview.views, "how many first-person views")->capture_default_str();
  p->add_option("--width", preview.width, "view width, pixels")->capture_default_str();
  p->add_option("--height", preview.height, "view height, pixels")->capture_default_str();
  p->add_option("--seed", preview.seed, "seed of the view poses")->capture_default_str();

  onav::EpisodesArgs episodes;
  CLI::App* ep = app.add_subcommand("episodes", "ObjectNav episodes for every scene (.glb) in a directory");
  ep->add_option("--scenes", episodes.scenes, "scenes directory (scene ids are relative to it)")->required();
  ep->add_option("--out", episodes.out, "episode file to write (.json.gz)")->required();
  ep->add_option("--episodes-per-scene", episodes.episodes_per_scene, "episodes per scene")->capture_default_str();
  ep->add_option("--seed", episodes.seed, "seed of the starts")->capture_default_str();

  fs::path split_out;
  onav::task::SplitOptions split;
  CLI::App* sp = app.add_subcommand("split", "generate houses and train / val / test episodes");
  sp->add_option("--out", split_out, "output directory (scenes/ and objectnav/<split>/)")->required();
  sp->add_option("--train-scenes", split.train_scenes, "houses in train")->capture_default_str();
  sp->add_option("--val-scenes", split.val_scenes, "houses in val")->capture_default_str();
  sp->add_option("--test-scenes", split.test_scenes, "houses in test")->capture_default_str();
  sp->add_option("--episodes-per-scene", split.episodes_per_scene, "episodes per house")->capture_default_str();
  sp->add_option("--seed", split.seed, "seed of the houses and the starts")->capture_default_str();
  bool single_storey = false;
  int max_rooms = split.house.max_rooms;
  sp->add_flag("--single-storey", single_storey, "curriculum: no house has a second storey");
  sp->add_option("--max-rooms", max_rooms, "curriculum: at most N rooms a storey")->capture_default_str();
  sp->add_option("--min-start-distance", split.min_start_distance,
                 "curriculum: the least geodesic distance from a start to the goal, metres")->capture_default_str();
  sp->add_option("--max-start-distance", split.max_start_distance,
                 "curriculum: the largest geodesic distance from a start to the goal, metres")->capture_default_str();
  sp->callback([&] {
    if (single_storey) split.house.two_storey_probability = 0;
    split.house.max_rooms = max_rooms;
    split.house.min_rooms = std::min(split.house.min_rooms, max_rooms);
  });

  onav::InspectArgs inspect;
  CLI::App* in = app.add_subcommand("inspect", "counts of an episode file; its problems go to stderr");
  in->add_option("file", inspect.file, "episode file (.json.gz)")->required();
  in->add_flag("--json", inspect.json, "one JSON object on stdout");

  CLI11_PARSE(app, argc, argv);
  try {
    if (app.got_subcommand(s)) return onav::run_scenes(scenes);
    if (app.got_subcommand(p)) return onav::run_preview(preview);
    if (app.got_subcommand(ep)) return onav::run_episodes(episodes);
    if (app.got_subcommand(sp)) return onav::run_split(split_out, split);
    if (app.got_subcommand(in)) return onav::run_inspect(inspect);
  } catch (const onav::Error& e) {
    std::fprintf(stderr, "onav-dataset: %s\n", e.what());
    return 1;
  } catch (const std::filesystem::filesystem_error& e) {
    std::fprintf(stderr, "onav-dataset: %s\n", e.what());
    return 1;
  }
  return 2;
}
