// The lighting of generated houses, baked into their vertex colours, so that the renderer draws
// every scene unlit, as habitat drew scans: albedo * (ambient + headlight + sky), roughly in
// linear light (sRGB approximated by a square).
//
// The renderer used to light each vertex per frame with a headlight fixed in the eye frame. The
// agent's camera is level except after LOOK_UP / LOOK_DOWN, so for a level camera the headlight
// term of a horizontal face (a floor, a table top, a ceiling) does not depend on the view, and
// the bake reproduces it exactly; for any other face the bake takes the term's mean over the
// directions a level camera sees the face from, weighted by the face's projected area (cos of
// the angle to the face's normal), which is the per-face constant nearest the per-frame term in
// the mean square over the pixels it covers.
//
// That mean is the same for every azimuth, so the two walls of a corner, or two sides of a box,
// would come out alike where the headlight told them apart (a wall seen head-on against one seen
// at 60 degrees: a brightness of 0.86 against 0.73). The bake keeps such contrast with a fixed
// world-frame modulation of the term, 1 + kContrast n . kKey, which averages to 1 over the four
// quarter-turn azimuths generated houses use and is 1 on horizontal faces; kKey, 30 degrees off
// the x axis, gives those four azimuths four values.
#pragma once

#include <Eigen/Core>

#include "server/sim/scene.h"

namespace onav::sim {

// The lighting's terms (a unit normal's brightness = kAmbient + kHead * head + kSky * sky).
inline constexpr float kAmbient = 0.15f, kHead = 0.6f, kSky = 0.35f;
// The headlight's direction in the eye frame (x right, y up, z towards the viewer): behind,
// above and right of the camera.
inline constexpr float kHeadlight[3] = {0.267f, 0.356f, 0.895f};
// The modulation's strength and its world-frame direction (unit, horizontal: cos and sin of 30
// degrees).
inline constexpr float kContrast = 0.25f;
inline constexpr float kKey[3] = {0.8660254f, 0.0f, 0.5f};

// The headlight term of a face with world normal `normal` (unit, y up), averaged as above:
// exactly max(0, kHeadlight[1] * n_y) for a horizontal face. A zero normal is taken as a wall.
float baked_headlight(const Eigen::Vector3f& normal);

// An sRGB albedo lit from a world normal (unit, y up): sqrt(albedo^2 * brightness), clamped,
// where brightness = kAmbient + kHead * baked_headlight(n) * (1 + kContrast n . kKey) +
// kSky * (0.5 + 0.5 n_y).
Color3 baked_color(const Color3& albedo, const Eigen::Vector3f& normal);

// Every mesh's colours lit by its normals (a mesh without colours is the renderer's grey 160;
// without normals, area-weighted face normals summed at each vertex). Generated houses call it
// once (generate_house); their files hold the lit colours.
void bake_shading(SceneData* data);

}  // namespace onav::sim
