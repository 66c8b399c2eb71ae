// agent/policy/checkpoint.cpp: round trips bit for bit, a stable weights hash, and every refusal
// named.
#include "agent/policy/checkpoint.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "agent/policy/checkpoint_net.h"
#include "common/check.h"

namespace onav::policy {
namespace {

namespace fs = std::filesystem;

class CheckpointTest : public ::testing::Test {
 protected:
  void SetUp() override {
    torch::set_num_threads(1);
    dir_ = fs::temp_directory_path() / ("onav_checkpoint_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
};

PolicyInput make_input(const PolicyOptions& o, uint64_t seed) {
  torch::Generator g = at::detail::createCPUGenerator(seed);
  PolicyInput in;
  in.rgb = torch::randint(0, 256, {1, o.height, o.width, 3}, g, torch::kUInt8);
  in.depth = torch::rand({1, o.height, o.width, 1}, g);
  in.semantic = torch::randint(-1, 41, {1, o.height, o.width}, g, torch::kInt64);
  in.goal = torch::full({1}, 7, torch::kInt64);
  in.gps = torch::tensor({{0.5f, 0.0f, -1.25f}});
  in.compass = torch::tensor({{0.3f}});
  in.sge = torch::tensor({{0.02f}});
  return in;
}

// an archive written by hand, as a defective writer might: `kind` ("policy" or "segmenter")
// holds `config`, with `net`'s weights when given
void write_by_hand(const std::string& path, const std::string& kind, const std::string& config,
                   const torch::nn::Module* net) {
  torch::serialize::OutputArchive archive;
  archive.write("format_version", c10::IValue(kCheckpointFormatVersion));
  archive.write(kind, c10::IValue(config));
  archive.write("training", c10::IValue(std::string("{}")));
  archive.write("frames", c10::IValue(int64_t{0}));
  if (net) {
    torch::serialize::OutputArchive weights(archive.compilation_unit());
    net->save(weights);
    archive.write("weights", weights);
  }
  archive.save_to(path);
}

// expects `f` to throw onav::Error whose message contains `text`
template <typename F>
void expect_error(F f, const std::string& text) {
  try {
    f();
    ADD_FAILURE() << "no error; expected one saying '" << text << "'";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
  }
}

TEST_F(CheckpointTest, RoundTripGivesTheSameDistributionBitForBit) {
  PolicyOptions o;
  o.tethered = true;
  PolicyNet net = make_policy_net(o, 21);
  // the running statistics travel too
  net->running_stats->update(net->rgbd(make_input(o, 1)));
  net->eval();
  const PolicyInput in = make_input(o, 2);
  const torch::Tensor h = torch::randn({1, 6, 196}), m = torch::ones({1, 1});
  const ActResult before = net->act(in, h, m, false, 1, at::detail::createCPUGenerator(9));

  save_checkpoint(path("a.ckpt"), net, "{\"lr\": 0.00025}", 123456);
  CheckpointInfo info;
  PolicyNet loaded = load_policy(path("a.ckpt"), &info);
  loaded->eval();
  const ActResult after = loaded->act(in, h, m, false, 1, at::detail::createCPUGenerator(9));
  EXPECT_TRUE(torch::equal(before.probabilities, after.probabilities));
  EXPECT_TRUE(torch::equal(before.actions, after.actions));
  EXPECT_TRUE(torch::equal(before.values, after.values));

  EXPECT_EQ(info.format_version, kCheckpointFormatVersion);
  EXPECT_EQ(info.frames, 123456);
  EXPECT_EQ(info.training, "{\"lr\": 0.00025}");
  EXPECT_EQ(info.parameters, 5'073'522);
  EXPECT_FALSE(info.has_optimizer);
  EXPECT_TRUE(info.policy.tethered);
  EXPECT_EQ(info.weights_sha256, weights_sha256(*net));
  EXPECT_EQ(info.weights_sha256.size(), 64u);

  // saving the loaded network again keeps the hash
  save_checkpoint(path("b.ckpt"), loaded, "{}", 0);
  EXPECT_EQ(read_checkpoint_info(path("b.ckpt")).weights_sha256, info.weights_sha256);
}

TEST_F(CheckpointTest, HashDependsOnTheWeightsAlone) {
  const CheckpointInfo a = write_initial_checkpoint(path("a.ckpt"), PolicyOptions{}, 5);
  const CheckpointInfo b = write_initial_checkpoint(path("b.ckpt"), PolicyOptions{}, 5);
  const CheckpointInfo c = write_initial_checkpoint(path("c.ckpt"), PolicyOptions{}, 6);
  EXPECT_EQ(a.weights_sha256, b.weights_sha256);
  EXPECT_NE(a.weights_sha256, c.weights_sha256);
  PolicyNet net = load_policy(path("a.ckpt"));
  save_checkpoint(path("d.ckpt"), net, "{\"other\": 1}", 99);
  EXPECT_EQ(read_checkpoint_info(path("d.ckpt")).weights_sha256, a.weights_sha256);
  EXPECT_EQ(a.parameters, 5'072'143);
}

TEST_F(CheckpointTest, OptimiserStateRoundTrips) {
  PolicyOptions o;
  o.num_actions = 4;
  PolicyNet net = make_policy_net(o, 3);
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(2.5e-4).eps(1e-5));
  net->train();
  const PolicyOutput out = net->forward(make_input(o, 4), net->initial_hidden(1), torch::zeros({1, 1}));
  (out.logits[0].sum() + out.values[0].sum()).backward();
  adam.step();
  save_checkpoint(path("o.ckpt"), net, "{}", 512, &adam);

  PolicyNet again(o);
  torch::optim::Adam adam2(again->parameters(), torch::optim::AdamOptions(2.5e-4).eps(1e-5));
  const CheckpointInfo info = load_checkpoint(path("o.ckpt"), again, &adam2);
  EXPECT_TRUE(info.has_optimizer);
  EXPECT_EQ(info.weights_sha256, weights_sha256(*net));
  const auto& s1 = static_cast<torch::optim::AdamParamState&>(*adam.state().begin()->second);
  ASSERT_EQ(adam2.state().size(), adam.state().size());
  EXPECT_EQ(s1.step(), 1);
}

TEST_F(CheckpointTest, RefusesADifferentArchitecture) {
  write_initial_checkpoint(path("six.ckpt"), PolicyOptions{}, 1);
  PolicyOptions four;
  four.num_actions = 4;
  four.tethered = true;
  expect_error([&] { load_checkpoint(path("six.ckpt"), PolicyNet(four)); },
               "architecture does not match the network's (checkpoint vs network): num_actions: 6 vs 4; "
               "tethered: false vs true");
}

TEST_F(CheckpointTest, RefusesWeightsThatDoNotFitTheirArchitecture) {
  // weights of a 4-action network under a 6-action architecture
  PolicyOptions four;
  four.num_actions = 4;
  const PolicyNet net(four);
  write_by_hand(path("bad.ckpt"), "policy", to_json(PolicyOptions{}), net.get());
  expect_error([&] { read_checkpoint_info(path("bad.ckpt")); },
               "'head_act.actor.weight' is [4, 196] in the checkpoint but [6, 196] in the network");
}

TEST_F(CheckpointTest, RefusesWeightsTheNetworkDoesNotHave) {
  // a tethered network's weights under the one-head architecture
  PolicyOptions tethered;
  tethered.tethered = true;
  const PolicyNet net(tethered);
  write_by_hand(path("extra.ckpt"), "policy", to_json(PolicyOptions{}), net.get());
  expect_error([&] { read_checkpoint_info(path("extra.ckpt")); },
               "the weights hold 'head_tether', which the network does not have");
}

TEST_F(CheckpointTest, RefusesATruncatedFile) {
  write_initial_checkpoint(path("full.ckpt"), PolicyOptions{}, 1);
  const auto size = fs::file_size(path("full.ckpt"));
  fs::copy_file(path("full.ckpt"), path("cut.ckpt"));
  fs::resize_file(path("cut.ckpt"), size / 2);
  expect_error([&] { read_checkpoint_info(path("cut.ckpt")); }, "cut.ckpt: not a readable checkpoint (truncated");
  expect_error([&] { read_checkpoint_info(path("missing.ckpt")); }, "missing.ckpt: no such checkpoint file");
  std::ofstream(path("text.ckpt")) << "hello";
  expect_error([&] { read_checkpoint_info(path("text.ckpt")); }, "text.ckpt: not a readable checkpoint");
}

TEST_F(CheckpointTest, RefusesAFutureFormatVersion) {
  torch::serialize::OutputArchive archive;
  archive.write("format_version", c10::IValue(kCheckpointFormatVersion + 1));
  archive.write("policy", c10::IValue(to_json(PolicyOptions{})));
  archive.save_to(path("future.ckpt"));
  expect_error([&] { read_checkpoint_info(path("future.ckpt")); },
               "future.ckpt: format version 2 is newer than this build reads (1)");

  torch::serialize::OutputArchive other;
  other.write("something", c10::IValue(int64_t{1}));
  other.save_to(path("other.ckpt"));
  expect_error([&] { read_checkpoint_info(path("other.ckpt")); }, "no format_version: not an onav checkpoint");
}

TEST_F(CheckpointTest, DescribeNamesCountFramesAndHash) {
  const CheckpointInfo info = write_initial_checkpoint(path("d.ckpt"), PolicyOptions{}, 2);
  const std::string d = describe(info);
  EXPECT_NE(d.find("trainable parameters: 5072143"), std::string::npos) << d;
  EXPECT_NE(d.find("frames: 0"), std::string::npos) << d;
  EXPECT_NE(d.find("weights_sha256: " + info.weights_sha256), std::string::npos) << d;
}

TEST_F(CheckpointTest, APlayRuleRoundTripsWithoutTouchingTheWeights) {
  const CheckpointInfo a = write_initial_checkpoint(path("a.ckpt"), PolicyOptions{}, 5);
  EXPECT_FALSE(a.play.recorded());
  EXPECT_NE(describe(a).find("play rule: none recorded (the paper's sampling)"), std::string::npos) << describe(a);
  PolicyNet net = load_policy(path("a.ckpt"));
  save_checkpoint(path("ruled.ckpt"), net, "{}", 7, nullptr, {}, PlayRule{0.9, "the best of 4 on train episodes"});
  const CheckpointInfo r = read_checkpoint_info(path("ruled.ckpt"));
  EXPECT_DOUBLE_EQ(r.play.stop_threshold, 0.9);
  EXPECT_EQ(r.play.chosen, "the best of 4 on train episodes");
  EXPECT_EQ(r.weights_sha256, a.weights_sha256);
  EXPECT_NE(describe(r).find("play rule: STOP at p >= 0.9 only (the best of 4 on train episodes)"), std::string::npos)
      << describe(r);
}

TEST_F(CheckpointTest, RefusesAPlayRuleOutOfRange) {
  PolicyNet net = make_policy_net(PolicyOptions{}, 1);
  torch::serialize::OutputArchive archive;
  archive.write("format_version", c10::IValue(kCheckpointFormatVersion));
  archive.write("policy", c10::IValue(to_json(PolicyOptions{})));
  archive.write("training", c10::IValue(std::string("{}")));
  archive.write("frames", c10::IValue(int64_t{0}));
  archive.write("play", c10::IValue(std::string("{\"stop_threshold\": 1.5}")));
  torch::serialize::OutputArchive weights(archive.compilation_unit());
  net->save(weights);
  archive.write("weights", weights);
  archive.save_to(path("bad-rule.ckpt"));
  expect_error([&] { read_checkpoint_info(path("bad-rule.ckpt")); }, "stop_threshold 1.500000 is not in (0, 1]");
}

TEST_F(CheckpointTest, SegmentersRoundTripBitForBit) {
  SegmenterOptions o;
  o.backbone_depth = 18;
  const SegmenterInfo written = write_initial_segmenter(path("seg.ckpt"), o, 4);
  EXPECT_EQ(written.segmenter.backbone_depth, 18);
  EXPECT_EQ(written.segmenter.num_classes, 22);
  EXPECT_EQ(written.parameters, count_parameters(o));
  EXPECT_EQ(written.frames, 0);
  // the same seed, the same weights; the file's weights give the same logits as the network
  torch::manual_seed(4);
  RedNet net(o);
  net->eval();
  EXPECT_EQ(weights_sha256(*net), written.weights_sha256);
  SegmenterInfo read;
  RedNet loaded = load_segmenter(path("seg.ckpt"), &read);
  loaded->eval();
  EXPECT_EQ(read.weights_sha256, written.weights_sha256);
  torch::NoGradGuard no_grad;
  const torch::Tensor rgb = torch::rand({1, 3, 64, 64}), depth = torch::rand({1, 1, 64, 64});
  EXPECT_TRUE(torch::equal(net->forward(rgb, depth), loaded->forward(rgb, depth)));
  const std::string d = describe(read);
  EXPECT_NE(d.find("ResNet-18"), std::string::npos) << d;
  EXPECT_NE(d.find("weights_sha256: " + read.weights_sha256), std::string::npos) << d;
}

TEST_F(CheckpointTest, PolicyAndSegmenterCheckpointsAreNotTakenForEachOther) {
  SegmenterOptions o;
  o.backbone_depth = 18;
  write_initial_segmenter(path("seg.ckpt"), o, 1);
  write_initial_checkpoint(path("policy.ckpt"), PolicyOptions{}, 1);
  expect_error([&] { read_checkpoint_info(path("seg.ckpt")); },
               "seg.ckpt: this is a segmenter checkpoint, not a policy one");
  expect_error([&] { read_segmenter_info(path("policy.ckpt")); },
               "policy.ckpt: this is a policy checkpoint, not a segmenter one");
  // into a segmenter of another depth
  SegmenterOptions deeper;
  deeper.backbone_depth = 34;
  expect_error([&] { load_segmenter_checkpoint(path("seg.ckpt"), RedNet(deeper)); },
               "the checkpoint's segmenter ({\"backbone_depth\":18,\"base_channels\":64,\"input_height\":480,"
               "\"input_width\":640,\"num_classes\":22}) does not match the network's ({\"backbone_depth\":34,");
  // or of another input size: the same weights, but not what the network was trained on
  SegmenterOptions smaller = o;
  smaller.input_height = 120;
  expect_error([&] { load_segmenter_checkpoint(path("seg.ckpt"), RedNet(smaller)); },
               "does not match the network's ({\"backbone_depth\":18,\"base_channels\":64,\"input_height\":120,");
  // a checkpoint written before base_channels and the input size were options: 64 and 480x640
  const RedNet old_net(o);
  write_by_hand(path("old.ckpt"), "segmenter", "{\"backbone_depth\": 18, \"num_classes\": 22}", old_net.get());
  const SegmenterInfo old = read_segmenter_info(path("old.ckpt"));
  EXPECT_EQ(old.segmenter.base_channels, 64);
  EXPECT_EQ(old.segmenter.input_height, 480);
  EXPECT_EQ(old.segmenter.input_width, 640);
  // a bad configuration is named
  write_by_hand(path("bad.ckpt"), "segmenter", "{\"backbone_depth\": 101, \"num_classes\": 22}", nullptr);
  expect_error([&] { read_segmenter_info(path("bad.ckpt")); }, "backbone_depth is 101; it must be 18, 34 or 50");
}

}  // namespace
}  // namespace onav::policy
