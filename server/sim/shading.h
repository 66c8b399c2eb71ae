// The renderer's lighting as GLSL (ES 3): albedo * (ambient + headlight + sky), roughly in
// linear light (sRGB approximated by a square), double-sided. One source for the Renderer and
// the benchmark's bare draw (tests/bench/bare_draw.cpp), so that both shade the same.
#pragma once

namespace onav::sim {

// Defines `vec3 shade(vec3 srgb, vec3 normal, vec3 eye)` (eye frame) and `uniform vec3 u_sky`
// (world up in the eye frame); prepend it to a shader that calls shade().
inline constexpr const char* kShadeGlsl = R"(
precision highp float;
precision highp int;
uniform vec3 u_sky;  // world up in the eye frame
vec3 shade(vec3 srgb, vec3 normal, vec3 eye) {
  float len = length(normal);
  vec3 n = len > 1e-6 ? normal / len : -normalize(eye);
  n = faceforward(n, eye, n);
  const vec3 headlight = vec3(0.267, 0.356, 0.895);  // behind, above and right of the camera
  float head = max(dot(n, headlight), 0.0);
  float sky = 0.5 + 0.5 * dot(n, u_sky);
  vec3 linear = srgb * srgb * (0.15 + 0.6 * head + 0.35 * sky);
  return sqrt(clamp(linear, 0.0, 1.0));
}
)";

}  // namespace onav::sim
