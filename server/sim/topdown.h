// Pictures of scenes for people (OpenCV): the top-down map of a level (navmesh, objects by
// category, a legend, optionally a path) and previews of rendered views (RGB, depth,
// semantics by category).
#pragma once

#include <filesystem>
#include <vector>

#include <Eigen/Core>

#include "server/sim/renderer.h"
#include "server/sim/scene.h"

namespace onav::sim {

struct TopDownOptions {
  float metres_per_pixel = 0.02f;
  int level = 0;                       // which storey to draw
  bool legend = true;
  std::vector<Eigen::Vector3f> path;   // drawn as a polyline when not empty (world frame)
};

// An 8-bit BGR image of one level seen from above (rows +z down, columns +x right), as
// width * height * 3 bytes; `width` and `height` are set.
std::vector<uint8_t> draw_topdown(const Scene& scene, const TopDownOptions& options, int* width,
                                  int* height);

// A stable display colour for an mpcat40 category (the same on every map and preview).
Color3 category_color(int mpcat40_id);

// Writes PNG files: `<stem>_topdown.png`, and for each view `<stem>_view<k>_{rgb,depth,sem}.png`
// (depth as greyscale over 0..5 m, semantics coloured by category). Throws onav::Error when a
// file cannot be written.
void write_topdown_png(const Scene& scene, const TopDownOptions& options,
                       const std::filesystem::path& png);
void write_view_pngs(const Scene& scene, const Frame& frame, const std::filesystem::path& stem);

}  // namespace onav::sim
