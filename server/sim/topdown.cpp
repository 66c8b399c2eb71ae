#include "server/sim/topdown.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <system_error>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/check.h"
#include "common/categories.h"
#include "server/sim/navmesh.h"

namespace onav::sim {

namespace fs = std::filesystem;

namespace {

// mpcat40.tsv's display colours (sRGB), except unlabeled: #000000 there, dark grey here, so
// that black means "no geometry" in semantic previews
constexpr std::array<uint32_t, kNumMpcat40> kPalette = {
    0xffffff, 0xaec7e8, 0x708090, 0x98df8a, 0xc5b0d5, 0xff7f0e, 0xd62728, 0x1f77b4, 0xbcbd22,
    0xff9896, 0x2ca02c, 0xe377c2, 0xde9ed6, 0x9467bd, 0x8ca252, 0x843c39, 0x9edae5, 0x9c9ede,
    0xe7969c, 0x637939, 0x8c564b, 0xdbdb8d, 0xd6616b, 0xcedb9c, 0xe7ba52, 0x393b79, 0xa55194,
    0xad494a, 0xb5cf6b, 0x5254a3, 0xbd9e39, 0xc49c94, 0xf7b6d2, 0x6b6ecf, 0xffbb78, 0xc7c7c7,
    0x8c6d31, 0xe7cb94, 0xce6dbd, 0x17becf, 0x7f7f7f, 0x3f3f3f};

// the map's own colours (BGR)
const cv::Scalar kBackground(230, 239, 242);   // warm off-white
const cv::Scalar kNavigable(200, 200, 200);    // the largest island
const cv::Scalar kOtherIsland(190, 155, 150);  // grey-blue: islands the agent may not reach
const cv::Scalar kInk(30, 30, 30);             // outlines, text, scale bar
const cv::Scalar kHalo(255, 255, 255);
const cv::Scalar kPathColour(40, 40, 220);
const cv::Scalar kPathStart(40, 160, 40);

constexpr int kMarginPx = 12;        // around the map, on every side
constexpr int kScaleBandPx = 30;     // below the map: the scale bar
constexpr int kLegendWidthPx = 200;  // right of the map
constexpr int kLegendRowPx = 18;
constexpr int kSubpixelBits = 4;  // fixed-point vertices for cv::fillConvexPoly
constexpr double kMaxPixels = 2.0e8;
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kFontScale = 0.4;

cv::Scalar bgr(const Color3& c) { return cv::Scalar(c.z(), c.y(), c.x()); }

// World (x, z) to image pixels of one map.
struct MapFrame {
  float x0 = 0, z0 = 0;  // world coordinates of the map's top-left corner
  float mpp = 0.02f;     // metres per pixel
  int map_w = 0, map_h = 0;

