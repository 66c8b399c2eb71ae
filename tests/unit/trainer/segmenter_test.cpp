// trainer/segmenter.cpp on a real (tiny) generated split at 64x64: a run stopped after one
// epoch and resumed for a second ends with the weights of one run of two; the loss falls on a
// few views; the scores add up over every pixel; bad options are named.
#include "trainer/segmenter.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "agent/policy/checkpoint.h"
#include "common/check.h"
#include "server/sim/renderer.h"
#include "server/task/episode_generator.h"
#include "tests/integration/test_split.h"
#include "trainer/trainer.h"

namespace onav::trainer {
namespace {

namespace fs = std::filesystem;

class SegmenterTrainingTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("onav-segmenter-test-" + std::to_string(::getpid())));
    fs::create_directories(*dir_);
    sim::Renderer renderer({}, Log::silent());
    task::generate_split(*dir_ / "split", testing::small_split_options(1, 1, 6, 3), &renderer);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static SegmenterTrainOptions tiny(const std::string& name, int views, int epochs) {
    SegmenterTrainOptions o;
    o.views.split = *dir_ / "split";
    o.views.views = views;
    o.views.width = 64;
    o.views.height = 64;
    o.views.seed = 3;
    o.net.backbone_depth = 18;
    o.net.input_height = 64;  // the views' size: segmented as they are
    o.net.input_width = 64;
    o.epochs = epochs;
    o.batch = 2;
    o.out = *dir_ / (name + ".ckpt");
    return o;
  }
  static fs::path* dir_;
};
fs::path* SegmenterTrainingTest::dir_ = nullptr;

TEST_F(SegmenterTrainingTest, AResumedRunEndsWithTheWeightsOfOneRun) {
  const SegmenterTrainSummary one = train_segmenter(tiny("one", 4, 2), Log::silent());
  EXPECT_EQ(one.images, 8);
  SegmenterTrainOptions first = tiny("two", 4, 1);
  EXPECT_EQ(train_segmenter(first, Log::silent()).images, 4);
  SegmenterTrainOptions second = tiny("two", 4, 2);
  second.resume = true;
  EXPECT_EQ(train_segmenter(second, Log::silent()).images, 8);
  const policy::SegmenterInfo a = policy::read_segmenter_info((*dir_ / "one.ckpt").string());
  const policy::SegmenterInfo b = policy::read_segmenter_info((*dir_ / "two.ckpt").string());
  EXPECT_EQ(a.frames, 8);
  EXPECT_TRUE(a.has_optimizer);
  EXPECT_EQ(a.weights_sha256, b.weights_sha256) << "the resumed run trained on other views or from another state";
}

TEST_F(SegmenterTrainingTest, TheLossFallsOnAFewViews) {
  std::vector<double> losses;
  const SegmenterTrainSummary s = train_segmenter(tiny("fit", 2, 40), Log::silent(), [&](const std::string& line) {
    const size_t at = line.find("loss ");
    ASSERT_NE(at, std::string::npos) << line;
    losses.push_back(std::stod(line.substr(at + 5)));
  });
  EXPECT_EQ(s.images, 80);
  ASSERT_EQ(losses.size(), 4u);
  EXPECT_LT(losses.back(), 0.7 * losses.front()) << "losses " << losses.front() << " .. " << losses.back();
}

