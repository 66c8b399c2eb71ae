#include "trainer/segmenter.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>

#include "agent/policy/checkpoint_net.h"
#include "agent/policy/rednet.h"
#include "common/categories.h"
#include "common/check.h"
#include "common/random.h"
#include "server/sim/renderer.h"
#include "server/sim/scene_loader.h"
#include "server/task/dataset.h"
#include "server/task/env.h"
#include "server/task/evaluation.h"

namespace onav::trainer {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kClasses = 1 + kNumGoalCategories;  // void + the goal categories
constexpr int kMaxWalk = 48;                      // steps of a view's random walk, at most

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// mpcat40 id -> segmenter class
std::vector<int64_t> class_of_mpcat40() {
  std::vector<int64_t> lut(64, 0);
  for (size_t id = 0; id < lut.size(); ++id) {
    const int c = goal_category_of_mpcat40(static_cast<int>(id));
    lut[id] = c < 0 ? 0 : 1 + c;
  }
  return lut;
}

// One view as the sensors gave it: rgb (1, H, W, 3) uint8, depth (1, H, W, 1) float, labels
// (H, W) int64 (the segmenter's classes), at the views' size.
struct View {
  torch::Tensor rgb, depth, labels;
};

// Renders view v of a split's part (see the header): an Environment in gt mode at the views'
// size, reset at an episode's start, a random walk, one observation.
class ViewRenderer {
 public:
  ViewRenderer(const SegmenterViews& views, const Log& log) : views_(views), lut_(class_of_mpcat40()) {
    if (views.views < 1) throw Error("views: " + std::to_string(views.views) + " (at least 1)");
    if (views.width < 32 || views.height < 32 || views.width > 4096 || views.height > 4096)
      throw Error("view size " + std::to_string(views.width) + "x" + std::to_string(views.height) + ": 32..4096 each");
    const fs::path file = views.split / "objectnav" / views.part / (views.part + ".json.gz");
    if (!fs::is_regular_file(file))
      throw Error(views.split.string() + ": no " + views.part + " episodes (" + file.string() +
                  " is missing; make a split with onav-dataset split)");
    dataset_ = task::read_dataset(file);
    if (dataset_.episodes.empty()) throw Error(file.string() + ": no episodes");
    task::TaskConfig config = task::config_for(Mode::kGt);
    config.sensors.width = views.width;
    config.sensors.height = views.height;
    task::check(config);
    renderer_ = std::make_unique<sim::Renderer>(sim::RendererOptions{}, log);
    env_ = std::make_unique<task::Environment>(config, renderer_.get());
  }

  View render(int v) {
    uint64_t state = mix64(views_.seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(v));
    const size_t n = dataset_.episodes.size();
    // an episode that cannot be played is skipped for the next one, deterministically
    for (size_t tries = 0;; ++tries) {
      if (tries >= std::min<size_t>(n, 64)) throw Error("view " + std::to_string(v) + ": no playable episode found");
      const task::Episode& e = dataset_.episodes[splitmix64(&state) % n];
      try {
        env_->reset(cache_.get(task::scene_path(views_.split / "scenes", e)), task::resolve(dataset_, e));
        break;
      } catch (const Error&) {
      }
    }
    const int steps = static_cast<int>(splitmix64(&state) % (kMaxWalk + 1));
    const int actions = env_->config().rules.num_actions;
    for (int s = 0; s < steps && !env_->done(); ++s) {
      const double u = uniform01(splitmix64(&state));
      // forward half the time, turns, and (with 6 actions) the camera up or down now and then
      Action a = u < 0.5 ? Action::kMoveForward : u < 0.72 ? Action::kTurnLeft : u < 0.94 ? Action::kTurnRight
                                                                             : u < 0.97 ? Action::kLookUp
                                                                                        : Action::kLookDown;
      if (actions == 4 && (a == Action::kLookUp || a == Action::kLookDown)) a = Action::kTurnLeft;
      env_->step(a);
    }
    const Observation& o = env_->observe();
    ONAV_CHECK(o.width == views_.width && o.height == views_.height &&
               o.semantic.size() == static_cast<size_t>(o.width) * static_cast<size_t>(o.height));
    const int64_t h = o.height, w = o.width;
    View view;
    view.rgb = torch::from_blob(const_cast<uint8_t*>(o.rgb.data()), {1, h, w, 3}, torch::kUInt8).clone();
    view.depth = torch::from_blob(const_cast<float*>(o.depth.data()), {1, h, w, 1}, torch::kFloat32).clone();
    torch::Tensor labels = torch::empty({h, w}, torch::kInt64);
    int64_t* l = labels.data_ptr<int64_t>();
    for (int64_t p = 0; p < h * w; ++p) {
      const int32_t id = o.semantic[static_cast<size_t>(p)];
      l[p] = id >= 0 && static_cast<size_t>(id) < lut_.size() ? lut_[static_cast<size_t>(id)] : 0;
    }
    view.labels = labels;
    return view;
  }

