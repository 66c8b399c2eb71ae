// trainer/average.cpp: the mean of several policies' weights, tensor by tensor, written as an
// export with the newest's configuration and frames and a record of what was averaged; what
// cannot be averaged is refused by name.
#include "trainer/average.h"

#include <gtest/gtest.h>
#include <torch/torch.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "agent/policy/checkpoint_net.h"
#include "agent/policy/threads.h"
#include "common/check.h"

namespace onav::trainer {
namespace {

namespace fs = std::filesystem;

class AverageTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    policy::configure_cpu_threads(1);
    dir_ = new fs::path(fs::temp_directory_path() / ("onav-average-test-" + std::to_string(::getpid())));
    fs::create_directories(*dir_);
    // three checkpoints of one architecture (the newest, by frames, in the middle) and one of another
    policy::PolicyOptions six;
    six.tethered = true;
    for (const auto& [name, seed, frames] : {std::tuple{"a", 1, 100}, {"b", 2, 300}, {"c", 3, 200}}) {
      policy::save_checkpoint(path(name), policy::make_policy_net(six, seed),
                              "{\"name\": \"" + std::string(name) + "\"}", frames);
    }
    policy::PolicyOptions four;
    four.tethered = true;
    four.num_actions = 4;  // the same tensors, the action heads' of another shape
    policy::save_checkpoint(path("four"), policy::make_policy_net(four, 4), "{}", 400);
    policy::SegmenterOptions seg;
    seg.backbone_depth = 18;
    policy::write_initial_segmenter(path("rednet"), seg, 5);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static std::string path(const std::string& name) { return (*dir_ / (name + ".ckpt")).string(); }
  static std::map<std::string, torch::Tensor> tensors(const std::string& name) {
    const policy::PolicyNet net = policy::load_policy(path(name));
    std::map<std::string, torch::Tensor> all;
    for (const auto& p : net->named_parameters()) all.emplace(p.key(), p.value().clone());
    for (const auto& b : net->named_buffers()) all.emplace(b.key(), b.value().clone());
    return all;
  }
  static std::string error_of(const std::vector<std::string>& in) {
    try {
      average_checkpoints(in, path("refused"));
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }
  static fs::path* dir_;
};

fs::path* AverageTest::dir_ = nullptr;

TEST_F(AverageTest, EveryTensorIsTheMeanAndTheNewestGivesItsConfigurationAndFrames) {
  const AveragedCheckpoint r = average_checkpoints({path("a"), path("b"), path("c")}, path("mean"));
  EXPECT_EQ(r.checkpoints, 3u);
  EXPECT_EQ(r.frames, 300);
  const auto a = tensors("a"), b = tensors("b"), c = tensors("c"), mean = tensors("mean");
  ASSERT_EQ(mean.size(), a.size());
  int floating = 0;
  for (const auto& [name, t] : mean) {
    if (!t.is_floating_point()) continue;
    ++floating;
    const torch::Tensor expected = (a.at(name).to(torch::kFloat64) + b.at(name).to(torch::kFloat64) +
                                    c.at(name).to(torch::kFloat64)) / 3.0;
    EXPECT_TRUE(torch::allclose(t.to(torch::kFloat64), expected, 1e-6, 1e-7)) << name;
  }
  EXPECT_GT(floating, 10);
  // an export onav-agent loads: no optimiser, the newest's configuration and frames
  const policy::CheckpointInfo info = policy::read_checkpoint_info(path("mean"));
  EXPECT_FALSE(info.has_optimizer);
  EXPECT_EQ(info.frames, 300);
  EXPECT_EQ(info.training, "{\"name\": \"b\"}");
  EXPECT_EQ(info.weights_sha256, r.weights_sha256);
  EXPECT_NE(r.weights_sha256, policy::read_checkpoint_info(path("b")).weights_sha256);
  // what was averaged, in the order given
  torch::serialize::InputArchive archive;
  archive.load_from(path("mean"));
  c10::IValue from;
  ASSERT_TRUE(archive.try_read("averaged_from", from));
  const nlohmann::json list = nlohmann::json::parse(from.toStringRef());
  ASSERT_EQ(list.size(), 3u);
  EXPECT_EQ(list[2]["path"], path("c"));
  EXPECT_EQ(list[2]["frames"], 200);
  EXPECT_EQ(list[2]["weights_sha256"], policy::read_checkpoint_info(path("c")).weights_sha256);
}

TEST_F(AverageTest, TheMeanOfOneCheckpointWithItselfIsItsWeights) {
  const AveragedCheckpoint r = average_checkpoints({path("a"), path("a")}, path("same"));
  EXPECT_EQ(r.weights_sha256, policy::read_checkpoint_info(path("a")).weights_sha256);
}

TEST_F(AverageTest, WhatCannotBeAveragedIsRefusedByName) {
  EXPECT_NE(error_of({path("a")}).find("1 checkpoint(s) given; averaging needs two or more"), std::string::npos)
      << error_of({path("a")});
  const std::string other = error_of({path("a"), path("four")});
  EXPECT_NE(other.find(path("four") + ": tensor '"), std::string::npos) << other;
  EXPECT_NE(other.find("(another architecture)"), std::string::npos) << other;
  const std::string seg = error_of({path("a"), path("rednet")});
  EXPECT_NE(seg.find(path("rednet") + ": a segmenter checkpoint"), std::string::npos) << seg;
  EXPECT_FALSE(fs::exists(path("refused")));
}

}  // namespace
}  // namespace onav::trainer
