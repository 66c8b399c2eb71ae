#include "agent/policy/policy_net.h"

#include <ATen/Parallel.h>
#include <torch/csrc/autograd/custom_function.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <utility>

#include "common/categories.h"
#include "common/check.h"

namespace onav::policy {

namespace nn = torch::nn;

namespace {

nn::Conv2d conv(int64_t in, int64_t out, int64_t kernel, int64_t stride, int64_t padding) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, kernel).stride(stride).padding(padding).bias(false));
}

// (x - mean) / sqrt(max(var, 1e-2)) per channel of x (N, C, H, W)
torch::Tensor normalise(const torch::Tensor& x, const torch::Tensor& mean, const torch::Tensor& var) {
  const torch::Tensor m = mean.view({1, -1, 1, 1});
  const torch::Tensor s = torch::sqrt(torch::clamp_min(var, 1e-2)).view({1, -1, 1, 1});
  return (x - m) / s;
}

// (N, 3, H, W) float rgb / 255 and (N, 1, H, W) float depth, both NCHW-contiguous: a permuted
// (channels-last) view would carry its strides into the backbone, where every convolution
// would copy its input back
std::pair<torch::Tensor, torch::Tensor> rgb_and_depth(const PolicyInput& input, double depth_scale) {
  torch::Tensor rgb = (input.rgb.to(torch::kFloat32).permute({0, 3, 1, 2}) / 255.0).contiguous();
  torch::Tensor depth = input.depth.to(torch::kFloat32);
  depth = (depth.dim() == 4 ? depth.permute({0, 3, 1, 2}) : depth.unsqueeze(1)) * depth_scale;
  return {rgb, depth.contiguous()};
}

// per-channel mean and biased variance of x (N, C, H, W) over N, H and W, float64
std::pair<torch::Tensor, torch::Tensor> channel_moments(const torch::Tensor& x) {
  const torch::Tensor mean = x.mean({0, 2, 3}, /*keepdim=*/false, torch::kFloat64);
  const torch::Tensor var = (x.to(torch::kFloat64) - mean.view({1, -1, 1, 1})).square().mean({0, 2, 3});
  return {mean, var};
}

// ---- the visual input at the pre-pool's resolution ----------------------------------------
//
// The CNN's first step averages 2x3 windows (stride 2x3, one column of zero padding on each
// side, counted: every window divides by 6) of the 8-channel frame [d, r, g, b normalised by
// the running statistics | semantic embedding]. Every channel is a function of its own pixel,
// so the pooled input is computed here window by window from the frame as it comes (uint8
// rgb, float depth, uint8 classes), in the same float operations and order as normalising,
// embedding, concatenating and pooling the full-resolution tensors did (the (N, 8, H, W)
// float tensors, 630 MB at batch 256, and their gradient are never made). Only the embedding
// is trained: its gradient is the pooled gradient / 6 summed per class over each window's
// pixels.

constexpr int64_t kPoolH = 2, kPoolW = 3, kPadW = 1, kPoolArea = kPoolH * kPoolW;
constexpr int64_t kSemanticClasses = 42, kSemanticDim = 4, kVisualChannels = 4 + kSemanticDim;

int64_t pooled_height(int64_t h) { return (h - kPoolH) / kPoolH + 1; }
int64_t pooled_width(int64_t w) { return (w + 2 * kPadW - kPoolW) / kPoolW + 1; }

// the frame's pieces, contiguous: rgb (N, H, W, 3) uint8 or float 0..255, depth (N, H, W) float
// (not yet times depth_scale), classes (N, H, W) uint8 (the embedding's rows)
struct Frame {
  torch::Tensor rgb, depth, classes;
  int64_t n = 0, h = 0, w = 0;
};

Frame frame_of(const PolicyInput& input) {
  Frame f;
  f.n = input.rgb.size(0), f.h = input.rgb.size(1), f.w = input.rgb.size(2);
  ONAV_CHECK(input.rgb.dim() == 4 && input.rgb.size(3) == 3);
  f.rgb = input.rgb.scalar_type() == torch::kUInt8 ? input.rgb.contiguous() : input.rgb.to(torch::kFloat32).contiguous();
  f.depth = input.depth.to(torch::kFloat32).reshape({f.n, f.h, f.w}).contiguous();
  if (!input.semantic.defined()) {
    f.classes = torch::zeros({f.n, f.h, f.w}, torch::kUInt8);
  } else if (input.semantic.scalar_type() == torch::kUInt8) {
    f.classes = input.semantic.reshape({f.n, f.h, f.w}).contiguous();
  } else {
    const torch::Tensor c = input.semantic.to(torch::kInt64) + 1;
    ONAV_CHECK(c.numel() == 0 || (c.min().item<int64_t>() >= 0 && c.max().item<int64_t>() < kSemanticClasses));
    f.classes = c.to(torch::kUInt8).reshape({f.n, f.h, f.w}).contiguous();
  }
  return f;
}

