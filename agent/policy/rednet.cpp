#include "agent/policy/rednet.h"

#include <algorithm>
#include <optional>

#include "common/categories.h"
#include "common/check.h"

namespace onav::policy {

namespace nn = torch::nn;

namespace {

nn::Conv2d conv(int64_t in, int64_t out, int64_t kernel, int64_t stride, int64_t padding) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, kernel).stride(stride).padding(padding).bias(false));
}

// a residual block with BatchNorm: basic (two 3x3) or bottleneck (1x1, 3x3, 1x1 x4)
class ResBlockImpl : public nn::Module {
 public:
  ResBlockImpl(int64_t in, int64_t planes, int64_t stride, bool bottleneck) {
    const int64_t out = bottleneck ? planes * 4 : planes;
    if (bottleneck) {
      body_ = nn::Sequential(conv(in, planes, 1, 1, 0), nn::BatchNorm2d(planes), nn::ReLU(),
                             conv(planes, planes, 3, stride, 1), nn::BatchNorm2d(planes), nn::ReLU(),
                             conv(planes, out, 1, 1, 0), nn::BatchNorm2d(out));
    } else {
      body_ = nn::Sequential(conv(in, planes, 3, stride, 1), nn::BatchNorm2d(planes), nn::ReLU(),
                             conv(planes, planes, 3, 1, 1), nn::BatchNorm2d(planes));
    }
    register_module("body", body_);
    if (stride != 1 || in != out) down_ = register_module("down", nn::Sequential(conv(in, out, 1, stride, 0), nn::BatchNorm2d(out)));
  }
  torch::Tensor forward(const torch::Tensor& x) {
    return torch::relu(body_->forward(x) + (down_ ? down_->forward(x) : x));
  }

  nn::Sequential body_{nullptr}, down_{nullptr};
};
TORCH_MODULE(ResBlock);

// transposed 2x2/2 convolution + BN + ReLU, then 3x3 conv + BN + ReLU
nn::Sequential up_block(int64_t in, int64_t out) {
  return nn::Sequential(nn::ConvTranspose2d(nn::ConvTranspose2dOptions(in, out, 2).stride(2).bias(false)),
                        nn::BatchNorm2d(out), nn::ReLU(), conv(out, out, 3, 1, 1), nn::BatchNorm2d(out), nn::ReLU());
}

// the inference path's convolutions: BatchNorm folded in, weights in oneDNN's blocked layout

// one convolution with its BatchNorm folded in; ConvTranspose2d keeps dense weights
// (libtorch 1.13 has no oneDNN transposed convolution)
struct FoldedConv {
  torch::Tensor weight, bias;
  int64_t stride = 1, padding = 0;
  bool transposed = false;
};

struct FoldedBlock {
  std::vector<FoldedConv> body;  // ReLU after each but the last
  std::optional<FoldedConv> down;
};

struct FoldedEncoder {
  FoldedConv stem;
  std::vector<std::vector<FoldedBlock>> stages;
};

struct FoldedUp {
  FoldedConv up, conv;  // each followed by ReLU
};

// conv (optionally followed by bn) as one convolution with a bias
template <typename ConvImpl>
FoldedConv fold(const ConvImpl& conv, const nn::BatchNorm2dImpl* bn, bool transposed) {
  FoldedConv f;
  f.transposed = transposed;
  f.stride = (*conv.options.stride())[0];
  f.padding = (*c10::get<torch::ExpandingArray<2>>(conv.options.padding()))[0];
  torch::Tensor w = conv.weight.detach().to(torch::kDouble);
  const int64_t out = transposed ? w.size(1) : w.size(0);
  torch::Tensor b = conv.bias.defined() ? conv.bias.detach().to(torch::kDouble) : torch::zeros({out}, torch::kDouble);
  if (bn != nullptr) {
    // w * gamma / sqrt(var + eps), beta + (b - mean) * gamma / sqrt(var + eps)
    const torch::Tensor scale = bn->weight.detach().to(torch::kDouble) *
                                torch::rsqrt(bn->running_var.detach().to(torch::kDouble) + bn->options.eps());
    w = w * (transposed ? scale.view({1, -1, 1, 1}) : scale.view({-1, 1, 1, 1}));
    b = bn->bias.detach().to(torch::kDouble) + (b - bn->running_mean.detach().to(torch::kDouble)) * scale;
  }
  f.weight = w.to(torch::kFloat).contiguous();
  f.bias = b.to(torch::kFloat).contiguous();
  if (!transposed) {
    f.weight = torch::mkldnn_reorder_conv2d_weight(f.weight.to_mkldnn(), {f.padding, f.padding}, {f.stride, f.stride}, {1, 1}, 1);
    f.bias = f.bias.to_mkldnn();
  }
  return f;
}

