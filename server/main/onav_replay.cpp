// onav-replay: renders an episode's trace (RUN_DIR/traces/<key>.jsonl, written with --trace)
// as a video: the first-person view at each step's pose and camera pitch, beside the top-down
// map of the agent's level with the path so far and the agent as an arrow, and a text overlay
// (step, action, distance to goal, collided). One frame for the start and one per step.
//   onav-replay TRACE --scenes DIR --out FILE.mp4 [--width W --height H --fps N --codec C]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "common/check.h"
#include "common/log.h"
#include "server/service/results.h"
#include "common/categories.h"
#include "server/sim/pose.h"
#include "server/sim/renderer.h"
#include "server/sim/scene_loader.h"
#include "server/sim/topdown.h"

namespace fs = std::filesystem;

namespace onav {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
const cv::Scalar kPanel(230, 239, 242);   // the map's own background (BGR)
const cv::Scalar kArrow(0, 140, 255);     // orange
const cv::Scalar kViewPoint(60, 170, 60);  // green
const cv::Scalar kText(255, 255, 255);
const cv::Scalar kCollided(60, 60, 255);
constexpr float kArrowMetres = 0.6f;
constexpr int kMapPixels = 600;           // the longer side of a level's map before scaling

struct Args {
  fs::path trace, scenes, out;
  int width = 640, height = 480;  // the first-person view; the map panel is as large
  double fps = 10;
  std::string codec = "mp4v";
};

// The scene file of a trace: `scenes / scene_id`, or `scenes / basename(scene_id)`.
fs::path scene_file(const fs::path& scenes, const std::string& scene_id) {
  const fs::path full = scenes / scene_id;
  if (fs::exists(full)) return full;
  const fs::path base = scenes / fs::path(scene_id).filename();
  if (fs::exists(base)) return base;
  if (base == full) throw Error("scene " + scene_id + ": " + full.string() + " does not exist");
  throw Error("scene " + scene_id + ": neither " + full.string() + " nor " + base.string() + " exists");
}

// Where world points fall on one level's top-down map. draw_topdown keeps its layout to
// itself, so the map is calibrated once per level: a one-point path at a known position is
// drawn, and the pixel where its marker appears anchors the map's metres_per_pixel grid.
struct MapFrame {
  Eigen::Vector3f anchor_world = Eigen::Vector3f::Zero();
  cv::Point2f anchor_pixel;
  float mpp = 0;
  cv::Point pixel(const Eigen::Vector3f& p) const {
    return {static_cast<int>(std::lround(anchor_pixel.x + (p.x() - anchor_world.x()) / mpp)),
            static_cast<int>(std::lround(anchor_pixel.y + (p.z() - anchor_world.z()) / mpp))};
  }
};

cv::Mat topdown(const sim::Scene& scene, const sim::TopDownOptions& options) {
  int w = 0, h = 0;
  std::vector<uint8_t> bgr = sim::draw_topdown(scene, options, &w, &h);
  return cv::Mat(h, w, CV_8UC3, bgr.data()).clone();
}

std::optional<MapFrame> calibrate(const sim::Scene& scene, sim::TopDownOptions options,
                                  const Eigen::Vector3f& anchor) {
  options.path.clear();
  const cv::Mat plain = topdown(scene, options);
  options.path = {anchor};
  const cv::Mat marked = topdown(scene, options);
  cv::Mat diff, mask;
  cv::absdiff(plain, marked, diff);
  cv::cvtColor(diff, mask, cv::COLOR_BGR2GRAY);
  const cv::Moments m = cv::moments(mask > 0, true);
  if (m.m00 <= 0) return std::nullopt;
  MapFrame f;
  f.anchor_world = anchor;
  f.anchor_pixel = {static_cast<float>(m.m10 / m.m00), static_cast<float>(m.m01 / m.m00)};
  f.mpp = options.metres_per_pixel;
  return f;
}

// White text on a dark band, one line per entry, from the top-left corner.
void put_lines(const std::vector<std::pair<std::string, cv::Scalar>>& lines, double scale, cv::Mat* img) {
  const int thickness = std::max(1, static_cast<int>(std::lround(scale * 1.5)));
  const int row = static_cast<int>(std::lround(34 * scale));
  int width = 0;
  for (const auto& [text, colour] : lines) {
    int base = 0;
    width = std::max(width, cv::getTextSize(text, kFont, scale, thickness, &base).width);
  }
  const cv::Rect band(0, 0, std::min(img->cols, width + row), std::min(img->rows, row * static_cast<int>(lines.size()) + row / 2));
  cv::Mat roi = (*img)(band);
  cv::Mat dark(roi.size(), roi.type(), cv::Scalar(0, 0, 0));
  cv::addWeighted(roi, 0.45, dark, 0.55, 0, roi);
  for (size_t k = 0; k < lines.size(); ++k) {
    cv::putText(*img, lines[k].first, {row / 2, row * static_cast<int>(k + 1)}, kFont, scale, lines[k].second,
                thickness, cv::LINE_AA);
  }
}

std::string metres(float d) {
  if (!std::isfinite(d)) return "unreachable";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f m", d);
  return buf;
}

// The frames of one trace: frame 0 at the start pose, frame k after step k.
class FrameDrawer {
 public:
  FrameDrawer(const Args& args, const service::TraceFile& trace, const sim::Scene& scene)
      : args_(args), trace_(trace), scene_(scene), goal_(onav::goal_category_name(trace.episode.goal_category)) {
    // the poses of every frame: the start (pitch 0), then each step's
    positions_ = {trace.episode.start.position};
    yaws_ = {sim::yaw_of(trace.episode.start.rotation)};
    pitches_ = {0};
    for (const task::TraceStep& s : trace.steps) {
      positions_.push_back(s.position);
      yaws_.push_back(s.yaw);
      pitches_.push_back(s.pitch);
    }
    camera_.width = args.width;
    camera_.height = args.height;
    const Eigen::Vector3f extent = scene.bounds().sizes();
    map_options_.metres_per_pixel = std::clamp(std::max(extent.x(), extent.z()) / kMapPixels, 0.01f, 0.1f);
    text_scale_ = 0.55 * args.height / 480.0;
  }