// the goal-mask channel (PolicyOptions::goal_mask): each pre-pool window's fraction of pixels of
// the row's goal category, pooled as the other channels are (one column of zero padding each
// side, every window divided by 6); goal (N) int64 goal categories 0..20
torch::Tensor goal_mask_pooled(const Frame& f, const torch::Tensor& goal) {
  static const torch::Tensor kMpcat40 = [] {
    torch::Tensor t = torch::empty({kNumGoalCategories}, torch::kUInt8);
    for (int i = 0; i < kNumGoalCategories; ++i) t[i] = goal_category_mpcat40(i);
    return t;
  }();
  const torch::Tensor g = goal.to(torch::kInt64).reshape({f.n});
  ONAV_CHECK_MSG(f.n == 0 || (g.min().item<int64_t>() >= 0 && g.max().item<int64_t>() < kNumGoalCategories),
                 "goal category out of range (0..20)");
  const torch::Tensor mask = f.classes.eq(kMpcat40.index_select(0, g).view({f.n, 1, 1})).to(torch::kFloat32);
  return torch::avg_pool2d(mask.unsqueeze(1), {kPoolH, kPoolW}, {kPoolH, kPoolW}, {0, kPadW}, /*ceil_mode=*/false,
                           /*count_include_pad=*/true);
}

// the normalised value of one rgb sample: (x / 255 - mean) / std, as the tensors computed it
struct RgbNormaliser {
  std::array<std::array<float, 256>, 3> table;  // for uint8 frames
  float mean[3], stdv[3];
  RgbNormaliser(const float* m, const float* s) {
    for (int c = 0; c < 3; ++c) {
      mean[c] = m[c], stdv[c] = s[c];
      for (int v = 0; v < 256; ++v) table[c][v] = (static_cast<float>(v) / 255.0f - m[c]) / s[c];
    }
  }
  float operator()(int c, uint8_t x) const { return table[c][x]; }
  float operator()(int c, float x) const { return (x / 255.0f - mean[c]) / stdv[c]; }
};

// out (N, 8, Ho, Wo) from the frame; norm: [mean d, r, g, b, std d, r, g, b]; emb (42, 4)
template <typename RgbT>
void prepool_forward(const Frame& f, const float* norm, const float* emb, float depth_scale, float* out) {
  const int64_t h = f.h, w = f.w, ho = pooled_height(h), wo = pooled_width(w);
  const RgbT* rgb = f.rgb.data_ptr<RgbT>();
  const float* depth = f.depth.data_ptr<float>();
  const uint8_t* classes = f.classes.data_ptr<uint8_t>();
  const RgbNormaliser nrgb(norm + 1, norm + 5);
  const float dm = norm[0], ds = norm[4];
  std::atomic<bool> bad{false};
  at::parallel_for(0, f.n * ho, 1, [&](int64_t begin, int64_t end) {
    for (int64_t row = begin; row < end; ++row) {
      const int64_t n = row / ho, oh = row % ho;
      float* o = out + n * kVisualChannels * ho * wo + oh * wo;
      for (int64_t ow = 0; ow < wo; ++ow) {
        const int64_t w0 = std::max<int64_t>(ow * kPoolW - kPadW, 0), w1 = std::min<int64_t>(ow * kPoolW - kPadW + kPoolW, w);
        float sum[kVisualChannels] = {0, 0, 0, 0, 0, 0, 0, 0};
        for (int64_t ih = oh * kPoolH; ih < oh * kPoolH + kPoolH; ++ih) {
          for (int64_t iw = w0; iw < w1; ++iw) {
            const int64_t p = (n * h + ih) * w + iw;
            sum[0] += (depth[p] * depth_scale - dm) / ds;
            for (int c = 0; c < 3; ++c) sum[1 + c] += nrgb(c, rgb[3 * p + c]);
            const uint8_t k = classes[p];
            if (k >= kSemanticClasses) {
              bad = true;
              continue;
            }
            for (int c = 0; c < kSemanticDim; ++c) sum[4 + c] += emb[k * kSemanticDim + c];
          }
        }
        for (int64_t c = 0; c < kVisualChannels; ++c) o[c * ho * wo + ow] = sum[c] / static_cast<float>(kPoolArea);
      }
    }
  });
  ONAV_CHECK_MSG(!bad, "semantic class out of range (the embedding has 42 rows)");
}