// the Sequential's i-th module as a convolution and the BatchNorm after it (if any)
FoldedConv fold_at(const nn::Sequential& seq, size_t i) {
  const nn::BatchNorm2dImpl* bn = i + 1 < seq->size() ? seq->ptr(i + 1)->as<nn::BatchNorm2d>() : nullptr;
  if (const auto* c = seq->ptr(i)->as<nn::Conv2d>()) return fold(*c, bn, false);
  const auto* t = seq->ptr(i)->as<nn::ConvTranspose2d>();
  ONAV_CHECK(t != nullptr);
  return fold(*t, bn, true);
}

FoldedEncoder fold_encoder(const RedNetEncoderImpl& e) {
  FoldedEncoder f;
  f.stem = fold_at(e.stem, 0);
  for (const nn::Sequential& stage : e.stages) {
    std::vector<FoldedBlock> blocks;
    for (size_t b = 0; b < stage->size(); ++b) {
      const auto* block = stage->ptr(b)->as<ResBlock>();
      ONAV_CHECK(block != nullptr);
      FoldedBlock fb;
      for (size_t i = 0; i < block->body_->size(); ++i) {
        if (block->body_->ptr(i)->as<nn::Conv2d>() != nullptr) fb.body.push_back(fold_at(block->body_, i));
      }
      if (block->down_) fb.down = fold_at(block->down_, 0);
      blocks.push_back(std::move(fb));
    }
    f.stages.push_back(std::move(blocks));
  }
  return f;
}

FoldedUp fold_up(const nn::Sequential& seq) { return {fold_at(seq, 0), fold_at(seq, 3)}; }

// convolution + bias: x blocked (mkldnn), or dense for a transposed convolution
torch::Tensor run(const FoldedConv& f, const torch::Tensor& x) {
  if (f.transposed) return torch::conv_transpose2d(x, f.weight, f.bias, f.stride, f.padding);
  return torch::mkldnn_convolution(x, f.weight, f.bias, {f.padding, f.padding}, {f.stride, f.stride}, {1, 1}, 1);
}

torch::Tensor run_relu(const FoldedConv& f, const torch::Tensor& x) { return run(f, x).relu_(); }

torch::Tensor run_block(const FoldedBlock& b, const torch::Tensor& x) {
  torch::Tensor y = x;
  for (size_t i = 0; i + 1 < b.body.size(); ++i) y = run_relu(b.body[i], y);
  y = run(b.body.back(), y);
  y.add_(b.down ? run(*b.down, x) : x);
  return y.relu_();
}

// a decoder block, blocked in and out; its transposed convolution runs on dense tensors
torch::Tensor run_up(const FoldedUp& u, const torch::Tensor& x) {
  return run_relu(u.conv, run_relu(u.up, x.to_dense()).to_mkldnn());
}

// (tensor, storage, version) of one parameter or buffer
struct WeightStamp {
  const void* tensor;
  const void* data;
  int64_t version;
  bool operator==(const WeightStamp& o) const { return tensor == o.tensor && data == o.data && version == o.version; }
};

std::vector<WeightStamp> stamps(const nn::Module& m) {
  std::vector<WeightStamp> s;
  for (const torch::Tensor& t : m.parameters()) s.push_back({t.unsafeGetTensorImpl(), t.data_ptr(), t._version()});
  for (const torch::Tensor& t : m.buffers()) s.push_back({t.unsafeGetTensorImpl(), t.data_ptr(), t._version()});
  return s;
}

}  // namespace

struct RedNetInference {
  std::vector<WeightStamp> built_from;
  FoldedEncoder rgb, depth;
  std::vector<FoldedUp> up;
  std::vector<FoldedConv> agents;
  FoldedUp final_up;
  FoldedConv classifier;
};