  size_t count() const { return positions_.size(); }
  // the view, the map panel (as large) beside it, both even-sized for the encoders
  cv::Size size() const { return {(2 * args_.width + 1) / 2 * 2, (args_.height + 1) / 2 * 2}; }

  cv::Mat draw(size_t k, sim::Renderer* renderer) {
    cv::Mat frame(size(), CV_8UC3, cv::Scalar(0, 0, 0));
    view(k, renderer).copyTo(frame(cv::Rect(0, 0, args_.width, args_.height)));
    panel(k).copyTo(frame(cv::Rect(args_.width, 0, args_.width, args_.height)));
    return frame;
  }

 private:
  // the first-person view with the step's text
  cv::Mat view(size_t k, sim::Renderer* renderer) {
    sim::AgentPose pose;
    pose.position = positions_[k];
    pose.rotation = sim::yaw_rotation(yaws_[k]);
    renderer->render(scene_, sim::camera_pose(pose, pitches_[k]), camera_, sim::kRgb, &rendered_);
    cv::Mat view;
    cv::cvtColor(cv::Mat(rendered_.height, rendered_.width, CV_8UC3, rendered_.rgb.data()), view, cv::COLOR_RGB2BGR);
    const task::TraceStep* step = k > 0 ? &trace_.steps[k - 1] : nullptr;
    std::vector<std::pair<std::string, cv::Scalar>> lines = {
        {"step " + std::to_string(k) + " / " + std::to_string(trace_.steps.size()) + "  " +
             (step != nullptr ? std::string(onav::action_name(step->action)) : std::string("start")),
         kText},
        {"distance to goal " + (step != nullptr ? metres(step->distance_to_goal) : std::string("-")), kText}};
    if (step != nullptr && step->collided) lines.emplace_back("collided", kCollided);
    put_lines(lines, text_scale_, &view);
    return view;
  }