// d loss / d emb (42, 4) from the pooled input's gradient (N, 8, Ho, Wo)
torch::Tensor prepool_embedding_grad(const torch::Tensor& classes_t, const torch::Tensor& grad_t) {
  const int64_t n = classes_t.size(0), h = classes_t.size(1), w = classes_t.size(2);
  const int64_t ho = pooled_height(h), wo = pooled_width(w);
  const torch::Tensor grad = grad_t.contiguous();
  const uint8_t* classes = classes_t.data_ptr<uint8_t>();
  const float* g = grad.data_ptr<float>();
  const int64_t rows = n * ho, chunks = std::max<int64_t>(1, std::min<int64_t>(rows, 4 * at::get_num_threads()));
  std::vector<std::array<double, kSemanticClasses * kSemanticDim>> partial(static_cast<size_t>(chunks));
  at::parallel_for(0, chunks, 1, [&](int64_t cb, int64_t ce) {
    for (int64_t chunk = cb; chunk < ce; ++chunk) {
      auto& acc = partial[static_cast<size_t>(chunk)];
      acc.fill(0.0);
      for (int64_t row = rows * chunk / chunks; row < rows * (chunk + 1) / chunks; ++row) {
        const int64_t b = row / ho, oh = row % ho;
        const float* gr = g + (b * kVisualChannels + 4) * ho * wo + oh * wo;
        for (int64_t ow = 0; ow < wo; ++ow) {
          // the pool's backward hands each pixel of the window the output's gradient / 6
          float gc[kSemanticDim];
          for (int c = 0; c < kSemanticDim; ++c) gc[c] = gr[c * ho * wo + ow] / static_cast<float>(kPoolArea);
          const int64_t w0 = std::max<int64_t>(ow * kPoolW - kPadW, 0), w1 = std::min<int64_t>(ow * kPoolW - kPadW + kPoolW, w);
          for (int64_t ih = oh * kPoolH; ih < oh * kPoolH + kPoolH; ++ih)
            for (int64_t iw = w0; iw < w1; ++iw) {
              const int64_t k = classes[(b * h + ih) * w + iw];
              for (int c = 0; c < kSemanticDim; ++c) acc[static_cast<size_t>(k * kSemanticDim + c)] += gc[c];
            }
        }
      }
    }
  });
  torch::Tensor out = torch::zeros({kSemanticClasses, kSemanticDim}, torch::kFloat64);
  double* o = out.data_ptr<double>();
  for (const auto& acc : partial)
    for (size_t i = 0; i < acc.size(); ++i) o[i] += acc[i];
  return out.to(torch::kFloat32);
}

// the pooled input, differentiable in the embedding's weight alone
struct PrePool : public torch::autograd::Function<PrePool> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, torch::Tensor weight, torch::Tensor rgb,
                               torch::Tensor depth, torch::Tensor classes, torch::Tensor norm, double depth_scale) {
    Frame f;
    f.rgb = rgb, f.depth = depth, f.classes = classes;
    f.n = rgb.size(0), f.h = rgb.size(1), f.w = rgb.size(2);
    ONAV_CHECK_MSG(f.h >= kPoolH && f.w >= 1, "frame too small for the pre-pool");
    const torch::Tensor emb = weight.detach().to(torch::kFloat32).contiguous();
    const torch::Tensor nm = norm.to(torch::kFloat32).contiguous();
    torch::Tensor out = torch::empty({f.n, kVisualChannels, pooled_height(f.h), pooled_width(f.w)});
    if (f.rgb.scalar_type() == torch::kUInt8)
      prepool_forward<uint8_t>(f, nm.data_ptr<float>(), emb.data_ptr<float>(), static_cast<float>(depth_scale), out.data_ptr<float>());
    else
      prepool_forward<float>(f, nm.data_ptr<float>(), emb.data_ptr<float>(), static_cast<float>(depth_scale), out.data_ptr<float>());
    ctx->save_for_backward({classes});
    return out;
  }
  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::Tensor classes = ctx->get_saved_variables()[0];
    return {prepool_embedding_grad(classes, grads[0]), torch::Tensor(), torch::Tensor(), torch::Tensor(),
            torch::Tensor(), torch::Tensor()};
  }
};

