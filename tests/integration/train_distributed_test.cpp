// DD-PPO end to end: two real onav-train processes on loopback (c10d's Gloo over TCP) train one
// run together on a small generated split. Both end with the same weights, frames are counted
// over both, rank 0 alone writes the run directory, and a signal to either stops both.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>

#include "common/log.h"
#include "server/sim/renderer.h"
#include "server/task/episode_generator.h"
#include "tests/integration/process.h"
#include "tests/integration/test_split.h"
#include "tests/support/temp_dir.h"

namespace onav {
namespace {

namespace fs = std::filesystem;
using testing::Process;

std::string read(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// "rank R updates U frames F ... weights_sha256 H": F and H
std::pair<long long, std::string> summary_of(const std::string& log) {
  std::smatch m;
  static const std::regex kLine(R"(rank \d updates \d+ frames (\d+) .* weights_sha256 ([0-9a-f]{64}))");
  if (!std::regex_search(log, m, kLine)) return {-1, ""};
  return {std::stoll(m[1].str()), m[2].str()};
}

class DistributedTrainTest : public ::testing::Test {
 protected:
  void SetUp() override {
    tmp_ = std::make_unique<onav::testing::TempDir>("ddppo");
    sim::Renderer renderer({}, Log::silent());
    task::generate_split(dir() / "split", testing::small_split_options(1, 0, 6, 3), &renderer);
    // the default configuration, small: 2 environments x 32 steps of 64x96 frames a worker
    std::ofstream(dir() / "tiny.yaml") << "extends: " ONAV_SOURCE_DIR "/trainer/configs/tether-6.yaml\n"
                                          "run: {checkpoint_every: 1, threads: 1, max_episode_steps: 20}\n"
                                          "policy: {height: 64, width: 96}\n"
                                          "ppo: {envs: 2, rollout: 32, epochs: 1, minibatches: 2}\n"
                                          "eval: {every_frames: 0}\n";
  }
  const fs::path& dir() const { return tmp_->path(); }
  std::unique_ptr<Process> worker(int rank, long long frames, int port) {
    return std::make_unique<Process>(
        ONAV_TRAIN_BIN,
        std::vector<std::string>{"run", "--config", (dir() / "tiny.yaml").string(), "--split", (dir() / "split").string(),
                                 "--out", (dir() / "run").string(), "--frames", std::to_string(frames), "--world-size",
                                 "2", "--rank", std::to_string(rank), "--master",
                                 "127.0.0.1:" + std::to_string(port), "--quiet"},
        dir() / ("rank" + std::to_string(rank) + ".log"));
  }
  std::unique_ptr<onav::testing::TempDir> tmp_;
};

TEST_F(DistributedTrainTest, TwoWorkersTrainOneRunWithTheSameWeights) {
  const int port = 20000 + ::getpid() % 20000;
  auto a = worker(0, 256, port), b = worker(1, 256, port);
  ASSERT_EQ(a->wait(300), 0) << read(dir() / "rank0.log");
  ASSERT_EQ(b->wait(60), 0) << read(dir() / "rank1.log");
  const auto [frames0, sha0] = summary_of(read(dir() / "rank0.log"));
  const auto [frames1, sha1] = summary_of(read(dir() / "rank1.log"));
  EXPECT_EQ(frames0, 256);  // 2 updates of 2 workers x 2 environments x 32 steps
  EXPECT_EQ(frames1, 256);
  ASSERT_FALSE(sha0.empty()) << read(dir() / "rank0.log");
  EXPECT_EQ(sha0, sha1) << "the workers' weights diverged";
  // rank 0 wrote the run: one metrics line per update, naming both workers; one checkpoint each
  std::ifstream metrics(dir() / "run" / "metrics.jsonl");
  int lines = 0;
  for (std::string line; std::getline(metrics, line); ++lines) {
    const nlohmann::json m = nlohmann::json::parse(line);
    EXPECT_EQ(m.at("workers").get<int>(), 2);
    EXPECT_EQ(m.at("frames").get<int>(), 128 * (lines + 1));
  }
  EXPECT_EQ(lines, 2);
  int events = 0;
  for (const fs::directory_entry& e : fs::directory_iterator(dir() / "run"))
    events += e.path().filename().string().rfind("events.out.tfevents.", 0) == 0;
  EXPECT_EQ(events, 1);
  EXPECT_TRUE(fs::exists(dir() / "run" / "checkpoints" / "ckpt.2.ckpt"));

  // onav-train plot draws the run's curves (gnuplot), titled by the run directory's name only
  Process plot(ONAV_TRAIN_BIN, {"plot", (dir() / "run").string() + "/"}, dir() / "plot.log");
  ASSERT_EQ(plot.wait(60), 0) << read(dir() / "plot.log");
  EXPECT_GT(fs::file_size(dir() / "run" / "curves.png"), 1000u);
  EXPECT_NE(read(dir() / "run" / "curves.gp").find("title 'run'\n"), std::string::npos) << read(dir() / "run" / "curves.gp");
  EXPECT_NE(read(dir() / "run" / "curves.gp").find("set xlabel 'frames'\n"), std::string::npos);

  // onav-train eval plays the run's checkpoint by the configuration it holds, into its own run
  // directory (the split has no val scenes: its train episodes); a rule it cannot play is refused
  const std::string ckpt = (dir() / "run" / "checkpoints" / "ckpt.2.ckpt").string();
  Process eval(ONAV_TRAIN_BIN,
               {"eval", ckpt, "--split", (dir() / "split").string(), "--out", (dir() / "eval").string(), "--episodes",
                "train", "--max-episodes", "2", "--max-steps", "10", "--stop-threshold", "0.5"},
               dir() / "eval.log");
  ASSERT_EQ(eval.wait(120), 0) << read(dir() / "eval.log");
  EXPECT_NE(read(dir() / "eval.log").find("episodes 2 failed 0 success "), std::string::npos) << read(dir() / "eval.log");
  EXPECT_NE(read(dir() / "eval.log").find(" frames 256 "), std::string::npos) << read(dir() / "eval.log");
  EXPECT_TRUE(fs::is_regular_file(dir() / "eval" / "results.json"));
  Process refused(ONAV_TRAIN_BIN,
                  {"eval", ckpt, "--split", (dir() / "split").string(), "--out", (dir() / "eval-greedy").string(),
                   "--episodes", "train", "--stop-threshold", "0.5", "--greedy"},
                  dir() / "refused.log");
  EXPECT_EQ(refused.wait(60), 2) << read(dir() / "refused.log");
  EXPECT_NE(read(dir() / "refused.log").find("key 'eval.stop_threshold': a rule for sampled actions"),
            std::string::npos)
      << read(dir() / "refused.log");
}

// a long run's six-digit frame counts would overlap as tick labels: its x axis is in thousands
TEST(TrainPlotTest, ALongRunsFramesArePlottedInThousands) {
  onav::testing::TempDir tmp("plot");
  {
    std::ofstream m(tmp.path() / "metrics.jsonl");
    for (int u = 1; u <= 3; ++u)
      m << nlohmann::json{{"frames", 400000 + 1024 * u}, {"episode_success", 0.5}, {"episode_spl", 0.4},
                          {"loss_value", 0.0}, {"loss_policy", 0.8}, {"entropy", 0.7}, {"reward_exploration", 0.03}}.dump() << "\n";
  }
  Process plot(ONAV_TRAIN_BIN, {"plot", tmp.path().string()}, tmp.path() / "plot.log");
  ASSERT_EQ(plot.wait(60), 0) << read(tmp.path() / "plot.log");
  EXPECT_GT(fs::file_size(tmp.path() / "curves.png"), 1000u);
  const std::string gp = read(tmp.path() / "curves.gp");
  EXPECT_NE(gp.find("set xlabel 'thousand frames'\n"), std::string::npos) << gp;
  EXPECT_NE(gp.find("using ($1/1000):2 with lines"), std::string::npos) << gp;
  EXPECT_EQ(gp.find("using 1:"), std::string::npos) << gp;
}

TEST_F(DistributedTrainTest, ASignalToEitherWorkerStopsBoth) {
  const int port = 20000 + (::getpid() + 7) % 20000;
  auto a = worker(0, 1 << 20, port), b = worker(1, 1 << 20, port);
  // once the first update is logged, interrupt rank 1
  for (int i = 0; i < 3000 && !fs::exists(dir() / "run" / "checkpoints" / "ckpt.1.ckpt"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(fs::exists(dir() / "run" / "checkpoints" / "ckpt.1.ckpt")) << read(dir() / "rank0.log");
  b->kill(SIGINT);
  EXPECT_EQ(b->wait(120), 0) << read(dir() / "rank1.log");
  EXPECT_EQ(a->wait(120), 0) << read(dir() / "rank0.log");
  EXPECT_NE(read(dir() / "rank0.log").find("(stopped by a signal)"), std::string::npos) << read(dir() / "rank0.log");
  EXPECT_EQ(summary_of(read(dir() / "rank0.log")).second, summary_of(read(dir() / "rank1.log")).second);
}

}  // namespace
}  // namespace onav