void validate(const SegmenterOptions& o) {
  if (o.backbone_depth != 18 && o.backbone_depth != 34 && o.backbone_depth != 50)
    throw Error("segmenter: backbone_depth is " + std::to_string(o.backbone_depth) + "; it must be 18, 34 or 50");
  if (o.num_classes < 2) throw Error("segmenter: num_classes must be at least 2");
  if (o.base_channels < 16 || o.base_channels > 64 || o.base_channels % 8 != 0)
    throw Error("segmenter: base_channels is " + std::to_string(o.base_channels) + "; it must be 16..64, a multiple of 8");
  for (const auto& [name, v] : {std::pair<const char*, int>{"input_height", o.input_height}, {"input_width", o.input_width}}) {
    if (v < 32 || v > 4096)
      throw Error(std::string("segmenter: ") + name + " is " + std::to_string(v) + "; it must be 32..4096 pixels");
  }
}

RedNetEncoderImpl::RedNetEncoderImpl(int64_t in_channels, int depth, int64_t base) {
  const bool bottleneck = depth == 50;
  const std::vector<int> blocks = depth == 18 ? std::vector<int>{2, 2, 2, 2} : std::vector<int>{3, 4, 6, 3};
  stem = register_module("stem", nn::Sequential(conv(in_channels, base, 7, 2, 3), nn::BatchNorm2d(base), nn::ReLU()));
  channels_.push_back(base);
  int64_t in = base;
  for (int i = 0; i < 4; ++i) {
    const int64_t planes = base << i;
    nn::Sequential stage;
    for (int b = 0; b < blocks[static_cast<size_t>(i)]; ++b) {
      stage->push_back(ResBlock(in, planes, b == 0 && i > 0 ? 2 : 1, bottleneck));
      in = bottleneck ? planes * 4 : planes;
    }
    stages.push_back(register_module("layer" + std::to_string(i + 1), stage));
    channels_.push_back(in);
  }
}

RedNetImpl::RedNetImpl(SegmenterOptions options) : options_(options) {
  validate(options_);
  const int64_t base = options_.base_channels;
  rgb_ = register_module("rgb_encoder", RedNetEncoder(3, options_.backbone_depth, base));
  depth_ = register_module("depth_encoder", RedNetEncoder(1, options_.backbone_depth, base));

  // the decoder: H/32 -> H/16 -> H/8 -> H/4 -> H/2, each step adding the encoder's features
  // (at base 64: 256, 128, 64, 64, then 32 at full resolution)
  const std::vector<int64_t> enc = rgb_->channels();  // H/2, H/4, H/8, H/16, H/32
  const std::vector<int64_t> dec = {4 * base, 2 * base, base, base};
  int64_t in = enc[4];
  for (size_t j = 0; j < dec.size(); ++j) {
    up_.push_back(register_module("up" + std::to_string(j + 1), up_block(in, dec[j])));
    nn::Conv2d agent = conv(enc[3 - j], dec[j], 1, 1, 0);
    agents_.push_back(register_module("agent" + std::to_string(j + 1), agent));
    in = dec[j];
  }
  final_up_ = register_module("final_up", up_block(in, base / 2));
  classifier_ = register_module("classifier", nn::Conv2d(nn::Conv2dOptions(base / 2, options_.num_classes, 1)));

  for (const std::shared_ptr<nn::Module>& m : modules(/*include_self=*/false)) {
    if (auto* c = m->as<nn::Conv2d>()) nn::init::kaiming_normal_(c->weight, 0.0, torch::kFanOut, torch::kReLU);
  }
}

torch::Tensor RedNetImpl::forward(const torch::Tensor& rgb, const torch::Tensor& depth) {
  ONAV_CHECK(rgb.size(2) % 32 == 0 && rgb.size(3) % 32 == 0);
  // the encoders, depth fused into rgb after the stem and each stage
  std::vector<torch::Tensor> features;
  torch::Tensor r = rgb_->stem->forward(rgb), d = depth_->stem->forward(depth);
  r = r + d;
  features.push_back(r);
  r = torch::max_pool2d(r, 3, 2, 1);
  d = torch::max_pool2d(d, 3, 2, 1);
  for (size_t i = 0; i < 4; ++i) {
    r = rgb_->stages[i]->forward(r);
    d = depth_->stages[i]->forward(d);
    r = r + d;
    features.push_back(r);
  }

  // the decoder with skips
  torch::Tensor x = features[4];
  for (size_t j = 0; j < up_.size(); ++j) x = up_[j]->forward(x) + agents_[j](features[3 - j]);
  return classifier_(final_up_->forward(x));
}

