#include "server/sim/shapes.h"

#include <array>
#include <cmath>

namespace onav::sim {

namespace {

// appends a quad a-b-c-d (counter-clockwise seen from the side `normal` points to)
void add_quad(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
              const Eigen::Vector3f& d, const Color3& color, Mesh* mesh) {
  const Eigen::Vector3f n = (b - a).cross(c - a).normalized();
  const auto base = static_cast<uint32_t>(mesh->positions.size());
  for (const Eigen::Vector3f* p : {&a, &b, &c, &d}) {
    mesh->positions.push_back(*p);
    mesh->normals.push_back(n);
    mesh->colors.push_back(color);
  }
  for (uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) mesh->indices.push_back(base + i);
}

}  // namespace

void add_box(const Eigen::AlignedBox3f& box, const Color3& color, Mesh* mesh) {
  add_box(box.center(), box.sizes() / 2, 0.0f, color, mesh);
}

void add_box(const Eigen::Vector3f& center, const Eigen::Vector3f& half, float yaw,
             const Color3& color, Mesh* mesh) {
  const Eigen::Matrix3f r = Eigen::AngleAxisf(yaw, Eigen::Vector3f::UnitY()).toRotationMatrix();
  // corner k: bit 0 x, bit 1 y, bit 2 z (set = positive side)
  std::array<Eigen::Vector3f, 8> c;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3f local((k & 1) ? half.x() : -half.x(), (k & 2) ? half.y() : -half.y(),
                                (k & 4) ? half.z() : -half.z());
    c[static_cast<size_t>(k)] = center + r * local;
  }
  add_quad(c[1], c[3], c[7], c[5], color, mesh);  // +x
  add_quad(c[0], c[4], c[6], c[2], color, mesh);  // -x
  add_quad(c[2], c[6], c[7], c[3], color, mesh);  // +y
  add_quad(c[0], c[1], c[5], c[4], color, mesh);  // -y
  add_quad(c[4], c[5], c[7], c[6], color, mesh);  // +z
  add_quad(c[0], c[2], c[3], c[1], color, mesh);  // -z
}

void add_cylinder(const Eigen::Vector3f& base, float radius, float height, int segments,
                  const Color3& color, Mesh* mesh) {
  const Eigen::Vector3f up(0, height, 0);
  const float step = 2.0f * static_cast<float>(M_PI) / static_cast<float>(segments);
  auto rim = [&](int i) {
    const float a = step * static_cast<float>(i % segments);
    return Eigen::Vector3f(base.x() + radius * std::cos(a), base.y(), base.z() - radius * std::sin(a));
  };
  for (int i = 0; i < segments; ++i) {
    const Eigen::Vector3f p0 = rim(i), p1 = rim(i + 1);
    // side (seen from outside: p0 bottom, p1 bottom, p1 top, p0 top)
    add_quad(p0, p1, p1 + up, p0 + up, color, mesh);
  }
  // caps as triangle fans with flat normals
  for (int cap = 0; cap < 2; ++cap) {
    const Eigen::Vector3f centre = base + (cap ? up : Eigen::Vector3f::Zero());
    const Eigen::Vector3f n(0, cap ? 1.0f : -1.0f, 0);
    const auto first = static_cast<uint32_t>(mesh->positions.size());
    mesh->positions.push_back(centre);
    mesh->normals.push_back(n);
    mesh->colors.push_back(color);
    for (int i = 0; i < segments; ++i) {
      mesh->positions.push_back(rim(i) + (cap ? up : Eigen::Vector3f::Zero()));
      mesh->normals.push_back(n);
      mesh->colors.push_back(color);
    }
    for (int i = 0; i < segments; ++i) {
      const uint32_t a = first + 1 + static_cast<uint32_t>(i);
      const uint32_t b = first + 1 + static_cast<uint32_t>((i + 1) % segments);
      // rim runs counter-clockwise seen from above (angle grows from +x towards -z)
      if (cap) {
        mesh->indices.insert(mesh->indices.end(), {first, a, b});
      } else {
        mesh->indices.insert(mesh->indices.end(), {first, b, a});
      }
    }
  }
}

void add_horizontal_quad(float x0, float z0, float x1, float z1, float y, bool up,
                         const Color3& color, Mesh* mesh) {
  const Eigen::Vector3f a(x0, y, z1), b(x1, y, z1), c(x1, y, z0), d(x0, y, z0);
  if (up) {
    add_quad(a, b, c, d, color, mesh);
  } else {
    add_quad(d, c, b, a, color, mesh);
  }
}

}  // namespace onav::sim
