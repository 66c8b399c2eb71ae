// An EGL display and OpenGL ES 3 context with no surface (internal to the renderer). It names
// no EGL type: the handles live in an Impl. The context renders into framebuffer objects only.
#pragma once

#include <memory>
#include <string>

#include "common/log.h"

namespace onav::sim {

class EglContext {
 public:
  // Picks the display (server/sim/renderer.h, "Device choice"): unless `force_surfaceless`,
  // the NVIDIA EGL device with CUDA index `cuda_device` (-1: the first one, if any), else
  // Mesa's surfaceless platform. Creates a GLES 3.2 context (3.0 at least) and makes it
  // current in the calling thread. Throws onav::Error naming the EGL call and its error code,
  // or, for `cuda_device` >= 0, the index asked for and the devices found.
  EglContext(int cuda_device, bool force_surfaceless, const Log& log);
  // Destroys the context (releasing it first where it is current in this thread) and
  // terminates the display once no other EglContext of the process uses it.
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  // Makes the context current in the calling thread; a no-op when it already is.
  void make_current();

  // "mesa-surfaceless" or "nvidia-device 0" (the CUDA index).
  const std::string& platform() const;
  // The GLES version of the context, e.g. 3 and 2.
  int gl_major() const;
  int gl_minor() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace onav::sim
