// Headless rendering (EGL + OpenGL ES 3): one pass writes colour, planar eye-space depth and
// the instance id of every pixel into three render targets; only the outputs asked for are
// read back. One Renderer owns one EGL context and must be used from one thread.
//
// Device choice: on a machine with an NVIDIA EGL device the renderer uses the device of the
// requested CUDA index; elsewhere Mesa's surfaceless platform (llvmpipe on CPU). The choice is
// logged and reported by description().
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "common/log.h"
#include "server/sim/pose.h"
#include "server/sim/scene.h"

namespace onav::sim {

struct RendererOptions {
  // -1: the first NVIDIA device if there is one, else Mesa surfaceless. >= 0: the NVIDIA EGL
  // device with this CUDA index (an error if there is none).
  int cuda_device = -1;
  // Force Mesa's surfaceless platform even where an NVIDIA device exists.
  bool force_surfaceless = false;
  // Cull instances whose bounds are outside the view frustum.
  bool frustum_culling = true;
  // Bytes of uploaded vertex and index buffers kept: beyond it the scenes rendered least
  // recently are released (and uploaded again when next rendered). The scene rendered last
  // always stays.
  size_t max_scene_bytes = size_t{1} << 30;
};

// A pinhole camera.
struct CameraSpec {
  int width = 640;                 // pixels
  int height = 480;                // pixels
  float hfov = kDefaultHfovRad;    // radians, horizontal field of view
  float near_plane = 0.01f;        // metres
  float far_plane = 100.0f;        // metres
  // When depth_max > depth_min, kDepth reads back the depth sensor's value instead of metres:
  // (clamp(z, depth_min, depth_max) - depth_min) / (depth_max - depth_min), still 0 where no
  // geometry was hit (the fragment shader computes it, as the CPU would, bit for bit)
  float depth_min = 0, depth_max = 0;  // metres
};

// Bitmask of what render() reads back. kCategories draws each pixel's mpcat40 category
// (Scene::mpcat40_of its instance; void where no geometry was hit) into the target that
// kInstanceIds uses, so the two exclude each other; kAllOutputs is rgb, depth and ids.
enum RenderOutput : unsigned { kRgb = 1u, kDepth = 2u, kInstanceIds = 4u, kAllOutputs = 7u, kCategories = 8u };

// One view. Rows top to bottom, columns left to right.
struct Frame {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;        // (height x width x 3) sRGB, when kRgb
  std::vector<float> depth;        // (height x width) planar eye-space z, metres (or normalised:
                                   // CameraSpec::depth_min/max); 0 where no geometry was hit;
                                   // when kDepth
  std::vector<InstanceId> ids;     // (height x width) instance ids, kNoInstance where no
                                   // geometry was hit; when kInstanceIds
  std::vector<int32_t> categories; // (height x width) mpcat40 ids, 0 (void) where no geometry
                                   // was hit; when kCategories
};

// Statistics of the last render() call.
struct RenderStats {
  int instances_drawn = 0;
  int instances_culled = 0;
  size_t triangles_drawn = 0;
};

class Renderer {
 public:
  // Creates the EGL context. Throws onav::Error when no EGL display or context can be made
  // (naming the platform and EGL's error).
  explicit Renderer(RendererOptions options = {}, const Log& log = Log::standard());
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // "mesa-surfaceless: llvmpipe (LLVM 15.0.6, 256 bits), OpenGL ES 3.2 Mesa 22.3.6" or
  // "nvidia-device 0: NVIDIA H100 ..., OpenGL ES 3.2 NVIDIA ...".
  const std::string& description() const;

  // Uploads a scene's meshes (once per scene; cached by address until forget() or until
  // evicted under RendererOptions::max_scene_bytes). The scene must outlive its use here.
  void upload(const Scene& scene);
  void forget(const Scene& scene);
  // The scenes uploaded now, and the bytes of their buffers.
  size_t uploaded_scenes() const;
  size_t uploaded_bytes() const;

  // Renders `scene` (uploaded on first use) from a camera at `world_from_camera` (x right,
  // y up, looking along -z) into `out`, reading back `outputs`. `out`'s buffers are resized
  // only when the camera's size changes.
  void render(const Scene& scene, const Eigen::Isometry3f& world_from_camera,
              const CameraSpec& camera, unsigned outputs, Frame* out);

  const RenderStats& last_stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace onav::sim