// per-channel mean and biased variance, float64, of [r, g, b] = rgb / 255 and d = depth * scale
// over the frame, as channel_moments computes them on those tensors (without making them):
// uint8 rgb by its histogram, depth in two passes
std::pair<torch::Tensor, torch::Tensor> frame_moments(const Frame& f, double depth_scale) {
  const int64_t pixels = f.n * f.h * f.w;
  torch::Tensor mean = torch::zeros({4}, torch::kFloat64), var = torch::zeros({4}, torch::kFloat64);
  if (pixels == 0) return {mean, var};
  const int64_t chunks = std::max<int64_t>(1, std::min<int64_t>(pixels / 4096 + 1, 4 * at::get_num_threads()));
  auto range = [&](int64_t chunk) { return std::pair{pixels * chunk / chunks, pixels * (chunk + 1) / chunks}; };
  double* m = mean.data_ptr<double>();
  double* v = var.data_ptr<double>();

  if (f.rgb.scalar_type() == torch::kUInt8) {
    const uint8_t* rgb = f.rgb.data_ptr<uint8_t>();
    std::vector<std::array<int64_t, 3 * 256>> hist(static_cast<size_t>(chunks));
    at::parallel_for(0, chunks, 1, [&](int64_t cb, int64_t ce) {
      for (int64_t chunk = cb; chunk < ce; ++chunk) {
        auto& hc = hist[static_cast<size_t>(chunk)];
        hc.fill(0);
        const auto [b, e] = range(chunk);
        for (int64_t p = b; p < e; ++p)
          for (int c = 0; c < 3; ++c) ++hc[static_cast<size_t>(c * 256 + rgb[3 * p + c])];
      }
    });
    std::array<int64_t, 3 * 256> total{};
    for (const auto& hc : hist)
      for (size_t i = 0; i < hc.size(); ++i) total[i] += hc[i];
    for (int c = 0; c < 3; ++c) {
      double s = 0;
      for (int x = 0; x < 256; ++x)
        s += static_cast<double>(total[static_cast<size_t>(c * 256 + x)]) * static_cast<double>(static_cast<float>(x) / 255.0f);
      m[c] = s / static_cast<double>(pixels);
      double q = 0;
      for (int x = 0; x < 256; ++x) {
        const double d = static_cast<double>(static_cast<float>(x) / 255.0f) - m[c];
        q += static_cast<double>(total[static_cast<size_t>(c * 256 + x)]) * d * d;
      }
      v[c] = q / static_cast<double>(pixels);
    }
  } else {
    const float* rgb = f.rgb.data_ptr<float>();
    for (int c = 0; c < 3; ++c) {
      std::vector<double> part(static_cast<size_t>(chunks));
      at::parallel_for(0, chunks, 1, [&](int64_t cb, int64_t ce) {
        for (int64_t chunk = cb; chunk < ce; ++chunk) {
          double s = 0;
          const auto [b, e] = range(chunk);
          for (int64_t p = b; p < e; ++p) s += static_cast<double>(rgb[3 * p + c] / 255.0f);
          part[static_cast<size_t>(chunk)] = s;
        }
      });
      double s = 0;
      for (const double x : part) s += x;
      m[c] = s / static_cast<double>(pixels);
      at::parallel_for(0, chunks, 1, [&](int64_t cb, int64_t ce) {
        for (int64_t chunk = cb; chunk < ce; ++chunk) {
          double q = 0;
          const auto [b, e] = range(chunk);
          for (int64_t p = b; p < e; ++p) {
            const double d = static_cast<double>(rgb[3 * p + c] / 255.0f) - m[c];
            q += d * d;
          }
          part[static_cast<size_t>(chunk)] = q;
        }
      });
      double q = 0;
      for (const double x : part) q += x;
      v[c] = q / static_cast<double>(pixels);
    }
  }

  const float* depth = f.depth.data_ptr<float>();
  const float scale = static_cast<float>(depth_scale);
  std::vector<double> part(static_cast<size_t>(chunks));
  at::parallel_for(0, chunks, 1, [&](int64_t cb, int64_t ce) {
    for (int64_t chunk = cb; chunk < ce; ++chunk) {
      double s = 0;
      const auto [b, e] = range(chunk);
      for (int64_t p = b; p < e; ++p) s += static_cast<double>(depth[p] * scale);
      part[static_cast<size_t>(chunk)] = s;
    }
  });
  double s = 0;
  for (const double x : part) s += x;
  m[3] = s / static_cast<double>(pixels);
  at::parallel_for(0, chunks, 1, [&](int64_t cb, int64_t ce) {
    for (int64_t chunk = cb; chunk < ce; ++chunk) {
      double q = 0;
      const auto [b, e] = range(chunk);
      for (int64_t p = b; p < e; ++p) {
        const double d = static_cast<double>(depth[p] * scale) - m[3];
        q += d * d;
      }
      part[static_cast<size_t>(chunk)] = q;
    }
  });
  double q = 0;
  for (const double x : part) q += x;
  v[3] = q / static_cast<double>(pixels);
  return {mean, var};
}

}  // namespace