 private:
  SegmenterViews views_;
  std::vector<int64_t> lut_;
  task::Dataset dataset_;
  sim::SceneCache cache_;
  std::unique_ptr<sim::Renderer> renderer_;
  std::unique_ptr<task::Environment> env_;
};

// what a resumed run must share with the checkpoint: everything but the number of epochs (a
// resumed run may train on for more)
std::string resume_key(const std::string& training) {
  nlohmann::json j = nlohmann::json::parse(training, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return training;
  j.erase("epochs");
  return j.dump();
}

std::string training_json(const SegmenterTrainOptions& o) {
  return nlohmann::json{{"split", o.views.split.string()},  {"part", o.views.part},
                        {"views", o.views.views},           {"width", o.views.width},
                        {"height", o.views.height},         {"seed", o.views.seed},
                        {"epochs", o.epochs},               {"batch", o.batch},
                        {"lr", o.lr},                       {"void_weight", o.void_weight},
                        {"optimizer", "adam"},              {"loss", "cross-entropy, void weighted"}}
      .dump();
}

// view order of an epoch: a permutation of 0..views-1 from (seed, epoch)
std::vector<int> epoch_order(int views, uint64_t seed, int epoch) {
  std::vector<int> order(static_cast<size_t>(views));
  std::iota(order.begin(), order.end(), 0);
  uint64_t state = mix64(seed ^ (0xA5A5A5A5ull + static_cast<uint64_t>(epoch) * 0x100000001B3ull));
  for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[splitmix64(&state) % i]);
  return order;
}

}  // namespace

