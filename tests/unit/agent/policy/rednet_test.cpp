// agent/policy/rednet.cpp: shapes for every backbone, determinism, refusals.
#include "agent/policy/rednet.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace onav::policy
