// Training and evaluating the RedNet segmenter (agent/policy/rednet.h) that gives the agent its
// semantics in challenge mode (spec/METHOD.md, "Segmentation at evaluation"). No libtorch type.
//
// Views: view v of a split's part is the observation after a short random walk from one of its
// episodes' starts (the episode, the walk's length and actions drawn from splitmix64(seed, v)),
// rendered by task::Environment in gt mode: RGB-D exactly as an agent sees it, the labels from
// the ground-truth semantics (class 0 void, 1 + c the goal category c). The same seed and
// split give the same views on every machine, so a resumed run sees what it would have.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "agent/policy/segmenter.h"
#include "common/log.h"

namespace onav::trainer {

struct SegmenterViews {
  std::filesystem::path split;  // a directory written by onav-dataset split
  std::string part = "train";   // the part whose scenes and starts the views come from
  int views = 2000;             // distinct views
  int width = 640, height = 480;  // pixels (the challenge's 640x480)
  uint64_t seed = 0;
};

struct SegmenterTrainOptions {
  SegmenterViews views;
  policy::SegmenterOptions net;  // backbone_depth 18, 34 or 50; 22 classes
  int epochs = 4;                // passes over the views, each in its own order
  int batch = 4;                 // views per update
  double lr = 1e-3;              // Adam
  double void_weight = 0.25;     // the loss weight of void pixels (goal pixels are rare)
  std::filesystem::path out;     // the segmenter checkpoint (also what --resume continues)
  bool resume = false;
  int checkpoint_every = 100;    // images
  const std::atomic<bool>* stop = nullptr;  // set: checkpoint and return
};

struct SegmenterTrainSummary {
  int64_t images = 0;        // trained on, over all runs of this checkpoint
  double seconds = 0;        // this run's wall time
  double images_per_s = 0;   // this run's
  double last_loss = 0;      // the mean loss of the last progress interval
  bool stopped = false;
};

// Trains (or, with resume, continues: the same options, --epochs may be more) and writes `out`;
// a run resumed from a checkpoint ends with the weights of one run without the stop. Throws onav::Error naming the split,
// the checkpoint or the option that is wrong. `progress` gets a line every 20 images.
SegmenterTrainSummary train_segmenter(const SegmenterTrainOptions& options, const Log& log,
                                      const std::function<void(const std::string&)>& progress = {});

struct ClassScore {
  std::string name;             // "void" or the goal category's name
  int64_t pixels = 0;           // ground truth
  int64_t predicted = 0;        // predicted as it
  double iou = 0, recall = 0, precision = 0;  // NaN where undefined (no pixel of either)
};

struct SegmenterScores {
  int views = 0;
  int64_t pixels = 0;
  double pixel_accuracy = 0;    // all classes, void included
  double miou = 0;              // mean IoU over the goal categories with ground-truth pixels
  double goal_pixel_recall = 0; // goal pixels (any category) predicted as their category
  std::vector<ClassScore> classes;  // void, then the 21 goal categories
};

// Scores a segmenter checkpoint on `views` (a val part: other scenes than its training's).
SegmenterScores evaluate_segmenter(const std::filesystem::path& checkpoint, const SegmenterViews& views,
                                   const Log& log, const std::function<void(const std::string&)>& progress = {});

// As JSON (one object, every number), and as a markdown table like the paper's.
std::string to_json(const SegmenterScores& scores);
std::string to_markdown(const SegmenterScores& scores);

}  // namespace onav::trainer