// ---- running mean / variance -----------------------------------------------------------

RunningMeanVarImpl::RunningMeanVarImpl(int64_t channels) {
  mean = register_buffer("mean", torch::zeros({channels}));
  var = register_buffer("var", torch::ones({channels}));
  count = register_buffer("count", torch::full({}, 1e4));
}

torch::Tensor RunningMeanVarImpl::forward(const torch::Tensor& x) { return normalise(x, mean, var); }

void RunningMeanVarImpl::update(const torch::Tensor& x) {
  torch::NoGradGuard no_grad;
  const auto [m, v] = channel_moments(x.detach());
  fold(m, v, static_cast<double>(x.size(0)));
}

void RunningMeanVarImpl::fold(const torch::Tensor& batch_mean_in, const torch::Tensor& batch_var_in, double images) {
  torch::NoGradGuard no_grad;
  torch::Tensor batch = torch::stack({batch_mean_in.to(torch::kFloat64), batch_var_in.to(torch::kFloat64)});
  double n = images;
  if (merge) merge(&batch, &n);
  const torch::Tensor batch_mean = batch[0], batch_var = batch[1];

  // Chan et al.'s parallel combination, the batch weighing its image count
  const torch::Tensor c = count.to(torch::kFloat64);
  const torch::Tensor total = c + n;
  const torch::Tensor delta = batch_mean - mean.to(torch::kFloat64);
  const torch::Tensor new_mean = mean.to(torch::kFloat64) + delta * n / total;
  const torch::Tensor m2 = var.to(torch::kFloat64) * c + batch_var * n + delta * delta * c * n / total;
  mean.copy_(new_mean);
  var.copy_(m2 / total);
  count.copy_(total);
}

// ---- backbone ---------------------------------------------------------------------------

BasicBlockImpl::BasicBlockImpl(int64_t in, int64_t out, int64_t stride, int64_t groups) {
  conv1_ = register_module("conv1", conv(in, out, 3, stride, 1));
  norm1_ = register_module("norm1", nn::GroupNorm(groups, out));
  conv2_ = register_module("conv2", conv(out, out, 3, 1, 1));
  norm2_ = register_module("norm2", nn::GroupNorm(groups, out));
  if (stride != 1 || in != out) {
    down_conv_ = register_module("down_conv", conv(in, out, 1, stride, 0));
    down_norm_ = register_module("down_norm", nn::GroupNorm(groups, out));
  }
}

// The ReLUs and the residual sum run in place on the GroupNorms' outputs, which no backward
// reads (GroupNorm's keeps its input): the same values, one activation fewer each to allocate
torch::Tensor BasicBlockImpl::forward(const torch::Tensor& x) {
  torch::Tensor y = norm1_(conv1_(x)).relu_();
  y = norm2_(conv2_(y));
  const torch::Tensor skip = down_conv_ ? down_norm_(down_conv_(x)) : x;
  return y.add_(skip).relu_();
}

ResNetImpl::ResNetImpl(int64_t in_channels, int64_t base, int64_t groups) {
  stem_conv_ = register_module("stem_conv", conv(in_channels, base, 7, 2, 3));
  stem_norm_ = register_module("stem_norm", nn::GroupNorm(groups, base));
  int64_t in = base;
  for (int i = 0; i < 4; ++i) {
    const int64_t out = base << i;
    nn::Sequential layer;
    layer->push_back(BasicBlock(in, out, i == 0 ? 1 : 2, groups));
    layer->push_back(BasicBlock(out, out, 1, groups));
    layers_[i] = register_module("layer" + std::to_string(i + 1), layer);
    in = out;
  }
}

