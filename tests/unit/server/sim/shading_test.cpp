// server/sim/shading.h: the lighting generated houses bake into their vertex colours. For a
// level camera it is the per-frame headlight of the renderer before the bake exactly on
// horizontal faces, and elsewhere that term's mean over the directions a level camera sees the
// face from, weighted by its projected area.
#include "server/sim/shading.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>

#include "server/sim/shapes.h"

namespace onav::sim {
namespace {

// the renderer's per-frame lighting before the bake (GLSL shade() of server/sim/shading.h at
// 1634446), for a world normal seen by a level camera from azimuth phi off the normal
float per_frame_brightness(const Eigen::Vector3f& n, double phi) {
  const double r = std::sqrt(std::max(0.0, 1.0 - double(n.y()) * n.y()));
  const double head = std::max(0.0, 0.267 * r * std::sin(phi) + 0.356 * n.y() + 0.895 * r * std::cos(phi));
  return static_cast<float>(0.15 + 0.6 * head + 0.35 * (0.5 + 0.5 * n.y()));
}

uint8_t lit(uint8_t albedo, float brightness) {
  const float s = albedo / 255.0f;
  return static_cast<uint8_t>(std::lround(std::sqrt(std::clamp(s * s * brightness, 0.0f, 1.0f)) * 255.0f));
}

TEST(Shading, HorizontalFacesAreLitExactlyAsEachFrameLitThem) {
  EXPECT_FLOAT_EQ(baked_headlight({0, 1, 0}), 0.356f);   // a floor, a table top
  EXPECT_FLOAT_EQ(baked_headlight({0, -1, 0}), 0.0f);    // a ceiling: the light is above the eye
  EXPECT_FLOAT_EQ(baked_headlight({0, 2.5f, 0}), 0.356f);  // not unit
  const Color3 albedo(200, 120, 40);
  for (const double phi : {0.0, 0.7, -1.2}) {
    for (const Eigen::Vector3f n : {Eigen::Vector3f(0, 1, 0), Eigen::Vector3f(0, -1, 0)}) {
      const Color3 c = baked_color(albedo, n);
      for (int k = 0; k < 3; ++k) EXPECT_EQ(c[k], lit(albedo[k], per_frame_brightness(n, phi))) << k;
    }
  }
}

// a wall: the per-frame term's cos-weighted mean over phi in (-90, 90) degrees, by another rule
// (Simpson's, 20,000 intervals) than the bake's
TEST(Shading, OtherFacesTakeTheAreaWeightedMeanOverTheViewsOfALevelCamera) {
  for (const Eigen::Vector3f n : {Eigen::Vector3f(1, 0, 0), Eigen::Vector3f(0, 0, -1),
                                  Eigen::Vector3f(0.6f, 0.8f, 0), Eigen::Vector3f(0, -0.6f, 0.8f)}) {
    constexpr int kIntervals = 20000;
    double sum = 0, weights = 0;
    for (int i = 0; i <= kIntervals; ++i) {
      const double phi = std::numbers::pi * (double(i) / kIntervals - 0.5);
      const double simpson = (i == 0 || i == kIntervals) ? 1 : (i % 2 ? 4 : 2);
      const double head = (per_frame_brightness(n, phi) - 0.15 - 0.35 * (0.5 + 0.5 * n.y())) / 0.6;
      sum += simpson * std::cos(phi) * head;
      weights += simpson * std::cos(phi);
    }
    EXPECT_NEAR(baked_headlight(n), sum / weights, 1e-4) << n.transpose();
  }
  // a wall seen head-on was lit 0.895, edge-on 0.267 at most: the bake lies between
  const float wall = baked_headlight({1, 0, 0});
  EXPECT_GT(wall, 0.6f);
  EXPECT_LT(wall, 0.8f);
  EXPECT_FLOAT_EQ(baked_headlight({1, 0, 0}), baked_headlight({0, 0, 1}));  // any azimuth
  EXPECT_FLOAT_EQ(baked_headlight(Eigen::Vector3f::Zero()), wall);  // no normal: a wall
}

// the mean is the same at every azimuth; the world-frame modulation tells apart the four walls
// of a generated room (quarter turns) and averages to the mean over them
TEST(Shading, TheFourWallOrientationsOfAGeneratedRoomStayApartAndAverageToTheMean) {
  const Eigen::Vector3f walls[4] = {{1, 0, 0}, {0, 0, 1}, {-1, 0, 0}, {0, 0, -1}};
  const Color3 pale(200, 200, 200);
  std::set<int> values;
  double brightness = 0;
  for (const Eigen::Vector3f& n : walls) {
    values.insert(baked_color(pale, n)[0]);
    const double key = n.x() * kKey[0] + n.z() * kKey[2];
    brightness += kAmbient + kHead * baked_headlight(n) * (1 + kContrast * key) + kSky * 0.5;
  }
  EXPECT_EQ(values.size(), 4u);
  for (auto a = values.begin(), b = std::next(a); b != values.end(); ++a, ++b) EXPECT_GE(*b - *a, 3) << *a << " " << *b;
  EXPECT_NEAR(brightness / 4, kAmbient + kHead * baked_headlight(walls[0]) + kSky * 0.5, 1e-6);
}

TEST(Shading, BakingLightsEveryVertexByItsNormalGreyWithoutColours) {
  SceneData d;
  Mesh box;
  add_box(Eigen::AlignedBox3f(Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(1, 1, 1)), Color3(10, 200, 90), &box);
  Mesh grey = box;
  grey.colors.clear();
  Mesh unnormalled = box;
  unnormalled.normals.clear();  // the faces' own (a box's vertices are per face)
  d.meshes = {box, grey, unnormalled};
  bake_shading(&d);
  for (size_t v = 0; v < box.positions.size(); ++v) {
    EXPECT_EQ(d.meshes[0].colors[v], baked_color(Color3(10, 200, 90), box.normals[v])) << v;
    EXPECT_EQ(d.meshes[1].colors[v], baked_color(Color3::Constant(kDefaultGrey), box.normals[v])) << v;
    EXPECT_EQ(d.meshes[2].colors[v], d.meshes[0].colors[v]) << v;
  }
  // the bottom, which only the ambient term lights, is the darkest
  const auto first_with = [&](const Eigen::Vector3f& n) {
    for (size_t v = 0; v < box.normals.size(); ++v)
      if (box.normals[v].isApprox(n)) return d.meshes[0].colors[v];
    ADD_FAILURE() << "no face with normal " << n.transpose();
    return Color3(0, 0, 0);
  };
  const Color3 top = first_with({0, 1, 0}), side = first_with({1, 0, 0}), bottom = first_with({0, -1, 0});
  EXPECT_GT(top[1], bottom[1] + 50);
  EXPECT_GT(side[1], bottom[1] + 50);
}

}  // namespace
}  // namespace onav::sim
