// GL helpers of the renderer, shared with the benchmark's bare draw (tests/bench/bare_draw.cpp):
// GL error checks, shader programs, the camera's projection. Internal to onav_sim_render and
// its benchmark: this header names GLES types, so no public header includes it.
#pragma once

#include <GLES3/gl3.h>

#include <string>

#include <Eigen/Core>

#include "server/sim/renderer.h"

namespace onav::sim::gl {

// Throws onav::Error "<who>: GL error 0x0502 <what>" when GL has an error pending. It builds
// no string unless it throws (the render loop calls it every frame).
void check(const char* who, const char* what);

// Compiles and links a program of one vertex and one fragment shader. Throws onav::Error
// "<who>: compiling the <what> shader failed: <log>" (or linking), deleting what it made.
GLuint link_program(const std::string& vertex, const std::string& fragment, const char* who, const char* what);

// Clip from eye for a pinhole camera, with y negated: GL's first row (bottom) is the image's
// top row, so glReadPixels returns rows top to bottom; that mirrors winding (glFrontFace CW).
Eigen::Matrix4f projection(const CameraSpec& camera);

}  // namespace onav::sim::gl
