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
#include "server/sim/categories.h"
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

int run(const Args& args) {
  if (args.width < 64 || args.height < 64) throw Error("--width and --height must be at least 64");
  if (!(args.fps > 0)) throw Error("--fps must be positive");
  if (args.codec.size() != 4) throw Error("--codec must be a four-character code (mp4v, avc1, MJPG), not \"" + args.codec + "\"");

  const service::TraceFile trace = service::read_trace(args.trace);
  const task::EpisodeSpec& episode = trace.episode;
  const std::shared_ptr<const sim::Scene> scene = sim::load_scene(scene_file(args.scenes, episode.scene_id));
  sim::Renderer renderer;

  // the poses of every frame: the start (pitch 0), then each step's
  std::vector<Eigen::Vector3f> positions = {episode.start.position};
  std::vector<float> yaws = {sim::yaw_of(episode.start.rotation)}, pitches = {0};
  for (const task::TraceStep& s : trace.steps) {
    positions.push_back(s.position);
    yaws.push_back(s.yaw);
    pitches.push_back(s.pitch);
  }

  // the frame: the view, the map panel beside it, both even-sized for the encoders
  const int panel_w = args.width;
  const cv::Size frame_size((args.width + panel_w + 1) / 2 * 2, (args.height + 1) / 2 * 2);
  const int fourcc = cv::VideoWriter::fourcc(args.codec[0], args.codec[1], args.codec[2], args.codec[3]);
  cv::VideoWriter writer(args.out.string(), cv::CAP_FFMPEG, fourcc, args.fps, frame_size);
  if (!writer.isOpened()) {
    throw Error(args.out.string() + ": cannot open a video writer: codec " + args.codec +
                " is unavailable in this OpenCV build (FFmpeg) or the file cannot be written");
  }

  sim::CameraSpec camera;
  camera.width = args.width;
  camera.height = args.height;
  sim::Frame rendered;
  const Eigen::Vector3f extent = scene->bounds().sizes();
  sim::TopDownOptions map_options;
  map_options.metres_per_pixel = std::clamp(std::max(extent.x(), extent.z()) / kMapPixels, 0.01f, 0.1f);
  std::map<int, std::optional<MapFrame>> frames_by_level;
  const std::string goal(sim::goal_category_name(episode.goal_category));
  const double text_scale = 0.55 * args.height / 480.0;

  for (size_t k = 0; k < positions.size(); ++k) {
    // the first-person view
    sim::AgentPose pose;
    pose.position = positions[k];
    pose.rotation = sim::yaw_rotation(yaws[k]);
    renderer.render(*scene, sim::camera_pose(pose, pitches[k]), camera, sim::kRgb, &rendered);
    cv::Mat view;
    cv::cvtColor(cv::Mat(rendered.height, rendered.width, CV_8UC3, rendered.rgb.data()), view, cv::COLOR_RGB2BGR);
    const task::TraceStep* step = k > 0 ? &trace.steps[k - 1] : nullptr;
    std::vector<std::pair<std::string, cv::Scalar>> lines = {
        {"step " + std::to_string(k) + " / " + std::to_string(trace.steps.size()) + "  " +
             (step != nullptr ? std::string(task::action_name(step->action)) : std::string("start")),
         kText},
        {"distance to goal " + (step != nullptr ? metres(step->distance_to_goal) : std::string("-")), kText}};
    if (step != nullptr && step->collided) lines.emplace_back("collided", kCollided);
    put_lines(lines, text_scale, &view);

    // the map of the agent's level: the path so far, the goal's view points, the agent
    map_options.level = std::clamp(scene->level_at(positions[k].y()), 0,
                                   std::max(0, static_cast<int>(scene->levels().size()) - 1));
    auto it = frames_by_level.find(map_options.level);
    if (it == frames_by_level.end()) {
      it = frames_by_level.emplace(map_options.level, calibrate(*scene, map_options, positions[k])).first;
      if (!it->second) Log::standard().warning("level " + std::to_string(map_options.level) + ": cannot place the agent on the map; no arrow");
    }
    map_options.path.assign(positions.begin(), positions.begin() + static_cast<long>(k) + 1);
    cv::Mat map = topdown(*scene, map_options);
    if (const std::optional<MapFrame>& f = it->second) {
      for (const Eigen::Vector3f& v : episode.view_points) {
        if (scene->level_at(v.y()) == map_options.level) cv::circle(map, f->pixel(v), 2, kViewPoint, cv::FILLED, cv::LINE_AA);
      }
      const Eigen::Vector3f forward(-std::sin(yaws[k]), 0, -std::cos(yaws[k]));
      cv::arrowedLine(map, f->pixel(positions[k]), f->pixel(positions[k] + kArrowMetres * forward), kArrow, 3,
                      cv::LINE_AA, 0, 0.4);
    }
    cv::Mat panel(args.height, panel_w, CV_8UC3, kPanel);
    const double s = std::min(static_cast<double>(panel_w) / map.cols, static_cast<double>(args.height) / map.rows);
    const cv::Size fitted(std::max(1, static_cast<int>(map.cols * s)), std::max(1, static_cast<int>(map.rows * s)));
    cv::Mat scaled;
    cv::resize(map, scaled, fitted, 0, 0, s < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
    scaled.copyTo(panel(cv::Rect((panel_w - fitted.width) / 2, (args.height - fitted.height) / 2, fitted.width, fitted.height)));
    put_lines({{"episode " + episode.episode_id + "  goal " + goal + "  level " + std::to_string(map_options.level), kText}},
              text_scale * 0.8, &panel);

    cv::Mat frame(frame_size, CV_8UC3, cv::Scalar(0, 0, 0));
    view.copyTo(frame(cv::Rect(0, 0, args.width, args.height)));
    panel.copyTo(frame(cv::Rect(args.width, 0, panel_w, args.height)));
    writer.write(frame);
  }
  writer.release();

  std::error_code ec;
  const uintmax_t bytes = fs::file_size(args.out, ec);
  if (ec || bytes == 0) throw Error(args.out.string() + ": the video is empty after writing");
  std::printf("%s: %zu frames, %dx%d, %.3g fps, %s, %ju bytes\n", args.out.c_str(), positions.size(),
              frame_size.width, frame_size.height, args.fps, args.codec.c_str(), bytes);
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