torch::Tensor ResNetImpl::forward(const torch::Tensor& x) {
  torch::Tensor y = stem_norm_(stem_conv_(x)).relu_();
  y = torch::max_pool2d(y, 3, 2, 1);
  for (nn::Sequential& layer : layers_) y = layer->forward(y);
  return y;
}

VisualEncoderImpl::VisualEncoderImpl(const PolicyOptions& options) {
  constexpr int64_t kBase = 32, kGroups = 16, kCompressed = 128;
  backbone_ = register_module("backbone", ResNet(options.visual_channels(), kBase, kGroups));
  compression_ = register_module(
      "compression", nn::Sequential(conv(kBase * 8, kCompressed, 3, 1, 1), nn::GroupNorm(1, kCompressed), nn::ReLU()));

  // the flattened size follows the frame size through pre-pool, stem and strides
  auto out_size = [](int64_t s, int64_t k, int64_t st, int64_t p) { return (s + 2 * p - k) / st + 1; };
  int64_t h = out_size(options.height, 2, 2, 0), w = out_size(options.width, 3, 3, 1);
  h = out_size(out_size(h, 7, 2, 3), 3, 2, 1);
  w = out_size(out_size(w, 7, 2, 3), 3, 2, 1);
  for (int i = 0; i < 3; ++i) h = out_size(h, 3, 2, 1), w = out_size(w, 3, 2, 1);
  fc_ = register_module("fc", nn::Linear(kCompressed * h * w, options.belief_size));
  // convolutions and the linear layer keep PyTorch's default initialisation (libtorch draws
  // the same): the release defines a Kaiming initialiser but never calls it
}

torch::Tensor VisualEncoderImpl::forward(const torch::Tensor& x) {
  // the pre-pool: 240x320 -> 120x107
  return forward_pooled(torch::avg_pool2d(x, {kPoolH, kPoolW}, {kPoolH, kPoolW}, {0, kPadW}));
}

torch::Tensor VisualEncoderImpl::forward_pooled(const torch::Tensor& x) {
  const torch::Tensor y = compression_->forward(backbone_(x));
  return torch::relu(fc_(y.flatten(1)));
}

ActorCriticImpl::ActorCriticImpl(int64_t in, int64_t num_actions) {
  actor = register_module("actor", nn::Linear(in, num_actions));
  critic = register_module("critic", nn::Linear(in, 1));
  torch::NoGradGuard no_grad;
  nn::init::orthogonal_(actor->weight, 0.01);
  nn::init::zeros_(actor->bias);
  nn::init::orthogonal_(critic->weight, 1.0);
  nn::init::zeros_(critic->bias);
}

// ---- the policy -------------------------------------------------------------------------

PolicyNetImpl::PolicyNetImpl(PolicyOptions options) : options_(std::move(options)) {
  validate(options_);
  running_stats = register_module("running_stats", RunningMeanVar(4));
  semantic_embedding_ = register_module("semantic_embedding", nn::Embedding(42, 4));
  visual_ = register_module("visual", VisualEncoder(options_));
  goal_embedding_ = register_module("goal_embedding", nn::Embedding(21, 32));

  // the beliefs: orthogonal weights, zero biases
  const int64_t in = options_.step_embedding_size(), hidden = options_.hidden_size();
  const std::vector<std::string> names =
      options_.auxiliary_beliefs ? options_.beliefs : std::vector<std::string>{"single"};
  for (const std::string& name : names) {
    nn::GRU gru(nn::GRUOptions(in, hidden));
    torch::NoGradGuard no_grad;
    for (auto& p : gru->named_parameters()) {
      if (p.key().rfind("weight", 0) == 0) nn::init::orthogonal_(p.value());
      else nn::init::zeros_(p.value());
    }
    beliefs_.push_back(register_module("belief_" + name, gru));
  }
  if (options_.auxiliary_beliefs) query_ = register_module("query", nn::Linear(in, hidden));

  // the heads: a tethered head starts identical to the acting one
  heads_.push_back(register_module("head_act", ActorCritic(hidden, options_.num_actions)));
  if (options_.tethered) {
    ActorCritic tether(hidden, options_.num_actions);
    torch::NoGradGuard no_grad;
    tether->actor->weight.copy_(heads_[0]->actor->weight);
    tether->actor->bias.copy_(heads_[0]->actor->bias);
    tether->critic->weight.copy_(heads_[0]->critic->weight);
    tether->critic->bias.copy_(heads_[0]->critic->bias);
    heads_.push_back(register_module("head_tether", tether));
  }
}