SegmenterTrainSummary train_segmenter(const SegmenterTrainOptions& o, const Log& log,
                                      const std::function<void(const std::string&)>& progress) {
  policy::validate(o.net);
  if (o.net.num_classes != kClasses)
    throw Error("segmenter classes: " + std::to_string(o.net.num_classes) + " (the agent needs " +
                std::to_string(kClasses) + ": void + the goal categories)");
  if (o.epochs < 1 || o.batch < 1) throw Error("--epochs and --batch: at least 1");
  if (!(o.lr > 0) || !(o.void_weight > 0)) throw Error("--lr and --void-weight: positive");
  if (o.out.empty()) throw Error("--out: no checkpoint named");
  torch::manual_seed(o.views.seed);
  policy::RedNet net(o.net);
  torch::optim::Adam optimizer(net->parameters(), torch::optim::AdamOptions(o.lr));
  int64_t done = 0;
  if (o.resume) {
    if (!fs::exists(o.out)) throw Error("--resume: " + o.out.string() + " does not exist");
    const policy::SegmenterInfo info = policy::load_segmenter_checkpoint(o.out.string(), net, &optimizer);
    if (resume_key(info.training) != resume_key(training_json(o)))
      throw Error("--resume: " + o.out.string() + " was trained with other options (" + info.training +
                  "); resume with the same ones (only --epochs may grow)");
    done = info.frames;
    log.info("resuming " + o.out.string() + " after " + std::to_string(done) + " images");
  }
  ViewRenderer views(o.views, log);
  const int64_t total = static_cast<int64_t>(o.epochs) * o.views.views;
  std::vector<float> weights(kClasses, 1.0f);
  weights[0] = static_cast<float>(o.void_weight);
  const torch::Tensor class_weights = torch::tensor(weights);
  net->train();

  SegmenterTrainSummary summary;
  const Clock::time_point t0 = Clock::now();
  const int64_t start = done;
  double loss_sum = 0;
  int loss_n = 0;
  int64_t next_progress = done + 20, next_checkpoint = done + o.checkpoint_every;
  const auto save = [&] {
    policy::save_segmenter(o.out.string(), net, training_json(o), done, &optimizer);
  };
  std::vector<int> order;  // the view order of epoch `order_epoch`
  int order_epoch = -1;
  while (done < total) {
    if (o.stop != nullptr && o.stop->load()) {
      summary.stopped = true;
      break;
    }
    // the next batch: positions done .. done + batch of the concatenated epochs
    std::vector<torch::Tensor> rgb, depth, labels;
    for (int b = 0; b < o.batch && done + b < total; ++b) {
      const int64_t position = done + b;
      const int epoch = static_cast<int>(position / o.views.views);
      if (epoch != order_epoch) {
        order = epoch_order(o.views.views, o.views.seed, epoch);
        order_epoch = epoch;
      }
      View v = views.render(order[static_cast<size_t>(position % o.views.views)]);
      rgb.push_back(v.rgb);
      depth.push_back(v.depth);
      labels.push_back(v.labels);
    }
    const policy::RedNetInput in = policy::segmenter_input(o.net, torch::cat(rgb), torch::cat(depth));
    const torch::Tensor logits = net->forward(in.rgb, in.depth);
    const torch::Tensor loss = torch::nn::functional::cross_entropy(
        logits, policy::segmenter_labels(o.net, torch::stack(labels)),
        torch::nn::functional::CrossEntropyFuncOptions().weight(class_weights).ignore_index(-100));
    optimizer.zero_grad();
    loss.backward();
    optimizer.step();
    done += static_cast<int64_t>(rgb.size());
    loss_sum += loss.item<double>();
    ++loss_n;
    if (done >= next_progress || done >= total) {
      const double s = seconds_since(t0);
      const double rate = static_cast<double>(done - start) / std::max(1e-9, s);
      summary.last_loss = loss_sum / std::max(1, loss_n);
      char line[256];
      std::snprintf(line, sizeof line, "segmenter: %lld/%lld images (epoch %lld), loss %.4f, %.2f images/s, ETA %.0f s",
                    static_cast<long long>(done), static_cast<long long>(total),
                    static_cast<long long>(std::min<int64_t>(o.epochs, 1 + (done - 1) / o.views.views)), summary.last_loss,
                    rate, static_cast<double>(total - done) / std::max(1e-9, rate));
      if (progress) progress(line);
      loss_sum = 0;
      loss_n = 0;
      next_progress = done + 20;
    }
    if (done >= next_checkpoint) {
      save();
      next_checkpoint = done + o.checkpoint_every;
    }
  }
  save();
  summary.images = done;
  summary.seconds = seconds_since(t0);
  summary.images_per_s = static_cast<double>(done - start) / std::max(1e-9, summary.seconds);
  return summary;
}

