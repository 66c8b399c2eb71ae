// agent/policy/rednet.cpp: shapes for every backbone, determinism, refusals; the width and
// input size options; the one segmentation path (resize to the input, nearest back, SGE).
#include "agent/policy/rednet.h"

#include <gtest/gtest.h>

#include "common/categories.h"
#include "common/check.h"

namespace onav::policy {
namespace {

class RedNetTest : public ::testing::TestWithParam<int> {
 protected:
  void SetUp() override { torch::set_num_threads(1); }
};

TEST_P(RedNetTest, LogitsAtTheInputResolution) {
  SegmenterOptions o;
  o.backbone_depth = GetParam();
  torch::manual_seed(1);
  RedNet net(o);
  net->eval();
  const torch::Tensor rgb = torch::rand({1, 3, 64, 96}), depth = torch::rand({1, 1, 64, 96});
  const torch::Tensor logits = net->forward(rgb, depth);
  EXPECT_EQ(logits.sizes(), (std::vector<int64_t>{1, 22, 64, 96}));
  const torch::Tensor classes = net->predict(rgb, depth);
  EXPECT_EQ(classes.sizes(), (std::vector<int64_t>{1, 64, 96}));
  EXPECT_GE(classes.min().item<int64_t>(), 0);
  EXPECT_LT(classes.max().item<int64_t>(), 22);
  // both encoders and the decoder are there under their names
  const auto p = net->named_parameters();
  EXPECT_TRUE(p.contains("rgb_encoder.stem.0.weight"));
  EXPECT_TRUE(p.contains("depth_encoder.layer4.0.body.0.weight"));
  EXPECT_TRUE(p.contains("agent1.weight"));
  EXPECT_TRUE(p.contains("classifier.bias"));
  EXPECT_EQ(p["depth_encoder.stem.0.weight"].size(1), 1);
}

// the eval-mode inference path (BatchNorm folded into the convolutions) against forward()
TEST_P(RedNetTest, FoldedInferenceMatchesTheModuleTree) {
  SegmenterOptions o;
  o.backbone_depth = GetParam();
  torch::manual_seed(2);
  RedNet net(o);
  // non-trivial BatchNorm statistics and affine parameters, as a trained net has
  {
    torch::NoGradGuard no_grad;
    for (const std::shared_ptr<torch::nn::Module>& m : net->modules(/*include_self=*/false)) {
      if (auto* bn = m->as<torch::nn::BatchNorm2d>()) {
        bn->running_mean.uniform_(-0.5, 0.5);
        bn->running_var.uniform_(0.5, 2.0);
        bn->weight.uniform_(0.5, 1.5);
        bn->bias.uniform_(-0.2, 0.2);
      }
    }
  }
  net->eval();
  const torch::Tensor rgb = torch::rand({1, 3, 64, 96}), depth = torch::rand({1, 1, 64, 96});
  auto expect_same = [&](const char* what) {
    SCOPED_TRACE(what);
    torch::Tensor reference;
    {
      torch::NoGradGuard no_grad;
      reference = net->forward(rgb, depth);
    }
    const torch::Tensor folded = net->predict_logits(rgb, depth);
    ASSERT_EQ(folded.sizes(), reference.sizes());
    EXPECT_FALSE(folded.is_mkldnn());
    const double scale = reference.abs().max().item<double>();
    ASSERT_GT(scale, 0);
    EXPECT_LE((folded - reference).abs().max().item<double>(), 1e-4 * scale);
    // the classes agree except where the reference's top two logits nearly tie
    const torch::Tensor top2 = std::get<0>(reference.topk(2, 1));
    const torch::Tensor margin = top2.select(1, 0) - top2.select(1, 1);
    const torch::Tensor differ = net->predict(rgb, depth) != reference.argmax(1);
    EXPECT_EQ((differ & (margin > 1e-3 * scale)).sum().item<int64_t>(), 0);
  };
  expect_same("first predict");
  // a weight changed in place: the folded weights are rebuilt
  {
    torch::NoGradGuard no_grad;
    net->named_parameters()["rgb_encoder.stem.1.weight"].mul_(-1.0);
    net->named_buffers()["depth_encoder.layer1.0.body.1.running_var"].mul_(3.0);
  }
  expect_same("after an in-place change");
  // a training-mode forward moves the running statistics
  net->train();
  (void)net->forward(rgb, depth);
  net->eval();
  expect_same("after a training-mode forward");
}

INSTANTIATE_TEST_SUITE_P(Backbones, RedNetTest, ::testing::Values(18, 34, 50));

TEST(RedNet, DeeperBackbonesHaveMoreParametersAndBadDepthsAreRefused) {
  torch::set_num_threads(1);
  SegmenterOptions a, b, c;
  a.backbone_depth = 18;
  b.backbone_depth = 34;
  c.backbone_depth = 50;
  const int64_t na = count_parameters(a), nb = count_parameters(b), nc = count_parameters(c);
  EXPECT_LT(na, nb);
  EXPECT_LT(nb, nc);
  SegmenterOptions bad;
  bad.backbone_depth = 101;
  EXPECT_THROW(validate(bad), Error);
  EXPECT_THROW(RedNet{bad}, Error);
}

TEST(RedNet, BaseChannelsScaleEveryLayerAndBadOptionsAreNamed) {
  torch::set_num_threads(1);
  SegmenterOptions wide, narrow;
  wide.backbone_depth = narrow.backbone_depth = 18;
  narrow.base_channels = 32;
  // every convolution's channels halve: about a quarter of the parameters
  const double ratio = static_cast<double>(count_parameters(narrow)) / static_cast<double>(count_parameters(wide));
  EXPECT_GT(ratio, 0.24);
  EXPECT_LT(ratio, 0.26);
  const RedNet net(narrow);
  const auto p = net->named_parameters();
  EXPECT_EQ(p["rgb_encoder.stem.0.weight"].size(0), 32);
  EXPECT_EQ(p["rgb_encoder.layer4.0.body.0.weight"].size(0), 256);
  EXPECT_EQ(p["classifier.weight"].size(1), 16);
  const auto refused = [](SegmenterOptions o, const std::string& what) {
    try {
      validate(o);
      ADD_FAILURE() << "accepted: " << what;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  for (const int base : {8, 20, 72}) {
    SegmenterOptions o;
    o.base_channels = base;
    refused(o, "base_channels is " + std::to_string(base) + "; it must be 16..64, a multiple of 8");
  }
  SegmenterOptions tiny;
  tiny.input_height = 16;
  refused(tiny, "input_height is 16; it must be 32..4096 pixels");
}

// a segmenter whose every pixel is `cls` (its classifier's weights zero, one bias high)
RedNet constant_segmenter(SegmenterOptions o, int cls) {
  torch::manual_seed(3);
  RedNet net(o);
  net->eval();
  torch::NoGradGuard no_grad;
  auto p = net->named_parameters();
  p["classifier.weight"].zero_();
  p["classifier.bias"].zero_();
  p["classifier.bias"][cls] = 10.0f;
  return net;
}

TEST(RedNet, ResizeNearestTakesThePixelUnderEachCentre) {
  const torch::Tensor x = torch::arange(16, torch::kInt64).view({1, 4, 4});
  // 4x4 -> 2x2: pixels 1 and 3 of each axis (the centres of 2-pixel blocks, 2i + 1)
  EXPECT_TRUE(torch::equal(resize_nearest(x, 2, 2), torch::tensor({5, 7, 13, 15}, torch::kInt64).view({1, 2, 2})));
  // 2x2 -> 4x4: each source pixel twice along each axis
  const torch::Tensor y = torch::tensor({0, 1, 2, 3}, torch::kInt64).view({1, 2, 2});
  EXPECT_TRUE(torch::equal(resize_nearest(y, 4, 4),
                           torch::tensor({0, 0, 1, 1, 0, 0, 1, 1, 2, 2, 3, 3, 2, 2, 3, 3}, torch::kInt64).view({1, 4, 4})));
  EXPECT_TRUE(torch::equal(resize_nearest(x, 4, 4), x));
}

TEST(RedNet, TheSegmentersInputIsTheFrameAreaAveragedToItsSizeAndPadded) {
  SegmenterOptions o;
  o.input_height = 32;
  o.input_width = 48;
  // a 64x96 frame of 2x2 blocks (0, 50; 100, 150) in every channel: each block's mean is 75
  torch::Tensor rgb = torch::empty({1, 64, 96, 3}, torch::kUInt8), depth = torch::empty({1, 64, 96, 1});
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 96; ++x) {
      rgb[0][y][x] = (y % 2) * 100 + (x % 2) * 50;
      depth[0][y][x] = 0.1f * static_cast<float>((y % 2) * 2 + (x % 2));  // 0, 0.1, 0.2, 0.3: mean 0.15
    }
  const RedNetInput in = segmenter_input(o, rgb, depth);
  EXPECT_EQ(in.rgb.sizes(), (std::vector<int64_t>{1, 3, 32, 64}));  // 48 padded to 64
  EXPECT_EQ(in.depth.sizes(), (std::vector<int64_t>{1, 1, 32, 64}));
  EXPECT_NEAR(in.rgb.min().item<float>(), 75.0f / 255.0f, 1e-6);
  EXPECT_NEAR(in.rgb.max().item<float>(), 75.0f / 255.0f, 1e-6);
  EXPECT_NEAR(in.depth.min().item<float>(), 0.15f, 1e-6);
  EXPECT_NEAR(in.depth.max().item<float>(), 0.15f, 1e-6);
  // a smaller frame is interpolated up; a frame of the input's size passes as it is
  const RedNetInput up = segmenter_input(o, torch::full({1, 16, 24, 3}, 51, torch::kUInt8), torch::full({1, 16, 24, 1}, 0.5f));
  EXPECT_EQ(up.rgb.sizes(), (std::vector<int64_t>{1, 3, 32, 64}));
  EXPECT_NEAR(up.rgb.max().item<float>(), 0.2f, 1e-6);
  EXPECT_NEAR(up.depth.min().item<float>(), 0.5f, 1e-6);
  const torch::Tensor same = torch::randint(0, 255, {2, 32, 48, 3}, torch::kUInt8);
  const RedNetInput as_is = segmenter_input(o, same, torch::rand({2, 32, 48, 1}));
  EXPECT_TRUE(torch::allclose(as_is.rgb.slice(3, 0, 48), same.permute({0, 3, 1, 2}).to(torch::kFloat32) / 255.0));
}

TEST(RedNet, SegmentGoalGivesMpcat40IdsAtThePolicysSizeAndTheGoalsFraction) {
  torch::set_num_threads(1);
  SegmenterOptions o;
  o.backbone_depth = 18;
  o.base_channels = 16;
  o.input_height = 32;
  o.input_width = 48;
  const int chair = 0;  // goal category 0, chair
  GoalSegmenter g;
  g.net = constant_segmenter(o, 1 + chair);
  std::vector<int32_t> lut(22, mpcat40::kVoid);
  for (int c = 0; c < kNumGoalCategories; ++c) lut[static_cast<size_t>(1 + c)] = goal_category_mpcat40(c);
  g.class_to_mpcat40 = torch::tensor(lut, torch::kInt32);
  const torch::Tensor rgb = torch::randint(0, 255, {2, 96, 128, 3}, torch::kUInt8), depth = torch::rand({2, 96, 128, 1});
  const GoalSegmentation s = segment_goal(g, rgb, depth, torch::tensor({chair, 5}, torch::kInt64), 24, 40);
  EXPECT_EQ(s.mpcat40.sizes(), (std::vector<int64_t>{2, 24, 40}));
  EXPECT_EQ(s.mpcat40.scalar_type(), torch::kUInt8);
  EXPECT_EQ(s.mpcat40.min().item<int64_t>(), goal_category_mpcat40(chair));
  EXPECT_EQ(s.mpcat40.max().item<int64_t>(), goal_category_mpcat40(chair));
  // the first frame's goal is the chair everywhere, the second's (category 5) nowhere
  EXPECT_FLOAT_EQ(s.sge[0].item<float>(), 1.0f);
  EXPECT_FLOAT_EQ(s.sge[1].item<float>(), 0.0f);
  // segment_frames at the frame's size gives the classes at every pixel
  const torch::Tensor full = segment_frames(*g.net, rgb, depth, 96, 128);
  EXPECT_EQ(full.sizes(), (std::vector<int64_t>{2, 96, 128}));
  EXPECT_EQ(full.min().item<int64_t>(), 1 + chair);
  EXPECT_EQ(full.max().item<int64_t>(), 1 + chair);
}

}  // namespace
}  // namespace onav::policy