torch::Tensor PolicyNetImpl::rgbd(const PolicyInput& input) const {
  const auto [rgb, depth] = rgb_and_depth(input, options_.depth_scale);
  return torch::cat({rgb, depth}, 1);
}

torch::Tensor PolicyNetImpl::initial_hidden(int64_t n) const {
  return torch::zeros({n, options_.num_beliefs(), options_.hidden_size()});
}

PolicyOutput PolicyNetImpl::forward(const PolicyInput& input, const torch::Tensor& hidden,
                                    const torch::Tensor& masks) {
  return forward_sequence(input, hidden, masks, 1);
}

PolicyOutput PolicyNetImpl::forward_sequence(const PolicyInput& input, const torch::Tensor& hidden,
                                             const torch::Tensor& masks, int64_t steps) {
  const int64_t rows = input.rgb.size(0);
  ONAV_CHECK(steps > 0 && rows % steps == 0);
  const int64_t n = rows / steps;
  ONAV_CHECK(input.rgb.size(1) == options_.height && input.rgb.size(2) == options_.width);
  ONAV_CHECK(hidden.size(0) == n && hidden.size(1) == options_.num_beliefs() &&
             hidden.size(2) == options_.hidden_size());
  ONAV_CHECK(masks.numel() == rows);
  PolicyOutput out;

  // the running statistics learn from a training batch before it is normalised
  const Frame frame = frame_of(input);
  if (is_training()) {
    torch::NoGradGuard no_grad;
    const auto [mean, var] = frame_moments(frame, options_.depth_scale);
    running_stats->fold(mean, var, static_cast<double>(rows));
  }

  // the visual input: depth, rgb (normalised by the running statistics of [r, g, b, d], taken
  // in the order [d, r, g, b]) and the semantic embedding, pooled (PrePool above)
  const torch::Tensor drgb_order = torch::tensor({3, 0, 1, 2}, torch::kInt64);
  const torch::Tensor norm =
      torch::cat({running_stats->mean.index_select(0, drgb_order),
                  torch::sqrt(torch::clamp_min(running_stats->var, 1e-2)).index_select(0, drgb_order)});
  torch::Tensor pooled =
      PrePool::apply(semantic_embedding_->weight, frame.rgb, frame.depth, frame.classes, norm, options_.depth_scale);
  if (options_.goal_mask) pooled = torch::cat({pooled, goal_mask_pooled(frame, input.goal)}, 1);
  out.visual = visual_->forward_pooled(pooled);

  // the step embedding
  std::vector<torch::Tensor> parts = {out.visual, goal_embedding_(input.goal.to(torch::kInt64)),
                                      input.gps.to(torch::kFloat32).view({rows, 3}),
                                      input.compass.to(torch::kFloat32).view({rows, 1})};
  if (options_.sge) parts.push_back(input.sge.to(torch::kFloat32).view({rows, 1}));
  const torch::Tensor step = torch::cat(parts, 1);

  // where an episode starts after the first step: the GRUs run over the spans between
  const torch::Tensor m = masks.to(torch::kFloat32).reshape({steps, n});
  std::vector<int64_t> bounds = {0};
  if (steps > 1) {
    const torch::Tensor starts = (m.slice(0, 1) == 0).any(1).nonzero().reshape({-1}).contiguous();
    for (int64_t i = 0; i < starts.numel(); ++i) bounds.push_back(starts[i].item<int64_t>() + 1);
  }
  bounds.push_back(steps);

  // the beliefs, zeroed where an episode starts; each its own input dropout mask
  const int64_t hs = options_.hidden_size();
  std::vector<torch::Tensor> dropped, outputs;
  for (size_t k = 0; k < beliefs_.size(); ++k) {
    dropped.push_back(torch::dropout(step, options_.dropout, is_training()));
    const torch::Tensor x = dropped.back().view({steps, n, -1});
    torch::Tensor h = hidden.select(1, static_cast<int64_t>(k)).unsqueeze(0).contiguous();
    std::vector<torch::Tensor> spans;
    for (size_t b = 0; b + 1 < bounds.size(); ++b) {
      h = h * m[bounds[b]].view({1, n, 1});
      auto [y, h_next] = beliefs_[k]->forward(x.slice(0, bounds[b], bounds[b + 1]), h);
      spans.push_back(y);
      h = h_next;
    }
    outputs.push_back((spans.size() == 1 ? spans[0] : torch::cat(spans, 0)).reshape({rows, hs}));
  }
  out.hidden = torch::stack(outputs, 1);

  // the fusion: attention over the beliefs, the query from belief 0's dropped input (the
  // release's; the same as the step embedding at evaluation, where dropout is off)
  if (options_.auxiliary_beliefs) {
    const torch::Tensor q = query_(dropped[0]);
    const torch::Tensor scores = (out.hidden * q.unsqueeze(1)).sum(-1) / std::sqrt(static_cast<double>(hs));
    out.attention = torch::softmax(scores, -1);
    out.attention_entropy = -(out.attention * torch::log_softmax(scores, -1)).sum(-1);
    out.fused = torch::dropout((out.attention.unsqueeze(-1) * out.hidden).sum(1), options_.dropout, is_training());
  } else {
    // the single belief keeps the output dropout (the release)
    out.fused = torch::dropout(out.hidden.select(1, 0), options_.dropout, is_training());
    out.attention_entropy = torch::zeros({rows});
  }

  // the heads
  for (ActorCritic& head : heads_) {
    out.logits.push_back(head->actor(out.fused));
    out.values.push_back(head->critic(out.fused));
  }
  return out;
}