RedNetImpl::~RedNetImpl() = default;

void RedNetImpl::invalidate_inference() { inference_.reset(); }

void RedNetImpl::train(bool on) {
  if (on) inference_.reset();
  nn::Module::train(on);
}

torch::Tensor RedNetImpl::predict_logits(const torch::Tensor& rgb, const torch::Tensor& depth) {
  torch::NoGradGuard no_grad;
  // the module tree where the blocked path does not apply
  const auto float_cpu = [](const torch::Tensor& t) { return t.device().is_cpu() && t.scalar_type() == torch::kFloat; };
  if (is_training() || !at::hasMKLDNN() || !float_cpu(rgb) || !float_cpu(depth) || !float_cpu(classifier_->weight)) {
    return forward(rgb, depth);
  }
  ONAV_CHECK(rgb.size(2) % 32 == 0 && rgb.size(3) % 32 == 0);

  // the folded weights, rebuilt when any parameter or buffer changed since they were built
  std::vector<WeightStamp> now = stamps(*this);
  if (!inference_ || inference_->built_from != now) {
    auto f = std::make_unique<RedNetInference>();
    f->rgb = fold_encoder(*rgb_);
    f->depth = fold_encoder(*depth_);
    for (size_t j = 0; j < up_.size(); ++j) {
      f->up.push_back(fold_up(up_[j]));
      f->agents.push_back(fold(*agents_[j], nullptr, false));
    }
    f->final_up = fold_up(final_up_);
    f->classifier = fold(*classifier_, nullptr, false);
    f->built_from = std::move(now);
    inference_ = std::move(f);
  }
  const RedNetInference& f = *inference_;

  // the encoders on blocked tensors, depth fused into rgb after the stem and each stage
  std::vector<torch::Tensor> features;
  torch::Tensor r = run_relu(f.rgb.stem, rgb.contiguous().to_mkldnn());
  torch::Tensor d = run_relu(f.depth.stem, depth.contiguous().to_mkldnn());
  r.add_(d);
  features.push_back(r);
  r = torch::mkldnn_max_pool2d(r, {3, 3}, {2, 2}, {1, 1});
  d = torch::mkldnn_max_pool2d(d, {3, 3}, {2, 2}, {1, 1});
  for (size_t i = 0; i < 4; ++i) {
    for (const FoldedBlock& b : f.rgb.stages[i]) r = run_block(b, r);
    for (const FoldedBlock& b : f.depth.stages[i]) d = run_block(b, d);
    r.add_(d);
    features.push_back(r);
  }

  // the decoder with skips
  torch::Tensor x = features[4];
  for (size_t j = 0; j < f.up.size(); ++j) x = run_up(f.up[j], x).add_(run(f.agents[j], features[3 - j]));
  return run(f.classifier, run_up(f.final_up, x)).to_dense();
}

torch::Tensor RedNetImpl::predict(const torch::Tensor& rgb, const torch::Tensor& depth) {
  return predict_logits(rgb, depth).argmax(1);
}

int64_t count_parameters(const SegmenterOptions& options) {
  const RedNet net(options);
  int64_t n = 0;
  for (const torch::Tensor& p : net->parameters()) n += p.requires_grad() ? p.numel() : 0;
  return n;
}

namespace {

namespace F = torch::nn::functional;

// (N, C, H, W) float to (h, w): area when both sides shrink, else bilinear
torch::Tensor resize(const torch::Tensor& x, int64_t h, int64_t w) {
  if (x.size(2) == h && x.size(3) == w) return x;
  if (h <= x.size(2) && w <= x.size(3)) return F::adaptive_avg_pool2d(x, F::AdaptiveAvgPool2dFuncOptions({h, w}));
  return F::interpolate(x, F::InterpolateFuncOptions()
                               .size(std::vector<int64_t>{h, w})
                               .mode(torch::kBilinear)
                               .align_corners(false));
}

// the rows and columns that make n a multiple of 32
int64_t to_32(int64_t n) { return (32 - n % 32) % 32; }

// (..., H, W) padded at the bottom and right to multiples of 32: replicated, or with `value`
torch::Tensor pad32(const torch::Tensor& x, std::optional<double> value = std::nullopt) {
  const int64_t ph = to_32(x.size(-2)), pw = to_32(x.size(-1));
  if (ph == 0 && pw == 0) return x;
  const F::PadFuncOptions pad({0, pw, 0, ph});
  return F::pad(x, value ? F::PadFuncOptions(pad).mode(torch::kConstant).value(*value)
                         : F::PadFuncOptions(pad).mode(torch::kReplicate));
}

}  // namespace

