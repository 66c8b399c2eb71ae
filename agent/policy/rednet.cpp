#include "agent/policy/rednet.h"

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

 private:
  nn::Sequential body_{nullptr}, down_{nullptr};
};
TORCH_MODULE(ResBlock);

// transposed 2x2/2 convolution + BN + ReLU, then 3x3 conv + BN + ReLU
nn::Sequential up_block(int64_t in, int64_t out) {
  return nn::Sequential(nn::ConvTranspose2d(nn::ConvTranspose2dOptions(in, out, 2).stride(2).bias(false)),
                        nn::BatchNorm2d(out), nn::ReLU(), conv(out, out, 3, 1, 1), nn::BatchNorm2d(out), nn::ReLU());
}

}  // namespace

void validate(const SegmenterOptions& o) {
  if (o.backbone_depth != 18 && o.backbone_depth != 34 && o.backbone_depth != 50)
    throw Error("segmenter: backbone_depth is " + std::to_string(o.backbone_depth) + "; it must be 18, 34 or 50");
  if (o.num_classes < 2) throw Error("segmenter: num_classes must be at least 2");
}

RedNetEncoderImpl::RedNetEncoderImpl(int64_t in_channels, int depth) {
  const bool bottleneck = depth == 50;
  const std::vector<int> blocks = depth == 18 ? std::vector<int>{2, 2, 2, 2} : std::vector<int>{3, 4, 6, 3};
  stem = register_module("stem", nn::Sequential(conv(in_channels, 64, 7, 2, 3), nn::BatchNorm2d(64), nn::ReLU()));
  channels_.push_back(64);
  int64_t in = 64;
  for (int i = 0; i < 4; ++i) {
    const int64_t planes = int64_t{64} << i;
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
  rgb_ = register_module("rgb_encoder", RedNetEncoder(3, options_.backbone_depth));
  depth_ = register_module("depth_encoder", RedNetEncoder(1, options_.backbone_depth));

  // the decoder: H/32 -> H/16 -> H/8 -> H/4 -> H/2, each step adding the encoder's features
  const std::vector<int64_t> enc = rgb_->channels();  // H/2, H/4, H/8, H/16, H/32
  const std::vector<int64_t> dec = {256, 128, 64, 64};
  int64_t in = enc[4];
  for (size_t j = 0; j < dec.size(); ++j) {
    up_.push_back(register_module("up" + std::to_string(j + 1), up_block(in, dec[j])));
    nn::Conv2d agent = conv(enc[3 - j], dec[j], 1, 1, 0);
    agents_.push_back(register_module("agent" + std::to_string(j + 1), agent));
    in = dec[j];
  }
  final_up_ = register_module("final_up", up_block(in, 32));
  classifier_ = register_module("classifier", nn::Conv2d(nn::Conv2dOptions(32, options_.num_classes, 1)));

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

torch::Tensor RedNetImpl::predict(const torch::Tensor& rgb, const torch::Tensor& depth) {
  torch::NoGradGuard no_grad;
  return forward(rgb, depth).argmax(1);
}

int64_t count_parameters(const SegmenterOptions& options) {
  const RedNet net(options);
  int64_t n = 0;
  for (const torch::Tensor& p : net->parameters()) n += p.requires_grad() ? p.numel() : 0;
  return n;
}

}  // namespace onav::policy
