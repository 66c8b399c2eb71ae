#include "server/sim/topdown.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
// OpenCV's headers reach this test only when its CMake target has OpenCV's include directories
// (tests/unit/server/sim/CMakeLists.txt); without them the PNGs are checked structurally only.
#if __has_include(<opencv2/imgcodecs.hpp>)
#include <opencv2/imgcodecs.hpp>
#define ONAV_TOPDOWN_TEST_HAS_OPENCV 1
#else
#define ONAV_TOPDOWN_TEST_HAS_OPENCV 0
#endif

#include "common/check.h"
#include "common/categories.h"
#include "server/sim/house_generator.h"
#include "server/sim/navmesh.h"
#include "server/sim/shapes.h"
#include "tests/support/temp_dir.h"

namespace onav::sim {
namespace {

namespace fs = std::filesystem;

// a fresh directory for one test (tests/support/temp_dir.h)
struct TempDir : testing::TempDir {
  TempDir() : testing::TempDir("topdown") {}
};

constexpr InstanceId kChairId = 7;
const Eigen::Vector3f kChairCentre(2.0f, 0.45f, 2.5f);

void add_instance(SceneData* d, InstanceId id, int mpcat40, Mesh mesh) {
  Instance inst;
  inst.id = id;
  inst.mpcat40 = mpcat40;
  inst.name = std::string(mpcat40_name(mpcat40)) + "_" + std::to_string(id);
  inst.level = 0;
  d->instances.push_back(inst);
  d->meshes.push_back(std::move(mesh));
}

// A 6 x 5 m walled room with a chair and a table (goals), and a closed closet in one corner
// whose floor is a second navmesh island.
std::shared_ptr<const Scene> make_room() {
  SceneData d;
  d.name = "topdown-room";
  d.closed_geometry = true;
  Level level;
  level.floor_y = 0;
  level.ceiling_y = 2.5f;
  level.bounds = Eigen::AlignedBox3f(Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(6, 2.5f, 5));
  d.levels.push_back(level);

  Mesh floor;
  add_horizontal_quad(0, 0, 6, 5, 0, true, Color3(112, 128, 144), &floor);
  add_instance(&d, 0, mpcat40::kFloor, std::move(floor));

  Mesh walls;
  auto wall = [&](float x0, float z0, float x1, float z1) {
    add_box(Eigen::AlignedBox3f(Eigen::Vector3f(x0, 0, z0), Eigen::Vector3f(x1, 2.5f, z1)),
            Color3(174, 199, 232), &walls);
  };
  wall(0, 0, 6, 0.1f);
  wall(0, 4.9f, 6, 5);
  wall(0, 0.1f, 0.1f, 4.9f);
  wall(5.9f, 0.1f, 6, 4.9f);
  wall(4.2f, 0.1f, 4.3f, 1.7f);  // the closet: x 4.3..5.9, z 0.1..1.6
  wall(4.2f, 1.6f, 5.9f, 1.7f);
  add_instance(&d, 1, mpcat40::kWall, std::move(walls));

  Mesh chair;
  add_box(kChairCentre, Eigen::Vector3f(0.25f, 0.45f, 0.25f), 0.4f, Color3(1, 2, 3), &chair);
  add_instance(&d, kChairId, mpcat40::kChair, std::move(chair));

  Mesh table;
  add_box(Eigen::AlignedBox3f(Eigen::Vector3f(1, 0, 3.5f), Eigen::Vector3f(2, 0.75f, 4.3f)),
          Color3(4, 5, 6), &table);
  add_instance(&d, 3, mpcat40::kTable, std::move(table));
  return Scene::build(std::move(d));
}

using Bgr = std::array<uint8_t, 3>;

struct Pixel {
  int x = 0, y = 0;  // column, row
};

struct Image {
  std::vector<uint8_t> bgr;
  int width = 0, height = 0;

