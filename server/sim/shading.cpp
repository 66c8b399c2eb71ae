#include "server/sim/shading.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace onav::sim {

float baked_headlight(const Eigen::Vector3f& normal) {
  const float len = normal.norm();
  const float ny = len > 1e-6f && std::isfinite(len) ? std::clamp(normal.y() / len, -1.0f, 1.0f) : 0.0f;
  const float r = std::sqrt(std::max(0.0f, 1.0f - ny * ny));  // the horizontal part's length
  if (r == 0) return std::max(0.0f, kHeadlight[1] * ny);
  // a level camera sees the face from azimuth phi off its normal: in the eye frame the normal
  // is (r sin phi, n_y, r cos phi). The midpoint rule over (-pi/2, pi/2), weighted by cos phi.
  constexpr int kSteps = 256;
  double sum = 0, weights = 0;
  for (int i = 0; i < kSteps; ++i) {
    const double phi = std::numbers::pi * ((i + 0.5) / kSteps - 0.5);
    const double w = std::cos(phi);
    const double head = kHeadlight[0] * r * std::sin(phi) + kHeadlight[1] * ny + kHeadlight[2] * r * std::cos(phi);
    sum += w * std::max(0.0, head);
    weights += w;
  }
  return static_cast<float>(sum / weights);
}

Color3 baked_color(const Color3& albedo, const Eigen::Vector3f& normal) {
  const float len = normal.norm();
  const float ny = len > 1e-6f && std::isfinite(len) ? normal.y() / len : 0.0f;
  const float sky = 0.5f + 0.5f * ny;
  const float key = len > 1e-6f && std::isfinite(len) ? (normal.x() * kKey[0] + normal.z() * kKey[2]) / len : 0.0f;
  const float brightness = kAmbient + kHead * baked_headlight(normal) * (1 + kContrast * key) + kSky * sky;
  Color3 out;
  for (int k = 0; k < 3; ++k) {
    const float srgb = albedo[k] / 255.0f;
    const float lit = std::sqrt(std::clamp(srgb * srgb * brightness, 0.0f, 1.0f));
    out[k] = static_cast<uint8_t>(std::lround(lit * 255.0f));
  }
  return out;
}

void bake_shading(SceneData* data) {
  for (Mesh& m : data->meshes) {
    if (m.colors.empty()) m.colors.assign(m.positions.size(), Color3::Constant(kDefaultGrey));
    std::vector<Eigen::Vector3f> normals = m.normals;
    if (normals.empty()) {
      normals.assign(m.positions.size(), Eigen::Vector3f::Zero());
      for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
        const uint32_t a = m.indices[t], b = m.indices[t + 1], c = m.indices[t + 2];
        const Eigen::Vector3f n = (m.positions[b] - m.positions[a]).cross(m.positions[c] - m.positions[a]);
        normals[a] += n;
        normals[b] += n;
        normals[c] += n;
      }
    }
    for (size_t v = 0; v < m.colors.size() && v < normals.size(); ++v)
      m.colors[v] = baked_color(m.colors[v], normals[v]);
  }
}

}  // namespace onav::sim
