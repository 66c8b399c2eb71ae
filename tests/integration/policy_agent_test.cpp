// The paper's agent end to end: onav-agent writes fresh checkpoints, then plays a real
// onav-server over real DDS on loopback with them: gt mode with the server's semantics,
// challenge mode with a RedNet segmenter, a run that replays exactly, and sessions the agent
// refuses before they cost an episode.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <memory>

#include "server/service/journal.h"
#include "tests/integration/process.h"
#include "tests/integration/test_split.h"

namespace onav {
namespace {

namespace fs = std::filesystem;
using service::EpisodeRecord;
using testing::Process;

constexpr int kEpisodes = 4;

class PolicyAgentTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    testing::use_repo_dds_config(ONAV_DDS_CONFIG);
    split_ = new testing::TestSplit(testing::cached_split(ONAV_TEST_CACHE_DIR, kEpisodes, 9));
  }
  static void TearDownTestSuite() { delete split_; }
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("onav-policy-agent-it-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    domain_ = testing::test_domain();
  }
  void TearDown() override {
    if (HasFailure()) testing::print_logs(dir_);
    processes_.clear();
    if (!HasFailure()) fs::remove_all(dir_);
  }

  Process* start(const std::string& binary, const std::vector<std::string>& args, const std::string& log) {
    processes_.push_back(std::make_unique<Process>(binary, args, dir_ / (log + ".log")));
    return processes_.back().get();
  }
  // runs onav-agent to completion (checkpoint writing and the like)
  std::string run_agent(const std::vector<std::string>& args, const std::string& log) {
    Process* p = start(ONAV_AGENT_BIN, args, log);
    EXPECT_EQ(p->wait(120), 0) << p->output();
    return p->output();
  }
  Process* server(const fs::path& run, const std::string& mode, std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"--split", split_->split().string(), "--scenes", split_->scenes().string(),
                                     "--out",   run.string(),             "--domain", std::to_string(domain_),
                                     "--mode",  mode};
    args.insert(args.end(), extra.begin(), extra.end());
    return start(ONAV_SERVER_BIN, args, "server-" + run.filename().string());
  }
  Process* agent(const std::string& log, std::vector<std::string> extra) {
    std::vector<std::string> args = {"play", "--domain", std::to_string(domain_), "--seed", "3", "--threads", "1"};
    args.insert(args.end(), extra.begin(), extra.end());
    return start(ONAV_AGENT_BIN, args, log);
  }
  static std::vector<EpisodeRecord> records(const fs::path& run) {
    std::vector<EpisodeRecord> out;
    std::ifstream in(run / "episodes.jsonl");
    for (std::string line; std::getline(in, line);) out.push_back(service::record_from_json(line));
    std::sort(out.begin(), out.end(), [](const EpisodeRecord& a, const EpisodeRecord& b) {
      return service::episode_key(a.scene_id, a.episode_id) < service::episode_key(b.scene_id, b.episode_id);
    });
    return out;
  }
  std::string checkpoint(const std::string& name, std::vector<std::string> extra = {}) {
    const std::string file = (dir_ / name).string();
    std::vector<std::string> args = {"init-checkpoint", file, "--seed", "21"};
    args.insert(args.end(), extra.begin(), extra.end());
    run_agent(args, "init-" + name);
    return file;
  }

  static testing::TestSplit* split_;
  fs::path dir_;
  uint32_t domain_ = 0;
  std::vector<std::unique_ptr<Process>> processes_;
};

testing::TestSplit* PolicyAgentTest::split_ = nullptr;

TEST_F(PolicyAgentTest, AFreshCheckpointPlaysTheSplitWithTheServersSemanticsAndReplaysExactly) {
  const std::string ckpt = checkpoint("six.ckpt");
  std::vector<std::vector<EpisodeRecord>> runs;
  for (const char* name : {"a", "b"}) {
    const fs::path run = dir_ / name;
    Process* s = server(run, "gt");
    Process* a = agent(std::string("agent-") + name, {"--checkpoint", ckpt, "--gt-semantics"});
    ASSERT_EQ(a->wait(240), 0) << a->output();
    ASSERT_EQ(s->wait(30), 0) << s->output();
    const std::string out = a->output();
    EXPECT_NE(out.find("head act, semantics from the server's ground truth, sampled, seed 3"), std::string::npos) << out;
    EXPECT_NE(out.find("policy: " + std::to_string(kEpisodes) + " episodes"), std::string::npos) << out;
    EXPECT_NE(out.find("act p50"), std::string::npos);
    runs.push_back(records(run));
  }
  // every episode played to its end (STOP or the step limit), by the policy
  ASSERT_EQ(runs[0].size(), static_cast<size_t>(kEpisodes));
  for (const EpisodeRecord& r : runs[0]) {
    EXPECT_FALSE(r.failed) << r.episode_id << ": " << r.reason;
    EXPECT_EQ(r.agent, "policy");
    EXPECT_GE(r.metrics.steps, 1);
    EXPECT_LE(r.metrics.steps, 500);
  }
  // the same seed, the same actions: every episode's path the same in both runs
  ASSERT_EQ(runs[1].size(), runs[0].size());
  for (size_t i = 0; i < runs[0].size(); ++i) {
    EXPECT_EQ(runs[1][i].episode_id, runs[0][i].episode_id);
    EXPECT_EQ(runs[1][i].metrics.steps, runs[0][i].metrics.steps) << runs[0][i].episode_id;
    EXPECT_EQ(runs[1][i].metrics.path_length, runs[0][i].metrics.path_length) << runs[0][i].episode_id;
    EXPECT_EQ(runs[1][i].metrics.distance_to_goal, runs[0][i].metrics.distance_to_goal) << runs[0][i].episode_id;
  }
}