RedNetInput segmenter_input(const SegmenterOptions& options, const torch::Tensor& rgb, const torch::Tensor& depth) {
  ONAV_CHECK(rgb.dim() == 4 && rgb.size(3) == 3 && rgb.scalar_type() == torch::kUInt8);
  ONAV_CHECK(depth.dim() == 4 && depth.size(3) == 1 && depth.scalar_type() == torch::kFloat32);
  ONAV_CHECK(depth.size(0) == rgb.size(0) && depth.size(1) == rgb.size(1) && depth.size(2) == rgb.size(2));
  const int64_t h = options.input_height, w = options.input_width;
  RedNetInput in;
  in.rgb = pad32(resize(rgb.permute({0, 3, 1, 2}).to(torch::kFloat32).div_(255.0), h, w)).contiguous();
  in.depth = pad32(resize(depth.permute({0, 3, 1, 2}), h, w)).contiguous();
  if (in.depth.data_ptr() == depth.data_ptr()) in.depth = in.depth.clone();  // a copy, always
  return in;
}

torch::Tensor segmenter_labels(const SegmenterOptions& options, const torch::Tensor& labels) {
  ONAV_CHECK(labels.dim() == 3 && labels.scalar_type() == torch::kInt64);
  return pad32(resize_nearest(labels, options.input_height, options.input_width), -100.0).contiguous();
}

torch::Tensor segment_frames(RedNetImpl& net, const torch::Tensor& rgb, const torch::Tensor& depth,
                             int64_t out_height, int64_t out_width) {
  torch::NoGradGuard no_grad;
  const SegmenterOptions& o = net.options();
  const RedNetInput in = segmenter_input(o, rgb, depth);
  torch::Tensor classes = net.predict(in.rgb, in.depth).slice(1, 0, o.input_height).slice(2, 0, o.input_width);
  return resize_nearest(classes, out_height, out_width);
}

GoalSegmentation segment_goal(GoalSegmenter& segmenter, const torch::Tensor& rgb, const torch::Tensor& depth,
                              const torch::Tensor& goal, int64_t height, int64_t width) {
  ONAV_CHECK(goal.dim() == 1 && goal.size(0) == rgb.size(0) && goal.scalar_type() == torch::kInt64);
  const torch::Tensor classes = segment_frames(*segmenter.net, rgb, depth, height, width);
  const torch::Tensor ids = segmenter.class_to_mpcat40.index({classes});  // (N, H, W) int32
  // goal category c is class 1 + c: its mpcat40 id is the table's
  const torch::Tensor goal_ids = segmenter.class_to_mpcat40.index({goal + 1}).view({-1, 1, 1});
  GoalSegmentation g;
  g.mpcat40 = ids.to(torch::kUInt8);
  g.sge = ids.eq(goal_ids).to(torch::kFloat32).mean({1, 2});
  return g;
}

torch::Tensor resize_nearest(const torch::Tensor& x, int64_t height, int64_t width) {
  ONAV_CHECK(x.dim() == 3 && height > 0 && width > 0);
  if (x.size(1) == height && x.size(2) == width) return x.contiguous();
  // destination pixel d's centre, (d + 0.5) * in / out, lies in source pixel floor of it
  const auto centres = [](int64_t in, int64_t out) {
    torch::Tensor idx = torch::empty({out}, torch::kInt64);
    int64_t* p = idx.data_ptr<int64_t>();
    for (int64_t d = 0; d < out; ++d) p[d] = std::min(in - 1, (2 * d + 1) * in / (2 * out));
    return idx;
  };
  return x.index_select(1, centres(x.size(1), height)).index_select(2, centres(x.size(2), width)).contiguous();
}

}  // namespace onav::policy