  Bgr at(int col, int row) const {
    const size_t i =
        3 * (static_cast<size_t>(row) * static_cast<size_t>(width) + static_cast<size_t>(col));
    return {bgr[i], bgr[i + 1], bgr[i + 2]};
  }
  Bgr at(Pixel p) const { return at(p.x, p.y); }
};

Image draw(const Scene& scene, const TopDownOptions& options) {
  Image img;
  img.bgr = draw_topdown(scene, options, &img.width, &img.height);
  EXPECT_EQ(img.bgr.size(), static_cast<size_t>(img.width) * static_cast<size_t>(img.height) * 3);
  return img;
}

Bgr bgr(const Color3& c) { return {c.z(), c.y(), c.x()}; }

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

uint32_t be32(const std::string& s, size_t at) {
  return static_cast<uint32_t>(static_cast<uint8_t>(s[at])) << 24 |
         static_cast<uint32_t>(static_cast<uint8_t>(s[at + 1])) << 16 |
         static_cast<uint32_t>(static_cast<uint8_t>(s[at + 2])) << 8 |
         static_cast<uint32_t>(static_cast<uint8_t>(s[at + 3]));
}

uint32_t crc32(const char* data, size_t n) {
  uint32_t c = 0xffffffffu;
  for (size_t i = 0; i < n; ++i) {
    c ^= static_cast<uint8_t>(data[i]);
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return ~c;
}

// A PNG file's structure: signature, chunks with good CRCs, IHDR first, IDAT, IEND last.
struct PngInfo {
  bool valid = false;
  int width = 0, height = 0, bit_depth = 0, colour_type = -1;
};

PngInfo inspect_png(const fs::path& path) {
  const std::string s = slurp(path);
  PngInfo info;
  if (s.size() < 8 || s.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0) return info;
  size_t at = 8;
  bool idat = false, iend = false;
  while (at + 12 <= s.size() && !iend) {
    const uint32_t len = be32(s, at);
    if (at + 12 + len > s.size()) return info;
    const std::string type = s.substr(at + 4, 4);
    if (crc32(s.data() + at + 4, len + 4) != be32(s, at + 8 + len)) return info;
    if (at == 8) {
      if (type != "IHDR" || len != 13) return info;
      info.width = static_cast<int>(be32(s, at + 8));
      info.height = static_cast<int>(be32(s, at + 12));
      info.bit_depth = static_cast<uint8_t>(s[at + 16]);
      info.colour_type = static_cast<uint8_t>(s[at + 17]);
    }
    idat = idat || type == "IDAT";
    iend = type == "IEND";
    at += 12 + len;
  }
  info.valid = idat && iend;
  return info;
}

// The map's pixel of a world point for a map of the room without a legend: the map is the
// level's bounds at metres_per_pixel, inside an equal margin on the left and the right.
Pixel pixel_of(const Image& img, const Scene& scene, float mpp, const Eigen::Vector3f& p) {
  const Eigen::AlignedBox3f& b = scene.levels()[0].bounds;
  const int map_w = static_cast<int>(std::ceil((b.max().x() - b.min().x()) / mpp));
  const int margin = (img.width - map_w) / 2;
  return {margin + static_cast<int>(std::floor((p.x() - b.min().x()) / mpp)),
          margin + static_cast<int>(std::floor((p.z() - b.min().z()) / mpp))};
}

TEST(TopDown, SizeFollowsBoundsAndScale) {
  const auto scene = make_room();
  const Eigen::AlignedBox3f& b = scene->levels()[0].bounds;
  const float dx = b.max().x() - b.min().x(), dz = b.max().z() - b.min().z();
  TopDownOptions options;
  options.legend = false;
  std::set<int> extra_w, extra_h;
  for (float mpp : {0.02f, 0.05f, 0.1f}) {
    options.metres_per_pixel = mpp;
    const Image img = draw(*scene, options);
    const int map_w = static_cast<int>(std::ceil(dx / mpp));
    const int map_h = static_cast<int>(std::ceil(dz / mpp));
    EXPECT_GT(img.width, map_w);
    EXPECT_GT(img.height, map_h);
    EXPECT_EQ((img.width - map_w) % 2, 0);  // the same margin left and right
    extra_w.insert(img.width - map_w);
    extra_h.insert(img.height - map_h);
  }
  // margins and the scale band do not depend on the scale
  EXPECT_EQ(extra_w.size(), 1u);
  EXPECT_EQ(extra_h.size(), 1u);

  // the legend adds a fixed width
  options.metres_per_pixel = 0.02f;
  const Image plain = draw(*scene, options);
  options.legend = true;
  const Image with_legend = draw(*scene, options);
  options.metres_per_pixel = 0.05f;
  const Image coarse_with_legend = draw(*scene, options);
  options.legend = false;
  const Image coarse = draw(*scene, options);
  EXPECT_GT(with_legend.width, plain.width);
  EXPECT_EQ(with_legend.width - plain.width, coarse_with_legend.width - coarse.width);
}

TEST(TopDown, NavmeshWhereTheFloorIsObjectsInTheirColours) {
  const auto scene = make_room();
  ASSERT_EQ(scene->navmesh().island_count(), 2);
  TopDownOptions options;
  options.legend = false;
  const float mpp = options.metres_per_pixel;
  const Image img = draw(*scene, options);
  const Bgr background = img.at(0, 0);

  // open floor: the navmesh's grey
  const Pixel open = pixel_of(img, *scene, mpp, {3.5f, 0, 1.5f});
  const Bgr grey = img.at(open);
  EXPECT_NE(grey, background);
  EXPECT_EQ(grey[0], grey[1]);
  EXPECT_EQ(grey[1], grey[2]);
  EXPECT_EQ(img.at(pixel_of(img, *scene, mpp, {3.0f, 0, 3.0f})), grey);

  // the closet's floor, another island: navmesh, in another tint
  const Pixel closet = pixel_of(img, *scene, mpp, {5.1f, 0, 0.85f});
  const Bgr tint = img.at(closet);
  EXPECT_NE(tint, background);
  EXPECT_NE(tint, grey);

  // a wall, the chair and the table in their categories' colours
  const Pixel wall = pixel_of(img, *scene, mpp, {0.05f, 0, 2.5f});
  EXPECT_EQ(img.at(wall), bgr(category_color(mpcat40::kWall)));
  const Pixel chair = pixel_of(img, *scene, mpp, kChairCentre);
  EXPECT_EQ(img.at(chair), bgr(category_color(mpcat40::kChair)));
  const Pixel table = pixel_of(img, *scene, mpp, {1.5f, 0, 3.9f});
  EXPECT_EQ(img.at(table), bgr(category_color(mpcat40::kTable)));

  // outside the room: background
  const Pixel outside = pixel_of(img, *scene, mpp, {-0.1f, 0, -0.1f});
  EXPECT_EQ(img.at(outside), background);
}

TEST(TopDown, LegendShowsTheGoalCategoriesPresent) {
  const auto scene = make_room();
  TopDownOptions options;
  options.legend = false;
  const Image plain = draw(*scene, options);
  options.legend = true;
  const Image img = draw(*scene, options);
  // the panel right of the map: swatches of chair and table, none of bed
  auto count = [&](const Color3& c) {
    int n = 0;
    for (int r = 0; r < img.height; ++r) {
      for (int col = plain.width; col < img.width; ++col) n += img.at(col, r) == bgr(c) ? 1 : 0;
    }
    return n;
  };
  EXPECT_GE(count(category_color(mpcat40::kChair)), 50);
  EXPECT_GE(count(category_color(mpcat40::kTable)), 50);
  EXPECT_EQ(count(category_color(mpcat40::kBed)), 0);
}

TEST(TopDown, PathIsDrawn) {
  const auto scene = make_room();
  TopDownOptions options;
  options.legend = false;
  const Image before = draw(*scene, options);
  options.path = {{2.5f, 0, 1.0f}, {3.5f, 0, 1.0f}, {3.5f, 0, 2.0f}};
  const Image after = draw(*scene, options);
  ASSERT_EQ(before.width, after.width);
  const Pixel mid = pixel_of(after, *scene, options.metres_per_pixel, {3.0f, 0, 1.0f});
  EXPECT_NE(before.at(mid), after.at(mid));
  const Pixel away = pixel_of(after, *scene, options.metres_per_pixel, {3.0f, 0, 3.0f});
  EXPECT_EQ(before.at(away), after.at(away));
}

TEST(TopDown, RefusesAMissingLevelOrABadScale) {
  const auto scene = make_room();
  TopDownOptions options;
  options.level = 1;
  int w = 0, h = 0;
  EXPECT_THROW(draw_topdown(*scene, options, &w, &h), Error);
  options.level = 0;
  options.metres_per_pixel = 0;
  EXPECT_THROW(draw_topdown(*scene, options, &w, &h), Error);
}

TEST(TopDown, GeneratedHouseEveryLevel) {
  // the navmesh's grey, from the room
  const auto room = make_room();
  TopDownOptions room_options;
  room_options.legend = false;
  const Image room_img = draw(*room, room_options);
  const Pixel open = pixel_of(room_img, *room, room_options.metres_per_pixel, {3.5f, 0, 1.5f});
  const Bgr grey = room_img.at(open);

  const auto scene = Scene::build(generate_house(4));
  ASSERT_GE(scene->levels().size(), 1u);
  for (int level = 0; level < static_cast<int>(scene->levels().size()); ++level) {
    TopDownOptions options;
    options.level = level;
    options.metres_per_pixel = 0.05f;
    const Image img = draw(*scene, options);
    EXPECT_GT(img.width, 100);
    EXPECT_GT(img.height, 100);
    // some navmesh (a grey pixel) on every level
    bool navmesh = false;
    for (size_t i = 0; i + 2 < img.bgr.size() && !navmesh; i += 3) {
      navmesh = Bgr{img.bgr[i], img.bgr[i + 1], img.bgr[i + 2]} == grey;
    }
    EXPECT_TRUE(navmesh) << "level " << level;
  }
}

TEST(CategoryColor, DistinctAndNeverBlack) {
  std::set<std::array<uint8_t, 3>> seen;
  for (int id = 0; id < kNumMpcat40; ++id) {
    const Color3 c = category_color(id);
    EXPECT_FALSE(c.x() == 0 && c.y() == 0 && c.z() == 0) << id;  // black: no geometry
    seen.insert({c.x(), c.y(), c.z()});
    EXPECT_TRUE(category_color(id) == c);  // stable
  }
  EXPECT_EQ(seen.size(), static_cast<size_t>(kNumMpcat40));
  EXPECT_TRUE(category_color(-1) == category_color(mpcat40::kVoid));
  EXPECT_TRUE(category_color(kNumMpcat40) == category_color(mpcat40::kVoid));
  EXPECT_TRUE(category_color(mpcat40::kChair) == Color3(0x98, 0xdf, 0x8a));  // mpcat40.tsv
}

TEST(TopDownPng, WritesAReadablePngAndNamesAnUnwritablePath) {
  TempDir dir;
  const auto scene = make_room();
  TopDownOptions options;
  const fs::path png = dir.path() / "room_topdown.png";
  write_topdown_png(*scene, options, png);
  const Image img = draw(*scene, options);
  const PngInfo info = inspect_png(png);
  EXPECT_TRUE(info.valid);
  EXPECT_EQ(info.width, img.width);
  EXPECT_EQ(info.height, img.height);
  EXPECT_EQ(info.bit_depth, 8);
  EXPECT_EQ(info.colour_type, 2);  // RGB
#if ONAV_TOPDOWN_TEST_HAS_OPENCV
  const cv::Mat read = cv::imread(png.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(read.empty());
  ASSERT_EQ(read.cols, img.width);
  ASSERT_EQ(read.rows, img.height);
  ASSERT_TRUE(read.isContinuous());
  EXPECT_TRUE(std::equal(img.bgr.begin(), img.bgr.end(), read.data));
#endif

  const fs::path missing = dir.path() / "no_such_dir" / "x.png";
  try {
    write_topdown_png(*scene, options, missing);
    ADD_FAILURE() << "no error for " << missing;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(missing.string()), std::string::npos) << e.what();
  }
  EXPECT_THROW(write_topdown_png(*scene, options, dir.path()), Error);  // a directory
}

TEST(ViewPngs, RgbDepthAndSemanticsFromAFrame) {
  TempDir dir;
  const auto scene = make_room();
  Frame frame;
  frame.width = 4;
  frame.height = 2;
  for (int i = 0; i < 8; ++i) {
    frame.rgb.insert(frame.rgb.end(),
                     {static_cast<uint8_t>(10 * i), 100, static_cast<uint8_t>(250 - i)});
  }
  frame.depth = {0.0f, 2.5f, 5.0f, 10.0f, 0.001f, 1.0f, std::nanf(""), -1.0f};
  frame.ids = {kNoInstance, kChairId, 123456, 1, 0, 3, kNoInstance, kChairId};
  const fs::path stem = dir.path() / "ep3_view0";
  write_view_pngs(*scene, frame, stem);
  for (const char* suffix : {"_rgb.png", "_depth.png", "_sem.png"}) {
    const PngInfo info = inspect_png(stem.string() + suffix);
    EXPECT_TRUE(info.valid) << suffix;
    EXPECT_EQ(info.width, 4) << suffix;
    EXPECT_EQ(info.height, 2) << suffix;
    EXPECT_EQ(info.colour_type, std::string(suffix) == "_depth.png" ? 0 : 2) << suffix;
  }
#if ONAV_TOPDOWN_TEST_HAS_OPENCV
  auto bgr_at = [](const cv::Mat& m, int i) {
    const cv::Vec3b v = m.at<cv::Vec3b>(i / 4, i % 4);
    return Bgr{v[0], v[1], v[2]};
  };
  const cv::Mat rgb = cv::imread(stem.string() + "_rgb.png", cv::IMREAD_COLOR);
  ASSERT_EQ(rgb.cols, 4);
  ASSERT_EQ(rgb.rows, 2);
  for (int i = 0; i < 8; ++i) {
    const size_t k = 3 * static_cast<size_t>(i);
    EXPECT_EQ(bgr_at(rgb, i), (Bgr{frame.rgb[k + 2], frame.rgb[k + 1], frame.rgb[k]})) << i;
  }

  // greyscale over 0..5 m; no geometry (0, or not a depth) black, the nearest hit at least 1
  const cv::Mat depth = cv::imread(stem.string() + "_depth.png", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth.type(), CV_8UC1);
  const uint8_t want_depth[8] = {0, 128, 255, 255, 1, 51, 0, 0};
  for (int i = 0; i < 8; ++i) EXPECT_EQ(depth.at<uint8_t>(i / 4, i % 4), want_depth[i]) << i;

  // by category; kNoInstance black, an unknown id void
  const cv::Mat sem = cv::imread(stem.string() + "_sem.png", cv::IMREAD_COLOR);
  ASSERT_EQ(sem.cols, 4);
  const int want_category[8] = {
      -1, mpcat40::kChair, mpcat40::kVoid, mpcat40::kWall, mpcat40::kFloor, mpcat40::kTable,
      -1, mpcat40::kChair};
  for (int i = 0; i < 8; ++i) {
    const Bgr want = want_category[i] < 0 ? Bgr{0, 0, 0} : bgr(category_color(want_category[i]));
    EXPECT_EQ(bgr_at(sem, i), want) << i;
  }
#endif

  // a frame with depth only writes only the depth file; an unwritable stem is an error
  Frame depth_only;
  depth_only.width = 4;
  depth_only.height = 2;
  depth_only.depth = frame.depth;
  write_view_pngs(*scene, depth_only, dir.path() / "d");
  EXPECT_TRUE(fs::exists(dir.path() / "d_depth.png"));
  EXPECT_FALSE(fs::exists(dir.path() / "d_rgb.png"));
  EXPECT_FALSE(fs::exists(dir.path() / "d_sem.png"));
  EXPECT_THROW(write_view_pngs(*scene, frame, dir.path() / "gone" / "v"), Error);
}

}  // namespace
}  // namespace onav::sim