SegmenterScores evaluate_segmenter(const fs::path& checkpoint, const SegmenterViews& v, const Log& log,
                                   const std::function<void(const std::string&)>& progress) {
  policy::SegmenterInfo info;
  policy::RedNet net = policy::load_segmenter(checkpoint.string(), &info);
  if (info.segmenter.num_classes != kClasses)
    throw Error(checkpoint.string() + ": predicts " + std::to_string(info.segmenter.num_classes) + " classes, not " +
                std::to_string(kClasses));
  net->eval();
  ViewRenderer views(v, log);
  // confusion[truth][predicted]
  std::vector<int64_t> confusion(static_cast<size_t>(kClasses * kClasses), 0);
  for (int i = 0; i < v.views; ++i) {
    const View view = views.render(i);
    torch::NoGradGuard no_grad;
    // as the agent sees it: at the view's size, through segment_frames
    const torch::Tensor predicted =
        policy::segment_frames(*net, view.rgb, view.depth, view.labels.size(0), view.labels.size(1)).squeeze(0);
    const int64_t* p = predicted.data_ptr<int64_t>();
    const int64_t* t = view.labels.data_ptr<int64_t>();
    for (int64_t k = 0; k < view.labels.numel(); ++k) ++confusion[static_cast<size_t>(t[k] * kClasses + p[k])];
    if (progress && ((i + 1) % 20 == 0 || i + 1 == v.views))
      progress("segmenter evaluation: " + std::to_string(i + 1) + "/" + std::to_string(v.views) + " views");
  }
  SegmenterScores s;
  s.views = v.views;
  int64_t correct = 0, goal_pixels = 0, goal_correct = 0;
  double iou_sum = 0;
  int iou_n = 0;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int c = 0; c < kClasses; ++c) {
    ClassScore cs;
    cs.name = c == 0 ? "void" : std::string(goal_category_name(c - 1));
    int64_t tp = confusion[static_cast<size_t>(c * kClasses + c)];
    for (int k = 0; k < kClasses; ++k) {
      cs.pixels += confusion[static_cast<size_t>(c * kClasses + k)];
      cs.predicted += confusion[static_cast<size_t>(k * kClasses + c)];
    }
    const int64_t uni = cs.pixels + cs.predicted - tp;
    cs.iou = uni > 0 ? static_cast<double>(tp) / static_cast<double>(uni) : nan;
    cs.recall = cs.pixels > 0 ? static_cast<double>(tp) / static_cast<double>(cs.pixels) : nan;
    cs.precision = cs.predicted > 0 ? static_cast<double>(tp) / static_cast<double>(cs.predicted) : nan;
    s.pixels += cs.pixels;
    correct += tp;
    if (c > 0) {
      goal_pixels += cs.pixels;
      goal_correct += tp;
      if (cs.pixels > 0) {
        iou_sum += cs.iou;
        ++iou_n;
      }
    }
    s.classes.push_back(cs);
  }
  s.pixel_accuracy = s.pixels > 0 ? static_cast<double>(correct) / static_cast<double>(s.pixels) : nan;
  s.miou = iou_n > 0 ? iou_sum / iou_n : nan;
  s.goal_pixel_recall = goal_pixels > 0 ? static_cast<double>(goal_correct) / static_cast<double>(goal_pixels) : nan;
  return s;
}

namespace {
nlohmann::json number(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }
std::string cell(double x) {
  if (!std::isfinite(x)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", 100 * x);
  return b;
}
}  // namespace

std::string to_json(const SegmenterScores& s) {
  nlohmann::json classes = nlohmann::json::array();
  for (const ClassScore& c : s.classes) {
    classes.push_back({{"name", c.name}, {"pixels", c.pixels}, {"predicted", c.predicted}, {"iou", number(c.iou)},
                       {"recall", number(c.recall)}, {"precision", number(c.precision)}});
  }
  return nlohmann::json{{"views", s.views},
                        {"pixels", s.pixels},
                        {"pixel_accuracy", number(s.pixel_accuracy)},
                        {"miou", number(s.miou)},
                        {"goal_pixel_recall", number(s.goal_pixel_recall)},
                        {"classes", classes}}
      .dump(2);
}

std::string to_markdown(const SegmenterScores& s) {
  std::ostringstream md;
  md << "| class | pixels (%) | IoU | recall | precision |\n|---|---:|---:|---:|---:|\n";
  for (const ClassScore& c : s.classes) {
    md << "| " << c.name << " | "
       << cell(s.pixels > 0 ? static_cast<double>(c.pixels) / static_cast<double>(s.pixels) : 0) << " | "
       << cell(c.iou) << " | " << cell(c.recall) << " | " << cell(c.precision) << " |\n";
  }
  md << "\n" << s.views << " views: pixel accuracy " << cell(s.pixel_accuracy) << " %, mIoU " << cell(s.miou)
     << " % (the goal categories with ground-truth pixels), goal-pixel recall " << cell(s.goal_pixel_recall)
     << " %\n";
  return md.str();
}

}  // namespace onav::trainer
