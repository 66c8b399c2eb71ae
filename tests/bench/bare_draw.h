// The naive rendering baseline of onav-bench sim (benchmark code, not the simulator's): every
// triangle of a scene, non-indexed, in one draw call into one RGBA8 target, read back. It runs
// in its own EGL context on the device the Renderer would pick for the same options, and colours
// as the Renderer does (unlit), so `render_vs_bare` compares like with like.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "common/log.h"
#include "server/sim/renderer.h"
#include "server/sim/scene.h"

namespace onav::bench {

class BareDraw {
 public:
  // Creates the EGL context and the program (options as the Renderer's; frustum_culling is
  // ignored: the baseline draws everything). Throws onav::Error as the Renderer does.
  explicit BareDraw(sim::RendererOptions options = {}, const Log& log = Log::silent());
  ~BareDraw();
  BareDraw(const BareDraw&) = delete;
  BareDraw& operator=(const BareDraw&) = delete;

  // Renders `scene` from a camera at `world_from_camera` (x right, y up, looking along -z),
  // double-sided, into `rgba` (height x width x 4, rows top to bottom; alpha 0 where nothing
  // was drawn). The scene's triangle soup is uploaded on its first use and kept until another
  // scene is drawn.
  void render(const sim::Scene& scene, const Eigen::Isometry3f& world_from_camera,
              const sim::CameraSpec& camera, std::vector<uint8_t>* rgba);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace onav::bench