TEST_F(PolicyAgentTest, TheTetheredPolicyPlaysTheChallengeWithASegmenter) {
  const std::string ckpt = checkpoint("tethered.ckpt", {"--tether"});
  const std::string seg = (dir_ / "rednet18.ckpt").string();
  EXPECT_NE(run_agent({"init-segmenter", seg, "--backbone", "18", "--seed", "2"}, "init-seg").find("RedNet ResNet-18"),
            std::string::npos);
  EXPECT_NE(run_agent({"describe", "--segmenter", seg}, "describe-seg").find("weights_sha256: "), std::string::npos);
  const fs::path run = dir_ / "challenge";
  Process* s = server(run, "challenge");
  Process* a = agent("agent", {"--checkpoint", ckpt, "--segmenter", seg, "--name", "tethered+rednet"});
  ASSERT_EQ(a->wait(300), 0) << a->output();
  ASSERT_EQ(s->wait(30), 0) << s->output();
  EXPECT_NE(a->output().find("head tether, semantics from segmenter " + seg + " (ResNet-18, base 64, 640x480)"), std::string::npos)
      << a->output();
  const std::vector<EpisodeRecord> rs = records(run);
  ASSERT_EQ(rs.size(), static_cast<size_t>(kEpisodes));
  for (const EpisodeRecord& r : rs) {
    EXPECT_FALSE(r.failed) << r.episode_id << ": " << r.reason;
    EXPECT_EQ(r.agent, "tethered+rednet");
  }
}

TEST_F(PolicyAgentTest, ASessionThePolicyCannotPlayIsRefusedBeforeItCostsAnEpisode) {
  const std::string ckpt = checkpoint("six.ckpt");
  const fs::path run = dir_ / "refused";
  Process* s = server(run, "challenge", {"--actions", "4"});
  // 6 actions against a 4-action server, and no semantics to take in challenge mode
  Process* a = agent("actions", {"--checkpoint", ckpt, "--segmenter", (dir_ / "none.ckpt").string()});
  EXPECT_EQ(a->wait(60), 1);
  EXPECT_NE(a->output().find("none.ckpt: no such checkpoint file"), std::string::npos) << a->output();
  Process* b = agent("actions", {"--checkpoint", ckpt});
  EXPECT_EQ(b->wait(60), 3);  // a refusal: no retry would change it
  EXPECT_NE(b->output().find("the policy has 6 actions but the server's session uses 4"), std::string::npos)
      << b->output();
  const std::string four = checkpoint("four.ckpt", {"--actions", "4"});
  Process* c = agent("semantics", {"--checkpoint", four});
  EXPECT_EQ(c->wait(60), 3);
  EXPECT_NE(c->output().find("sends no semantics (challenge mode): the policy needs --segmenter FILE"),
            std::string::npos)
      << c->output();
  // nothing was recorded: every episode is still there for a working agent
  EXPECT_FALSE(fs::exists(run / "episodes.jsonl") && fs::file_size(run / "episodes.jsonl") > 0);
  Process* d = agent("forward", {"--baseline", "random", "--stop-probability", "0.3"});
  EXPECT_EQ(d->wait(120), 0) << d->output();
  EXPECT_EQ(s->wait(30), 0) << s->output();
  EXPECT_EQ(records(run).size(), static_cast<size_t>(kEpisodes));
  EXPECT_NE(s->output().find("agent policy: cannot play this run: "), std::string::npos) << s->output();
}

TEST_F(PolicyAgentTest, WithStopOnRefusalTheServerEndsARunItsAgentCannotPlayWithTheReason) {
  const std::string four = checkpoint("four.ckpt", {"--actions", "4"});
  const fs::path run = dir_ / "stopped";
  Process* s = server(run, "challenge", {"--actions", "4", "--stop-on-refusal"});
  Process* a = agent("semantics", {"--checkpoint", four, "--name", "gt-only"});
  EXPECT_EQ(a->wait(60), 3) << a->output();
  EXPECT_EQ(s->wait(30), 4) << s->output();
  EXPECT_NE(s->output().find("agent gt-only: cannot play this run: the server's session sends no semantics"),
            std::string::npos)
      << s->output();
  EXPECT_FALSE(fs::exists(run / "episodes.jsonl") && fs::file_size(run / "episodes.jsonl") > 0);
}

}  // namespace
}  // namespace onav
