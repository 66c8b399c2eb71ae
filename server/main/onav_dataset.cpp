// onav-dataset: make and look at scenes.
//   onav-dataset scenes --count N --seed S --out DIR     procedural houses as .glb + sidecar
//   onav-dataset preview --scene FILE --out DIR [...]    top-down map and rendered views (PNG)
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

#include <CLI/CLI.hpp>

#include "common/check.h"
#include "common/log.h"
#include "server/sim/house_generator.h"
#include "server/sim/navmesh.h"
#include "server/sim/renderer.h"
#include "server/sim/scene_io.h"
#include "server/sim/scene_loader.h"
#include "server/sim/topdown.h"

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
  std::uniform_real_distribution<float> yaw(-3.14159f, 3.14159f);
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

  CLI11_PARSE(app, argc, argv);
  try {
    if (app.got_subcommand(s)) return onav::run_scenes(scenes);
    if (app.got_subcommand(p)) return onav::run_preview(preview);
  } catch (const onav::Error& e) {
    std::fprintf(stderr, "onav-dataset: %s\n", e.what());
    return 1;
  } catch (const std::filesystem::filesystem_error& e) {
    std::fprintf(stderr, "onav-dataset: %s\n", e.what());
    return 1;
  }
  return 2;
}
