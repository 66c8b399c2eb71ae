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