  // the map of the agent's level (the path so far on that level, the goal's view points, the
  // agent as an arrow), fitted into the panel
  cv::Mat panel(size_t k) {
    const int levels = static_cast<int>(scene_.levels().size());
    map_options_.level = std::clamp(scene_.level_at(positions_[k].y()), 0, std::max(0, levels - 1));
    auto it = frames_.find(map_options_.level);
    if (it == frames_.end()) {
      it = frames_.emplace(map_options_.level, calibrate(scene_, map_options_, positions_[k])).first;
      if (!it->second) {
        Log::standard().warning("level " + std::to_string(map_options_.level) +
                                ": cannot place the agent on the map; no arrow");
      }
    }
    map_options_.path.clear();
    for (size_t i = 0; i <= k; ++i) {
      if (scene_.level_at(positions_[i].y()) == map_options_.level) map_options_.path.push_back(positions_[i]);
    }
    cv::Mat map = topdown(scene_, map_options_);
    if (const std::optional<MapFrame>& f = it->second) {
      for (const Eigen::Vector3f& v : trace_.episode.view_points) {
        if (scene_.level_at(v.y()) == map_options_.level) cv::circle(map, f->pixel(v), 2, kViewPoint, cv::FILLED, cv::LINE_AA);
      }
      const Eigen::Vector3f forward(-std::sin(yaws_[k]), 0, -std::cos(yaws_[k]));
      cv::arrowedLine(map, f->pixel(positions_[k]), f->pixel(positions_[k] + kArrowMetres * forward), kArrow, 3,
                      cv::LINE_AA, 0, 0.4);
    }
    const int w = args_.width, h = args_.height;
    cv::Mat panel(h, w, CV_8UC3, kPanel);
    const double s = std::min(static_cast<double>(w) / map.cols, static_cast<double>(h) / map.rows);
    const cv::Size fitted(std::max(1, static_cast<int>(map.cols * s)), std::max(1, static_cast<int>(map.rows * s)));
    cv::Mat scaled;
    cv::resize(map, scaled, fitted, 0, 0, s < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
    scaled.copyTo(panel(cv::Rect((w - fitted.width) / 2, (h - fitted.height) / 2, fitted.width, fitted.height)));
    put_lines({{"episode " + trace_.episode.episode_id + "  goal " + goal_ + "  level " +
                    std::to_string(map_options_.level),
                kText}},
              text_scale_ * 0.8, &panel);
    return panel;
  }

  const Args& args_;
  const service::TraceFile& trace_;
  const sim::Scene& scene_;
  const std::string goal_;
  std::vector<Eigen::Vector3f> positions_;
  std::vector<float> yaws_, pitches_;
  sim::CameraSpec camera_;
  sim::Frame rendered_;
  sim::TopDownOptions map_options_;
  std::map<int, std::optional<MapFrame>> frames_;  // by level
  double text_scale_ = 1;
};

int run(const Args& args) {
  if (args.width < 64 || args.height < 64) throw Error("--width and --height must be at least 64");
  if (!(args.fps > 0)) throw Error("--fps must be positive");
  if (args.codec.size() != 4) {
    throw Error("--codec must be a four-character code (mp4v, avc1, MJPG), not \"" + args.codec + "\"");
  }
  const service::TraceFile trace = service::read_trace(args.trace);
  const std::shared_ptr<const sim::Scene> scene = sim::load_scene(scene_file(args.scenes, trace.episode.scene_id));
  const fs::path out_dir = args.out.has_parent_path() ? args.out.parent_path() : fs::path(".");
  if (!fs::is_directory(out_dir)) {
    throw Error(args.out.string() + ": the directory " + out_dir.string() + " does not exist");
  }
  sim::Renderer renderer;
  FrameDrawer drawer(args, trace, *scene);

  const int fourcc = cv::VideoWriter::fourcc(args.codec[0], args.codec[1], args.codec[2], args.codec[3]);
  cv::VideoWriter writer(args.out.string(), cv::CAP_FFMPEG, fourcc, args.fps, drawer.size());
  if (!writer.isOpened()) {
    throw Error(args.out.string() + ": cannot open a video writer: codec " + args.codec +
                " is unavailable in this OpenCV build (FFmpeg)");
  }
  // a video cut short by an error is removed, not left looking whole
  try {
    for (size_t k = 0; k < drawer.count(); ++k) writer.write(drawer.draw(k, &renderer));
  } catch (...) {
    writer.release();
    std::error_code ignored;
    fs::remove(args.out, ignored);
    throw;
  }
  writer.release();

  std::error_code ec;
  const uintmax_t bytes = fs::file_size(args.out, ec);
  if (ec || bytes == 0) throw Error(args.out.string() + ": the video is empty after writing");
  std::printf("%s: %zu frames, %dx%d, %.3g fps, %s, %ju bytes\n", args.out.c_str(), drawer.count(),
              drawer.size().width, drawer.size().height, args.fps, args.codec.c_str(), bytes);
  return 0;
}

}  // namespace
}  // namespace onav

int main(int argc, char** argv) {
  CLI::App app{"onav-replay: render an episode's trace as a video (first-person view and top-down map)"};
  onav::Args args;
  app.add_option("trace", args.trace, "a trace file (RUN_DIR/traces/<key>.jsonl)")->required();
  app.add_option("--scenes", args.scenes, "the directory scene ids are relative to")->required();
  app.add_option("--out", args.out, "the video to write (.mp4; .avi with --codec MJPG)")->required();
  app.add_option("--width", args.width, "first-person view width, pixels (the map panel is as wide)")->capture_default_str();
  app.add_option("--height", args.height, "view height, pixels")->capture_default_str();
  app.add_option("--fps", args.fps, "frames (steps) per second")->capture_default_str();
  app.add_option("--codec", args.codec, "FourCC: mp4v (MPEG-4 Part 2), avc1 (H.264), MJPG (in .avi)")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    return onav::run(args);
  } catch (const onav::Error& e) {
    std::fprintf(stderr, "onav-replay: %s\n", e.what());
    return 1;
  } catch (const cv::Exception& e) {
    std::fprintf(stderr, "onav-replay: OpenCV: %s\n", e.what());
    return 1;
  }
}
