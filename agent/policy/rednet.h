// A RedNet-style RGB-D segmenter (Jiang et al. 2018) in libtorch: an RGB and a depth ResNet
// encoder (BatchNorm), the depth features added into the RGB ones after the stem and after
// each stage; a decoder of transposed-convolution blocks that adds the fused encoder features
// of the same scale (through a 1x1 "agent" convolution) at each step; per-pixel logits at the
// input resolution. Included only by agent/policy .cpp files and tests.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "agent/policy/segmenter.h"

namespace onav::policy {

// One ResNet encoder: stem (7x7/2 conv + BN + ReLU), max-pool 3x3/2, four stages.
class RedNetEncoderImpl : public torch::nn::Module {
 public:
  RedNetEncoderImpl(int64_t in_channels, int depth);
  // channels after the stem and after each stage
  std::vector<int64_t> channels() const { return channels_; }

  torch::nn::Sequential stem{nullptr};
  std::vector<torch::nn::Sequential> stages;

 private:
  std::vector<int64_t> channels_;
};
TORCH_MODULE(RedNetEncoder);

class RedNetImpl : public torch::nn::Module {
 public:
  explicit RedNetImpl(SegmenterOptions options);

  // rgb: (N, 3, H, W) float in [0, 1]; depth: (N, 1, H, W) float in [0, 1]; H and W multiples
  // of 32. Returns logits (N, num_classes, H, W).
  torch::Tensor forward(const torch::Tensor& rgb, const torch::Tensor& depth);

  // Per-pixel mpcat40-free class ids (N, H, W) int64: 0 void, 1 + goal category. No gradients.
  torch::Tensor predict(const torch::Tensor& rgb, const torch::Tensor& depth);

  const SegmenterOptions& options() const { return options_; }

 private:
  SegmenterOptions options_;
  RedNetEncoder rgb_{nullptr}, depth_{nullptr};
  std::vector<torch::nn::Sequential> up_;      // decoder blocks, deepest first
  std::vector<torch::nn::Conv2d> agents_;      // 1x1 skip projections
  torch::nn::Sequential final_up_{nullptr};    // back to full resolution
  torch::nn::Conv2d classifier_{nullptr};      // 1x1 to the class logits
};
TORCH_MODULE(RedNet);

}  // namespace onav::policy