ActResult PolicyNetImpl::act(const PolicyInput& input, const torch::Tensor& hidden, const torch::Tensor& masks,
                             bool greedy, int head, at::Generator generator) {
  ONAV_CHECK(head >= 0 && head < num_heads());
  torch::NoGradGuard no_grad;
  PolicyOutput out = forward(input, hidden, masks);
  ActResult r;
  const torch::Tensor log_p = torch::log_softmax(out.logits[static_cast<size_t>(head)], -1);
  r.probabilities = log_p.exp();
  r.actions = greedy ? log_p.argmax(-1) : at::multinomial(r.probabilities, 1, false, generator).squeeze(-1);
  r.log_probs = log_p.gather(-1, r.actions.unsqueeze(-1)).squeeze(-1);
  r.values = out.values[static_cast<size_t>(head)];
  r.hidden = out.hidden;
  return r;
}

PolicyNet make_policy_net(const PolicyOptions& options, uint64_t seed) {
  torch::manual_seed(seed);
  return PolicyNet(options);
}

int64_t count_trainable(const torch::nn::Module& module) {
  int64_t n = 0;
  for (const torch::Tensor& p : module.parameters()) {
    if (p.requires_grad()) n += p.numel();
  }
  return n;
}

void widen_to_goal_mask(PolicyNetImpl& from, PolicyNetImpl& to) {
  PolicyOptions widened = from.options();
  widened.goal_mask = true;
  std::string diff;
  for (const std::string& d : differences(widened, to.options())) diff += (diff.empty() ? "" : "; ") + d;
  if (from.options().goal_mask || !to.options().goal_mask || !diff.empty())
    throw Error("widen_to_goal_mask: the networks differ by more than the goal mask (" +
                (diff.empty() ? std::string("goal_mask must be false in the source, true in the target") : diff) + ")");
  torch::NoGradGuard no_grad;
  const auto source = from.named_parameters(), source_buffers = from.named_buffers();
  auto copy = [](const std::string& key, const torch::Tensor* found, torch::Tensor dst) {
    if (!found) throw Error("widen_to_goal_mask: the source network has no '" + key + "'");
    const torch::Tensor& src = *found;
    if (src.sizes() == dst.sizes()) {
      dst.copy_(src);
    } else {
      // the stem convolution: (out, 8, k, k) -> (out, 9, k, k), the mask's weights zero
      ONAV_CHECK_MSG(key == "visual.backbone.stem_conv.weight" && dst.dim() == 4 && dst.size(1) == src.size(1) + 1,
                     "widen_to_goal_mask: unexpected shape change at " + key);
      dst.zero_();
      dst.slice(1, 0, src.size(1)).copy_(src);
    }
  };
  for (auto& p : to.named_parameters()) copy(p.key(), source.find(p.key()), p.value());
  for (auto& b : to.named_buffers()) copy(b.key(), source_buffers.find(b.key()), b.value());
}

}  // namespace onav::policy
