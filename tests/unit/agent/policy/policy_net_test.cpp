// agent/policy/policy_net.cpp and policy.cpp: the network's layout, shapes, determinism and
// belief reset.
#include "agent/policy/policy_net.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/check.h"

namespace onav::policy {
namespace {

class PolicyNetTest : public ::testing::Test {
 protected:
  void SetUp() override { torch::set_num_threads(1); }
};

// a fixed observation of the network's frame size, drawn from `seed`
PolicyInput make_input(const PolicyOptions& o, int64_t n, uint64_t seed) {
  torch::Generator g = at::detail::createCPUGenerator(seed);
  PolicyInput in;
  in.rgb = torch::randint(0, 256, {n, o.height, o.width, 3}, g, torch::kUInt8);
  in.depth = torch::rand({n, o.height, o.width, 1}, g);
  in.semantic = torch::randint(-1, 41, {n, o.height, o.width}, g, torch::kInt64);
  in.goal = torch::randint(0, 21, {n}, g, torch::kInt64);
  in.gps = torch::randn({n, 3}, g);
  in.compass = torch::rand({n, 1}, g) * 6.28 - 3.14;
  in.sge = torch::rand({n, 1}, g) * 0.1;
  return in;
}

TEST_F(PolicyNetTest, ParameterCountsMatchTheReleasedLayout) {
  PolicyOptions six;
  EXPECT_EQ(count_parameters(six), 5'072'143);
  PolicyOptions four;
  four.num_actions = 4;
  EXPECT_EQ(count_parameters(four), 5'071'749);
  PolicyOptions tethered;
  tethered.tethered = true;
  EXPECT_EQ(count_parameters(tethered), 5'073'522);
}

TEST_F(PolicyNetTest, RunningStatisticsAreBuffersNotParameters) {
  PolicyNet net(PolicyOptions{});
  const auto buffers = net->named_buffers();
  ASSERT_TRUE(buffers.contains("running_stats.mean"));
  EXPECT_EQ(buffers["running_stats.mean"].numel(), 4);
  EXPECT_EQ(buffers["running_stats.count"].item<double>(), 1e4);
  EXPECT_FALSE(net->named_parameters().contains("running_stats.mean"));
}

TEST_F(PolicyNetTest, ModulesHaveTheCheckpointNames) {
  PolicyOptions o;
  o.tethered = true;
  PolicyNet net(o);
  const auto p = net->named_parameters();
  for (const char* name : {"semantic_embedding.weight", "visual.backbone.stem_conv.weight",
                           "visual.backbone.layer4.0.down_conv.weight", "visual.compression.0.weight",
                           "visual.fc.weight", "goal_embedding.weight", "belief_cpca_short.weight_ih_l0",
                           "belief_coverage.bias_hh_l0", "query.weight", "head_act.actor.weight",
                           "head_tether.critic.bias"}) {
    EXPECT_TRUE(p.contains(name)) << name;
  }
  EXPECT_FALSE(p.contains("visual.compression.0.bias"));
  EXPECT_EQ(p["semantic_embedding.weight"].sizes(), (std::vector<int64_t>{42, 4}));
  EXPECT_EQ(p["goal_embedding.weight"].sizes(), (std::vector<int64_t>{21, 32}));
  EXPECT_EQ(p["belief_pbl.weight_ih_l0"].sizes(), (std::vector<int64_t>{588, 233}));
  // the tethered head starts as the acting one
  EXPECT_TRUE(torch::equal(p["head_act.actor.weight"], p["head_tether.actor.weight"]));
  EXPECT_TRUE(torch::equal(p["head_act.critic.weight"], p["head_tether.critic.weight"]));
  EXPECT_EQ(p["belief_gid.bias_ih_l0"].abs().sum().item<float>(), 0.0f);
}

TEST_F(PolicyNetTest, OutputShapes) {
  PolicyOptions o;
  o.tethered = true;
  PolicyNet net = make_policy_net(o, 1);
  net->eval();
  const PolicyOutput out = net->forward(make_input(o, 1, 2), net->initial_hidden(1), torch::zeros({1, 1}));
  ASSERT_EQ(out.logits.size(), 2u);
  EXPECT_EQ(out.logits[0].sizes(), (std::vector<int64_t>{1, 6}));
  EXPECT_EQ(out.values[1].sizes(), (std::vector<int64_t>{1, 1}));
  EXPECT_EQ(out.hidden.sizes(), (std::vector<int64_t>{1, 6, 196}));
  EXPECT_EQ(out.visual.sizes(), (std::vector<int64_t>{1, 196}));
  EXPECT_EQ(out.attention.sizes(), (std::vector<int64_t>{1, 6}));
  EXPECT_NEAR(out.attention.sum().item<float>(), 1.0f, 1e-5);
  EXPECT_EQ(out.attention_entropy.sizes(), (std::vector<int64_t>{1}));
  EXPECT_GE(out.attention_entropy.item<float>(), 0.0f);
  // identical heads give identical outputs
  EXPECT_TRUE(torch::equal(out.logits[0], out.logits[1]));
}

TEST_F(PolicyNetTest, AblationsByConfiguration) {
  PolicyOptions single;
  single.auxiliary_beliefs = false;
  single.sge = false;
  single.num_actions = 4;
  PolicyNet a(single);
  a->eval();
  const PolicyOutput out = a->forward(make_input(single, 1, 3), a->initial_hidden(1), torch::zeros({1, 1}));
  EXPECT_EQ(out.hidden.sizes(), (std::vector<int64_t>{1, 1, 512}));
  EXPECT_EQ(out.logits[0].sizes(), (std::vector<int64_t>{1, 4}));
  EXPECT_FALSE(out.attention.defined());
  EXPECT_TRUE(a->named_parameters().contains("belief_single.weight_ih_l0"));
  EXPECT_EQ(a->named_parameters()["belief_single.weight_ih_l0"].size(1), 232);  // no SGE

  PolicyOptions subset;
  subset.beliefs = {"cpca_short", "gid"};
  PolicyNet b(subset);
  b->eval();
  const PolicyOutput out2 = b->forward(make_input(subset, 1, 3), b->initial_hidden(1), torch::zeros({1, 1}));
  EXPECT_EQ(out2.hidden.sizes(), (std::vector<int64_t>{1, 2, 196}));
  EXPECT_FALSE(b->named_parameters().contains("belief_pbl.weight_ih_l0"));

  PolicyOptions bad;
  bad.beliefs = {"gid", "pbl"};
  EXPECT_THROW(validate(bad), Error);
  bad.beliefs = {"nope"};
  EXPECT_THROW(validate(bad), Error);
  bad = PolicyOptions{};
  bad.num_actions = 5;
  EXPECT_THROW(validate(bad), Error);
}

TEST_F(PolicyNetTest, DeterministicGivenASeed) {
  PolicyOptions o;
  PolicyNet a = make_policy_net(o, 11), b = make_policy_net(o, 11), c = make_policy_net(o, 12);
  for (const auto& p : a->named_parameters()) {
    EXPECT_TRUE(torch::equal(p.value(), b->named_parameters()[p.key()])) << p.key();
  }
  EXPECT_FALSE(torch::equal(a->named_parameters()["visual.fc.weight"], c->named_parameters()["visual.fc.weight"]));

  // sampling with equally seeded generators picks the same actions; greedy is the argmax
  a->eval();
  const PolicyInput in = make_input(o, 1, 5);
  const torch::Tensor h = a->initial_hidden(1), m = torch::zeros({1, 1});
  const ActResult s1 = a->act(in, h, m, false, 0, at::detail::createCPUGenerator(3));
  const ActResult s2 = a->act(in, h, m, false, 0, at::detail::createCPUGenerator(3));
  EXPECT_TRUE(torch::equal(s1.actions, s2.actions));
  const ActResult g = a->act(in, h, m, true, 0, at::detail::createCPUGenerator(3));
  EXPECT_EQ(g.actions.item<int64_t>(), g.probabilities.argmax(-1).item<int64_t>());
  EXPECT_NEAR(g.probabilities.sum().item<float>(), 1.0f, 1e-5);
}

TEST_F(PolicyNetTest, BeliefsResetAtEpisodeStart) {
  PolicyOptions o;
  PolicyNet net = make_policy_net(o, 4);
  net->eval();
  const PolicyInput in = make_input(o, 1, 6);
  const torch::Tensor stale = torch::randn({1, 6, 196});
  const PolicyOutput fresh = net->forward(in, net->initial_hidden(1), torch::ones({1, 1}));
  const PolicyOutput reset = net->forward(in, stale, torch::zeros({1, 1}));
  const PolicyOutput carried = net->forward(in, stale, torch::ones({1, 1}));
  EXPECT_TRUE(torch::equal(fresh.hidden, reset.hidden));
  EXPECT_TRUE(torch::equal(fresh.logits[0], reset.logits[0]));
  EXPECT_FALSE(torch::equal(fresh.hidden, carried.hidden));
}

TEST_F(PolicyNetTest, RunningStatisticsFollowWelfordCountedInImages) {
  RunningMeanVar s(4);
  const torch::Tensor x = torch::randn({2, 4, 8, 8}) * 3 + 1;
  s->update(x);
  // the initial count of 1e4 at mean 0, var 1, then a batch of 2 images (not 128 pixels)
  const torch::Tensor per = x.transpose(0, 1).reshape({4, -1}).to(torch::kFloat64);
  const double n0 = 1e4, n = 2;
  const torch::Tensor bm = per.mean(1), bv = per.var(1, /*unbiased=*/false);
  const torch::Tensor mean = bm * n / (n0 + n);
  const torch::Tensor var = (n0 + bv * n + bm * bm * n0 * n / (n0 + n)) / (n0 + n);
  EXPECT_TRUE(torch::allclose(s->mean.to(torch::kFloat64), mean, 1e-5, 1e-7));
  EXPECT_TRUE(torch::allclose(s->var.to(torch::kFloat64), var, 1e-5, 1e-7));
  EXPECT_EQ(s->count.item<double>(), n0 + n);
  // the statistics keep moving: a second batch moves them as much again
  s->update(x);
  EXPECT_EQ(s->count.item<double>(), n0 + 2 * n);
}

TEST_F(PolicyNetTest, OnlyTheTrainingForwardUpdatesTheStatisticsBeforeNormalising) {
  PolicyOptions o;
  PolicyNet net = make_policy_net(o, 1);
  const PolicyInput in = make_input(o, 3, 2);
  net->eval();
  net->forward(in, net->initial_hidden(3), torch::zeros({3, 1}));
  EXPECT_EQ(net->running_stats->count.item<double>(), 1e4);

  // training: the count grows by the batch's 3 images and the batch is normalised with the
  // updated statistics (the network with those statistics preset, in eval mode, agrees)
  PolicyNet twin = make_policy_net(o, 1);
  net->train();
  torch::manual_seed(5);
  const PolicyOutput trained = net->forward(in, net->initial_hidden(3), torch::zeros({3, 1}));
  EXPECT_EQ(net->running_stats->count.item<double>(), 1e4 + 3);
  const torch::Tensor rgbd = twin->rgbd(in);
  twin->running_stats->update(rgbd);
  EXPECT_TRUE(torch::allclose(twin->running_stats->mean, net->running_stats->mean, 1e-6, 1e-7));
  twin->eval();
  const PolicyOutput frozen = twin->forward(in, twin->initial_hidden(3), torch::zeros({3, 1}));
  EXPECT_TRUE(torch::allclose(frozen.visual, trained.visual, 1e-4, 1e-5));  // phi has no dropout
}

TEST_F(PolicyNetTest, DepthEntersScaledByTheConfiguredFactor) {
  PolicyOptions a, b;
  a.depth_scale = 0.1;
  b.depth_scale = 1.0;
  PolicyNet na = make_policy_net(a, 4), nb = make_policy_net(b, 4);
  na->eval();
  nb->eval();
  PolicyInput in = make_input(a, 1, 3);
  const PolicyOutput oa = na->forward(in, na->initial_hidden(1), torch::zeros({1, 1}));
  in.depth = in.depth * 0.1;
  const PolicyOutput ob = nb->forward(in, nb->initial_hidden(1), torch::zeros({1, 1}));
  EXPECT_TRUE(torch::allclose(oa.logits[0], ob.logits[0], 1e-5, 1e-6));
  EXPECT_EQ(a.depth_scale, policy_options_from_json(to_json(a), "t").depth_scale);
  EXPECT_FALSE(differences(a, b).empty());
}

TEST_F(PolicyNetTest, ASequenceEqualsItsStepsOneByOne) {
  // 3 steps of 2 environments, an episode starting at step 2 of environment 1
  PolicyOptions o;
  PolicyNet net = make_policy_net(o, 2);
  net->eval();
  const PolicyInput in = make_input(o, 6, 9);
  const torch::Tensor masks = torch::tensor({1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 0.0f}).view({6, 1});
  const torch::Tensor h0 = torch::randn({2, 6, 196});
  const PolicyOutput seq = net->forward_sequence(in, h0, masks, 3);
  torch::Tensor h = h0;
  for (int64_t s = 0; s < 3; ++s) {
    PolicyInput step;
    auto rows = [&](const torch::Tensor& t) { return t.slice(0, 2 * s, 2 * s + 2); };
    step.rgb = rows(in.rgb), step.depth = rows(in.depth), step.semantic = rows(in.semantic);
    step.goal = rows(in.goal), step.gps = rows(in.gps), step.compass = rows(in.compass), step.sge = rows(in.sge);
    const PolicyOutput one = net->forward(step, h, rows(masks));
    EXPECT_TRUE(torch::allclose(one.hidden, rows(seq.hidden), 1e-5, 1e-6)) << s;
    EXPECT_TRUE(torch::allclose(one.logits[0], rows(seq.logits[0]), 1e-5, 1e-6)) << s;
    h = one.hidden;
  }
}

TEST_F(PolicyNetTest, ConvolutionsKeepPyTorchsDefaultInitialisation) {
  // kaiming_uniform(a = sqrt(5)): bound 1 / sqrt(fan_in); the stem's fan_in is 8 * 7 * 7
  PolicyNet net = make_policy_net(PolicyOptions{}, 3);
  const torch::Tensor w = net->named_parameters()["visual.backbone.stem_conv.weight"];
  EXPECT_LE(w.abs().max().item<double>(), 1.0 / std::sqrt(8.0 * 49.0) + 1e-6);
  EXPECT_GT(w.abs().max().item<double>(), 0.9 / std::sqrt(8.0 * 49.0));
}

TEST_F(PolicyNetTest, DescribeNamesTheCount) {
  PolicyOptions o;
  o.num_actions = 4;
  const std::string d = describe(o);
  EXPECT_NE(d.find("trainable parameters: 5071749"), std::string::npos) << d;
  EXPECT_NE(d.find("belief_adp"), std::string::npos) << d;
}

TEST_F(PolicyNetTest, OptionsRoundTripThroughJson) {
  PolicyOptions o;
  o.tethered = true;
  o.beliefs = {"pbl", "coverage"};
  o.sge = false;
  EXPECT_TRUE(differences(o, policy_options_from_json(to_json(o), "test")).empty());
  EXPECT_THROW(policy_options_from_json("{\"num_actions\": 6}", "test"), Error);
  EXPECT_THROW(policy_options_from_json("not json", "test"), Error);
  PolicyOptions four;
  four.num_actions = 4;
  ASSERT_EQ(differences(four, PolicyOptions{}).size(), 1u);
  EXPECT_EQ(differences(four, PolicyOptions{})[0], "num_actions: 4 vs 6");
}

// goal_mask (beyond the paper): a 9th input channel, where the goal category's pixels are. With
// the semantic embedding zeroed, the paper's 8 channels cannot tell a frame with goal pixels
// from one without; the mask channel can, and only through its own stem weights.
TEST_F(PolicyNetTest, TheGoalMaskChannelSeesWhereTheGoalIs) {
  for (const auto& [h, w] : {std::pair<int, int>{120, 160}, {240, 320}}) {
    PolicyOptions o;
    o.height = h, o.width = w;
    o.goal_mask = true;
    PolicyNet net = make_policy_net(o, 5);
    net->eval();
    EXPECT_EQ(net->named_parameters()["visual.backbone.stem_conv.weight"].size(1), 9);
    {
      torch::NoGradGuard no_grad;
      net->named_parameters()["semantic_embedding.weight"].zero_();
    }
    PolicyInput without = make_input(o, 1, 3);
    without.goal = torch::tensor({0}, torch::kInt64);                    // chair: mpcat40 3
    without.semantic = torch::full({1, h, w}, 1, torch::kInt64);          // int64 ids - 1: wall (1)... all
    PolicyInput with = without;
    with.semantic = without.semantic.clone();
    with.semantic.slice(1, h / 4, h / 2).slice(2, w / 4, w / 2).fill_(2);  // mpcat40 3 - 1: chair
    const torch::Tensor h0 = net->initial_hidden(1), m = torch::zeros({1, 1});
    EXPECT_FALSE(torch::equal(net->forward(with, h0, m).logits[0], net->forward(without, h0, m).logits[0])) << h;
    // another goal (table, mpcat40 5): those pixels are not its
    PolicyInput other = with, other_without = without;
    other.goal = other_without.goal = torch::tensor({1}, torch::kInt64);
    EXPECT_TRUE(torch::equal(net->forward(other, h0, m).logits[0], net->forward(other_without, h0, m).logits[0])) << h;
    // the mask's weights at zero: blind to it again
    {
      torch::NoGradGuard no_grad;
      net->named_parameters()["visual.backbone.stem_conv.weight"].select(1, 8).zero_();
    }
    EXPECT_TRUE(torch::equal(net->forward(with, h0, m).logits[0], net->forward(without, h0, m).logits[0])) << h;
  }
  PolicyOptions o;
  o.goal_mask = true;
  EXPECT_TRUE(policy_options_from_json(to_json(o), "t").goal_mask);
  EXPECT_EQ(differences(o, PolicyOptions{}), std::vector<std::string>{"goal_mask: true vs false"});
  // a checkpoint written before the option has the paper's channels
  std::string old = to_json(PolicyOptions{});
  old.erase(old.find(",\"goal_mask\":false"), std::string(",\"goal_mask\":false").size());
  EXPECT_EQ(old.find("goal_mask"), std::string::npos) << old;
  EXPECT_FALSE(policy_options_from_json(old, "t").goal_mask);
}

// A goal-mask network warm-started from one without computes what that one did: its mask
// channel starts at zero, every other weight and statistic copied.
TEST_F(PolicyNetTest, WideningToTheGoalMaskKeepsTheFunction) {
  PolicyOptions paper;
  paper.height = 120, paper.width = 160;
  paper.tethered = true;
  PolicyOptions masked = paper;
  masked.goal_mask = true;
  PolicyNet from = make_policy_net(paper, 8), to = make_policy_net(masked, 9);
  {
    torch::NoGradGuard no_grad;
    from->running_stats->mean.uniform_(0.2, 0.6);  // statistics as a trained network has them
  }
  widen_to_goal_mask(*from, *to);
  from->eval();
  to->eval();
  PolicyInput in = make_input(paper, 2, 4);
  in.semantic.slice(1, 0, 60).fill_(2);  // goal pixels for a chair goal
  in.goal = torch::tensor({0, 0}, torch::kInt64);
  const torch::Tensor h0 = torch::randn({2, 6, 196}), m = torch::ones({2, 1});
  const PolicyOutput a = from->forward(in, h0, m), b = to->forward(in, h0, m);
  for (size_t k = 0; k < a.logits.size(); ++k) {
    EXPECT_TRUE(torch::allclose(a.logits[k], b.logits[k], 1e-5, 1e-6)) << k;
    EXPECT_TRUE(torch::allclose(a.values[k], b.values[k], 1e-5, 1e-6)) << k;
  }
  EXPECT_EQ(to->named_parameters()["visual.backbone.stem_conv.weight"].select(1, 8).abs().max().item<float>(), 0.0f);

  // anything else different is refused by name
  PolicyOptions four = masked;
  four.num_actions = 4;
  PolicyNet other = make_policy_net(four, 1);
  try {
    widen_to_goal_mask(*from, *other);
    ADD_FAILURE() << "widened across another difference";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("num_actions: 6 vs 4"), std::string::npos) << e.what();
  }
  EXPECT_THROW(widen_to_goal_mask(*to, *to), Error);  // already masked
}

}  // namespace
}  // namespace onav::policy
