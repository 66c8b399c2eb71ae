// Low-poly primitives appended to a Mesh: the building blocks of procedural houses, their
// furniture, and the scenes tests build by hand. Every primitive is closed and wound
// counter-clockwise seen from outside, with flat normals (vertices are not shared between
// faces, so shading stays crisp).
#pragma once

#include <Eigen/Geometry>

#include "server/sim/scene.h"

namespace onav::sim {

// An axis-aligned box.
void add_box(const Eigen::AlignedBox3f& box, const Color3& color, Mesh* mesh);
// A box of half extents `half` (metres), centred at `center`, turned `yaw` radians about +y.
void add_box(const Eigen::Vector3f& center, const Eigen::Vector3f& half, float yaw,
             const Color3& color, Mesh* mesh);
// A vertical cylinder (axis +y) from `base` up `height` metres, with `segments` sides.
void add_cylinder(const Eigen::Vector3f& base, float radius, float height, int segments,
                  const Color3& color, Mesh* mesh);
// A horizontal quad facing up (+y) over [x0, x1] x [z0, z1] at height y (a floor), or facing
// down when `up` is false (a ceiling).
void add_horizontal_quad(float x0, float z0, float x1, float z1, float y, bool up,
                         const Color3& color, Mesh* mesh);

}  // namespace onav::sim