TEST_F(SegmenterTrainingTest, TheScoresCountEveryPixelOnce) {
  ASSERT_EQ(train_segmenter(tiny("scored", 2, 1), Log::silent()).images, 2);
  SegmenterViews v;
  v.split = *dir_ / "split";
  v.part = "val";
  v.views = 3;
  v.width = 64;
  v.height = 64;
  const SegmenterScores s = evaluate_segmenter(*dir_ / "scored.ckpt", v, Log::silent());
  EXPECT_EQ(s.views, 3);
  EXPECT_EQ(s.pixels, 3 * 64 * 64);
  ASSERT_EQ(s.classes.size(), 22u);
  EXPECT_EQ(s.classes[0].name, "void");
  int64_t truth = 0, predicted = 0;
  for (const ClassScore& c : s.classes) {
    truth += c.pixels;
    predicted += c.predicted;
    if (c.pixels > 0) {
      EXPECT_TRUE(c.recall >= 0 && c.recall <= 1) << c.name;
    }
  }
  EXPECT_EQ(truth, s.pixels);
  EXPECT_EQ(predicted, s.pixels);
  EXPECT_GE(s.pixel_accuracy, 0);
  EXPECT_LE(s.pixel_accuracy, 1);
  const nlohmann::json j = nlohmann::json::parse(to_json(s));
  EXPECT_EQ(j["classes"].size(), 22u);
  EXPECT_EQ(j["pixels"], 3 * 64 * 64);
  const std::string md = to_markdown(s);
  EXPECT_NE(md.find("| void |"), std::string::npos);
  EXPECT_NE(md.find("mIoU"), std::string::npos);

  // a narrower segmenter at half the views' size trains on the views reduced to it, and is
  // scored as the agent uses it: every pixel of the views, its prediction resized back
  SegmenterTrainOptions half = tiny("half", 2, 1);
  half.net.base_channels = 16;
  half.net.input_height = 32;
  half.net.input_width = 32;
  ASSERT_EQ(train_segmenter(half, Log::silent()).images, 2);
  const SegmenterScores h = evaluate_segmenter(*dir_ / "half.ckpt", v, Log::silent());
  EXPECT_EQ(h.pixels, 3 * 64 * 64);
  int64_t h_predicted = 0;
  for (const ClassScore& c : h.classes) h_predicted += c.predicted;
  EXPECT_EQ(h_predicted, h.pixels);
  const policy::SegmenterInfo info = policy::read_segmenter_info((*dir_ / "half.ckpt").string());
  EXPECT_EQ(info.segmenter.base_channels, 16);
  EXPECT_EQ(info.segmenter.input_height, 32);
  EXPECT_TRUE(info.has_optimizer);
  // exported: the same weights, no optimiser state
  const fs::path exported = *dir_ / "half-export.ckpt";
  export_checkpoint((*dir_ / "half.ckpt").string(), exported.string());
  const policy::SegmenterInfo e = policy::read_segmenter_info(exported.string());
  EXPECT_EQ(e.weights_sha256, info.weights_sha256);
  EXPECT_FALSE(e.has_optimizer);
  EXPECT_EQ(e.frames, 2);
  EXPECT_LT(fs::file_size(exported), fs::file_size(*dir_ / "half.ckpt"));
  // resuming it as another network is refused, naming both
  half.resume = true;
  half.epochs = 2;
  half.net.base_channels = 32;
  try {
    train_segmenter(half, Log::silent());
    ADD_FAILURE() << "resumed as another network";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("\"base_channels\":16"), std::string::npos) << e.what();
  }
}

TEST_F(SegmenterTrainingTest, BadOptionsAreNamed) {
  const auto error = [](const SegmenterTrainOptions& o) {
    try {
      train_segmenter(o, Log::silent());
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  SegmenterTrainOptions missing = tiny("missing", 2, 1);
  missing.resume = true;
  EXPECT_NE(error(missing).find("does not exist"), std::string::npos) << error(missing);
  SegmenterTrainOptions part = tiny("part", 2, 1);
  part.views.part = "test";
  EXPECT_NE(error(part).find("no test episodes"), std::string::npos) << error(part);
  ASSERT_EQ(train_segmenter(tiny("base", 2, 1), Log::silent()).images, 2);
  SegmenterTrainOptions other = tiny("base", 2, 2);
  other.resume = true;
  other.lr = 0.5;
  EXPECT_NE(error(other).find("trained with other options"), std::string::npos) << error(other);
}

}  // namespace
}  // namespace onav::trainer