  // continuous image coordinates (OpenCV's: integer values are pixel centres)
  cv::Point2f to_image(const Eigen::Vector3f& p) const {
    return {kMarginPx + (p.x() - x0) / mpp - 0.5f, kMarginPx + (p.z() - z0) / mpp - 0.5f};
  }
  cv::Point to_fixed(const Eigen::Vector3f& p) const {
    const cv::Point2f q = to_image(p);
    constexpr float s = 1 << kSubpixelBits;
    return {static_cast<int>(std::lround(q.x * s)), static_cast<int>(std::lround(q.y * s))};
  }
  cv::Point to_pixel(const Eigen::Vector3f& p) const {
    const cv::Point2f q = to_image(p);
    return {static_cast<int>(std::lround(q.x)), static_cast<int>(std::lround(q.y))};
  }
};

void fill_triangle(const MapFrame& f, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                   const Eigen::Vector3f& c, const cv::Scalar& colour, cv::Mat* img) {
  const cv::Point pts[3] = {f.to_fixed(a), f.to_fixed(b), f.to_fixed(c)};
  cv::fillConvexPoly(*img, pts, 3, colour, cv::LINE_8, kSubpixelBits);
}

// Text with a light halo, legible on any fill.
void put_label(const std::string& text, cv::Point at, cv::Mat* img) {
  cv::putText(*img, text, at, kFont, kFontScale, kHalo, 3, cv::LINE_AA);
  cv::putText(*img, text, at, kFont, kFontScale, kInk, 1, cv::LINE_AA);
}

bool on_level(const Scene& scene, const Instance& inst, int level) {
  if (inst.level >= 0) return inst.level == level;
  return !inst.bounds.isEmpty() && scene.level_at(inst.bounds.min().y()) == level;
}

void draw_scale_bar(const MapFrame& f, cv::Mat* img) {
  const int len = std::max(1, static_cast<int>(std::lround(1.0f / f.mpp)));
  const int y = kMarginPx + f.map_h + kScaleBandPx / 2;
  const int x0 = kMarginPx, x1 = kMarginPx + len;
  cv::line(*img, {x0, y}, {x1, y}, kInk, 2);
  cv::line(*img, {x0, y - 4}, {x0, y + 4}, kInk, 1);
  cv::line(*img, {x1, y - 4}, {x1, y + 4}, kInk, 1);
  put_label("1 m", {x1 + 6, y + 4}, img);
}

struct LegendEntry {
  cv::Scalar colour;
  std::string text;
};

int legend_height(size_t entries) {
  return kMarginPx + kLegendRowPx * static_cast<int>(entries + 1) + kMarginPx;
}

void draw_legend(const std::vector<LegendEntry>& entries, int x, cv::Mat* img) {
  int y = kMarginPx + kLegendRowPx - 5;
  put_label("legend", {x, y}, img);
  for (const LegendEntry& e : entries) {
    y += kLegendRowPx;
    cv::rectangle(*img, cv::Rect(x, y - 11, 12, 12), e.colour, cv::FILLED);
    cv::rectangle(*img, cv::Rect(x, y - 11, 12, 12), kInk, 1);
    put_label(e.text, {x + 18, y}, img);
  }
}

// Writes bytes to `path`; onav::Error naming the path when it cannot.
void write_bytes(const fs::path& path, const std::vector<uint8_t>& bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  int err = errno;
  if (f != nullptr) {
    const size_t n = std::fwrite(bytes.data(), 1, bytes.size(), f);
    err = errno;
    const bool closed = std::fclose(f) == 0;
    if (!closed) err = errno;
    if (n == bytes.size() && closed) return;
  }
  std::string why = std::error_code(err, std::generic_category()).message();
  std::error_code ec;
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  if (!fs::is_directory(dir, ec)) why = "directory " + dir.string() + " does not exist";
  throw Error(path.string() + ": cannot write (" + why + ")");
}

void write_png(const fs::path& path, const cv::Mat& bgr_image) {
  std::vector<uint8_t> png;
  bool ok = false;
  try {
    ok = cv::imencode(".png", bgr_image, png);
  } catch (const cv::Exception& e) {
    throw Error(path.string() + ": cannot encode PNG (" + e.what() + ")");
  }
  if (!ok) throw Error(path.string() + ": cannot encode PNG");
  write_bytes(path, png);
}

cv::Mat draw_topdown_mat(const Scene& scene, const TopDownOptions& options) {
  const std::string& name = scene.name();
  const int nlevels = static_cast<int>(scene.levels().size());
  if (options.level < 0 || options.level >= std::max(1, nlevels)) {
    throw Error("scene " + name + ": no level " + std::to_string(options.level) + " (it has " +
                std::to_string(nlevels) + ")");
  }
  if (!(options.metres_per_pixel > 0) || !std::isfinite(options.metres_per_pixel)) {
    throw Error("scene " + name + ": metres_per_pixel must be positive, not " +
                std::to_string(options.metres_per_pixel));
  }

  // the level's extent (the scene's when the level has no bounds)
  const Level* level = nlevels > 0 ? &scene.levels()[static_cast<size_t>(options.level)] : nullptr;
  const Eigen::AlignedBox3f region =
      level != nullptr && !level->bounds.isEmpty() ? level->bounds : scene.bounds();
  const float floor_y = level != nullptr ? level->floor_y : region.min().y();
  MapFrame f;
  f.mpp = options.metres_per_pixel;
  f.x0 = region.min().x();
  f.z0 = region.min().z();
  const float dx = region.max().x() - region.min().x();
  const float dz = region.max().z() - region.min().z();
  const double w = std::ceil(dx / f.mpp), h = std::ceil(dz / f.mpp);
  if (!(w * h <= kMaxPixels)) {
    throw Error("scene " + name + ": a map of " + std::to_string(dx) + " x " + std::to_string(dz) +
                " m at " + std::to_string(f.mpp) + " m per pixel is too large");
  }
  f.map_w = std::max(1, static_cast<int>(w));
  f.map_h = std::max(1, static_cast<int>(h));

  // the goal categories on this level, for the legend
  std::set<int> goals;
  for (const Instance& inst : scene.instances()) {
    if (inst.goal_category >= 0 && on_level(scene, inst, options.level))
      goals.insert(inst.goal_category);
  }
  const NavMesh& navmesh = scene.navmesh();
  std::vector<LegendEntry> legend = {{kNavigable, "navigable"}};
  if (navmesh.island_count() > 1) legend.push_back({kOtherIsland, "other islands"});
  for (int g : goals) {
    legend.push_back(
        {bgr(category_color(goal_category_mpcat40(g))), std::string(goal_category_name(g))});
  }

  const int width = kMarginPx + f.map_w + kMarginPx + (options.legend ? kLegendWidthPx : 0);
  const int height = std::max(kMarginPx + f.map_h + kScaleBandPx,
                              options.legend ? legend_height(legend.size()) : 0);
  cv::Mat img(height, width, CV_8UC3, kBackground);

  // the navmesh's triangles of this level, by island
  std::vector<Eigen::Vector3f> tri;
  std::vector<int> islands;
  navmesh.triangles(&tri, &islands);
  const int largest = navmesh.largest_island();
  for (size_t t = 0; t + 2 < tri.size(); t += 3) {
    const float y = (tri[t].y() + tri[t + 1].y() + tri[t + 2].y()) / 3.0f;
    if (scene.level_at(y) != options.level) continue;
    const bool main_island = islands.empty() || islands[t / 3] == largest;
    fill_triangle(f, tri[t], tri[t + 1], tri[t + 2], main_island ? kNavigable : kOtherIsland, &img);
  }

  // obstacles: instances of this level that reach into the agent's height above the floor
  // (not the floor or the ceiling), projected from their triangles; goal objects last
  const float band_lo = floor_y + 0.1f;
  const float band_hi = floor_y + scene.navmesh_params().agent_height;
  auto draw_instance = [&](size_t i) {
    const Mesh& mesh = scene.mesh(i);
    const cv::Scalar colour = bgr(category_color(scene.instances()[i].mpcat40));
    for (size_t k = 0; k + 2 < mesh.indices.size(); k += 3) {
      fill_triangle(f, mesh.positions[mesh.indices[k]], mesh.positions[mesh.indices[k + 1]],
                    mesh.positions[mesh.indices[k + 2]], colour, &img);
    }
  };
  std::vector<size_t> goal_instances;
  for (size_t i = 0; i < scene.instances().size(); ++i) {
    const Instance& inst = scene.instances()[i];
    if (!on_level(scene, inst, options.level) || inst.bounds.isEmpty()) continue;
    if (inst.goal_category >= 0) {
      goal_instances.push_back(i);
      continue;
    }
    if (inst.mpcat40 == mpcat40::kFloor || inst.mpcat40 == mpcat40::kCeiling) continue;
    if (inst.bounds.max().y() <= band_lo || inst.bounds.min().y() >= band_hi) continue;
    draw_instance(i);
  }
  for (size_t i : goal_instances) draw_instance(i);

  // goal objects: outlined (convex hull of the footprint) and labelled
  for (size_t i : goal_instances) {
    const Mesh& mesh = scene.mesh(i);
    std::vector<cv::Point2f> pts;
    pts.reserve(mesh.positions.size());
    for (const Eigen::Vector3f& p : mesh.positions) pts.push_back(f.to_image(p));
    std::vector<cv::Point2f> hull;
    cv::convexHull(pts, hull);
    std::vector<cv::Point> outline;
    for (const cv::Point2f& p : hull) {
      outline.emplace_back(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
    }
    cv::polylines(img, outline, true, kInk, 1, cv::LINE_8);
    const cv::Rect box = cv::boundingRect(outline);
    const int y = box.y - 4 >= 10 ? box.y - 4 : box.y + box.height + 12;
    put_label(std::string(goal_category_name(scene.instances()[i].goal_category)), {box.x, y},
              &img);
  }

  // the path, start green, end red
  if (!options.path.empty()) {
    std::vector<cv::Point> line;
    for (const Eigen::Vector3f& p : options.path) line.push_back(f.to_pixel(p));
    cv::polylines(img, line, false, kPathColour, 2, cv::LINE_AA);
    cv::circle(img, line.front(), 4, kPathStart, cv::FILLED, cv::LINE_AA);
    cv::circle(img, line.back(), 4, kPathColour, cv::FILLED, cv::LINE_AA);
  }

  draw_scale_bar(f, &img);
  if (options.legend) {
    // the panel cleared first, so that labels near the map's right edge end at it
    const int x = kMarginPx + f.map_w + kMarginPx;
    img(cv::Rect(x - kMarginPx / 2, 0, width - x + kMarginPx / 2, height)).setTo(kBackground);
    draw_legend(legend, x, &img);
  }
  return img;
}

}  // namespace

Color3 category_color(int mpcat40_id) {
  const uint32_t rgb = mpcat40_id >= 0 && mpcat40_id < kNumMpcat40
                           ? kPalette[static_cast<size_t>(mpcat40_id)]
                           : kPalette[mpcat40::kVoid];
  return Color3(static_cast<uint8_t>(rgb >> 16), static_cast<uint8_t>(rgb >> 8),
                static_cast<uint8_t>(rgb));
}

std::vector<uint8_t> draw_topdown(const Scene& scene, const TopDownOptions& options, int* width,
                                  int* height) {
  const cv::Mat img = draw_topdown_mat(scene, options);
  ONAV_CHECK(img.isContinuous() && img.type() == CV_8UC3);
  *width = img.cols;
  *height = img.rows;
  return std::vector<uint8_t>(img.data, img.data + img.total() * 3);
}

void write_topdown_png(const Scene& scene, const TopDownOptions& options, const fs::path& png) {
  write_png(png, draw_topdown_mat(scene, options));
}

void write_view_pngs(const Scene& scene, const Frame& frame, const fs::path& stem) {
  const int w = frame.width, h = frame.height;
  const size_t n = static_cast<size_t>(w) * static_cast<size_t>(h);
  auto file = [&](const char* suffix) {
    fs::path p = stem;
    p += suffix;
    return p;
  };
  if (!frame.rgb.empty()) {
    ONAV_CHECK(frame.rgb.size() == 3 * n);
    cv::Mat rgb(h, w, CV_8UC3, const_cast<uint8_t*>(frame.rgb.data()));
    cv::Mat out;
    cv::cvtColor(rgb, out, cv::COLOR_RGB2BGR);
    write_png(file("_rgb.png"), out);
  }
  if (!frame.depth.empty()) {
    // greyscale over 0..5 m; 0 (no geometry) black, anything hit at least 1
    ONAV_CHECK(frame.depth.size() == n);
    cv::Mat out(h, w, CV_8UC1);
    for (size_t i = 0; i < n; ++i) {
      const float d = frame.depth[i];
      uint8_t v = 0;
      if (d > 0 && std::isfinite(d)) {
        v = static_cast<uint8_t>(
            std::clamp<long>(std::lround(std::min(d, 5.0f) / 5.0f * 255.0f), 1, 255));
      }
      out.data[i] = v;
    }
    write_png(file("_depth.png"), out);
  }
  if (!frame.ids.empty()) {
    // semantics by category; black where nothing was hit
    ONAV_CHECK(frame.ids.size() == n);
    cv::Mat out(h, w, CV_8UC3);
    for (size_t i = 0; i < n; ++i) {
      Color3 c(0, 0, 0);
      if (frame.ids[i] != kNoInstance) c = category_color(scene.mpcat40_of(frame.ids[i]));
      out.data[3 * i + 0] = c.z();
      out.data[3 * i + 1] = c.y();
      out.data[3 * i + 2] = c.x();
    }
    write_png(file("_sem.png"), out);
  }
}

}  // namespace onav::sim
