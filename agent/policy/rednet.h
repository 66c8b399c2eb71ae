// A RedNet-style RGB-D segmenter (Jiang et al. 2018) in libtorch: an RGB and a depth ResNet
// encoder (BatchNorm), the depth features added into the RGB ones after the stem and after
// each stage; a decoder of transposed-convolution blocks that adds the fused encoder features
// of the same scale (through a 1x1 "agent" convolution) at each step; per-pixel logits at the
// input resolution. Included only by agent/policy .cpp files and tests.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <vector>

#include "agent/policy/checkpoint.h"
#include "agent/policy/segmenter.h"

namespace onav::policy {

// One ResNet encoder: stem (7x7/2 conv + BN + ReLU), max-pool 3x3/2, four stages.
class RedNetEncoderImpl : public torch::nn::Module {
 public:
  // `base`: the stem's channels; stage i has base << i planes
  RedNetEncoderImpl(int64_t in_channels, int depth, int64_t base = 64);
  // channels after the stem and after each stage
  std::vector<int64_t> channels() const { return channels_; }

  torch::nn::Sequential stem{nullptr};
  std::vector<torch::nn::Sequential> stages;

 private:
  std::vector<int64_t> channels_;
};
TORCH_MODULE(RedNetEncoder);

// The folded inference weights of a RedNet (rednet.cpp).
struct RedNetInference;

// forward() is the module tree as written (BatchNorm with batch statistics in training mode,
// running statistics in eval mode; autograd through every parameter). predict() and
// predict_logits() in eval mode run an inference path instead: each BatchNorm folded into the
// convolution before it (w * gamma / sqrt(var + eps), beta - mean * gamma / sqrt(var + eps)),
// conv + bias + ReLU on oneDNN's blocked tensors with weights reordered once (the transposed
// convolutions on dense ones). Its logits equal forward()'s in eval mode within float
// rounding. On a non-float or non-CPU net or input, or without oneDNN, it is forward().
//
// The folded weights are a cache built on the first eval-mode predict and rebuilt whenever
// it is stale: every predict compares each parameter's and buffer's tensor, storage pointer
// and version counter with the ones the cache was built from, so a checkpoint load, an
// optimiser step, a training-mode forward (running statistics), `to()` or any in-place
// libtorch op on a weight rebuilds it (rebuilding costs about one predict). Writes through
// a raw data_ptr() bypass the version counter: call invalidate_inference() after them.
// Entering training mode drops the cache. predict() on one net is not safe to call from
// two threads at once.
class RedNetImpl : public torch::nn::Module {
 public:
  explicit RedNetImpl(SegmenterOptions options);
  ~RedNetImpl() override;

  // rgb: (N, 3, H, W) float in [0, 1]; depth: (N, 1, H, W) float in [0, 1]; H and W multiples
  // of 32. Returns logits (N, num_classes, H, W).
  torch::Tensor forward(const torch::Tensor& rgb, const torch::Tensor& depth);

  // forward()'s logits without gradients; in eval mode through the folded inference path.
  torch::Tensor predict_logits(const torch::Tensor& rgb, const torch::Tensor& depth);

  // Per-pixel mpcat40-free class ids (N, H, W) int64: 0 void, 1 + goal category. No gradients.
  torch::Tensor predict(const torch::Tensor& rgb, const torch::Tensor& depth);

  // Drops the folded weights; the next eval-mode predict rebuilds them.
  void invalidate_inference();

  // as Module::train; entering training mode also drops the folded weights
  void train(bool on = true) override;

  const SegmenterOptions& options() const { return options_; }

 private:
  SegmenterOptions options_;
  RedNetEncoder rgb_{nullptr}, depth_{nullptr};
  std::vector<torch::nn::Sequential> up_;      // decoder blocks, deepest first
  std::vector<torch::nn::Conv2d> agents_;      // 1x1 skip projections
  torch::nn::Sequential final_up_{nullptr};    // back to full resolution
  torch::nn::Conv2d classifier_{nullptr};      // 1x1 to the class logits
  std::unique_ptr<RedNetInference> inference_;  // null until the first eval-mode predict
};
TORCH_MODULE(RedNet);

// RedNet's input: rgb (N, 3, H', W') float in [0, 1], depth (N, 1, H', W') as the sensor
// normalised it, both padded to multiples of 32 (H' >= H, W' >= W) by replicating the last row
// and column; crop a prediction back with .slice(-2, 0, H).slice(-1, 0, W).
struct RedNetInput {
  torch::Tensor rgb, depth;
};

// The segmenter's input for N frames of any size, the one path the agent, the trainer's
// predicted semantics and the segmenter's own training share: rgb (N, H, W, 3) uint8 and depth
// (N, H, W, 1) float as the sensor gives them, resized to the network's input_height x
// input_width (area-averaged when both sides shrink, bilinear otherwise, untouched when the
// size is the input's), then padded (RedNetInput). Copies.
RedNetInput segmenter_input(const SegmenterOptions& options, const torch::Tensor& rgb, const torch::Tensor& depth);

// Per-pixel class labels (N, H, W) int64 of such frames as training targets for the network's
// output on segmenter_input: resized to its input by nearest (resize_nearest) and padded as the
// input is, the padding -100 (what the loss ignores).
torch::Tensor segmenter_labels(const SegmenterOptions& options, const torch::Tensor& labels);

// Per-pixel classes (N, out_height, out_width) int64 of N frames (as segmenter_input takes them):
// segmenter_input, predict, the padding cropped, the prediction resized to the output size by
// nearest neighbour. No gradients.
torch::Tensor segment_frames(RedNetImpl& net, const torch::Tensor& rgb, const torch::Tensor& depth,
                             int64_t out_height, int64_t out_width);

// The agent's segmenter (void + the 21 goal categories; load_goal_segmenter in
// checkpoint_net.h) with the table from its classes to mpcat40 ids (int32: void, then each goal
// category's id).
struct GoalSegmenter {
  RedNet net{nullptr};
  SegmenterInfo info;
  torch::Tensor class_to_mpcat40;
};

// The policy's semantic input from N frames (as segment_frames takes them): mpcat40 ids
// (N, height, width) uint8 and SGE (N) float, the pixel fraction of each frame's goal category
// (goal: (N) int64 goal category ids). The one path of PolicyAgent in challenge mode and of the
// trainer's predicted semantics.
struct GoalSegmentation {
  torch::Tensor mpcat40, sge;
};
GoalSegmentation segment_goal(GoalSegmenter& segmenter, const torch::Tensor& rgb, const torch::Tensor& depth,
                              const torch::Tensor& goal, int64_t height, int64_t width);

// (N, H, W) of any dtype to (N, height, width) by nearest neighbour: each destination pixel takes
// the source pixel under its centre (for a 4x reduction, pixel 4i + 2 of each block).
torch::Tensor resize_nearest(const torch::Tensor& x, int64_t height, int64_t width);

}  // namespace onav::policy
