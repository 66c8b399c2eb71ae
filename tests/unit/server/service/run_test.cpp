// One run of a split, played in process through service::Run and service::play: the oracle
// proves the path right (every episode succeeds, the run directory holds journal, traces and
// results.json), a run resumes where it stopped with each episode recorded once, an episode
// that cannot be played is a failure in the denominator and counted, and the baselines (the same
// ones onav-agent plays) score below the oracle. onav-server's handler resumes such a directory.
#include "server/service/run.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "agent/baselines/baselines.h"
#include "common/check.h"
#include "common/hash.h"
#include "server/service/handler.h"
#include "server/sim/renderer.h"
#include "server/task/oracle.h"
#include "tests/integration/test_split.h"

namespace onav::service {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

class RunTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    split_ = new testing::TestSplit(testing::cached_split(ONAV_TEST_CACHE_DIR, 8, 5));
    renderer_ = new sim::Renderer({}, Log::silent());
  }
  static void TearDownTestSuite() {
    delete renderer_;
    delete split_;
  }
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("onav-run-test-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  RunOptions options(const fs::path& split = {}) const {
    RunOptions o;
    o.split = split.empty() ? split_->split() : split;
    o.scenes = split_->scenes();
    o.run_dir = dir_ / "run";
    o.config = task::config_for(Mode::kChallenge);
    return o;
  }

  static json results(const fs::path& run_dir) {
    std::ifstream in(run_dir / "results.json");
    return json::parse(in);
  }

  static testing::TestSplit* split_;
  static sim::Renderer* renderer_;
  fs::path dir_;
};
testing::TestSplit* RunTest::split_ = nullptr;
sim::Renderer* RunTest::renderer_ = nullptr;

TEST_F(RunTest, TheOracleWritesAWholeRunDirectory) {
  RunOptions o = options();
  o.trace = true;
  service::Run run(o, Log::silent());
  task::Environment env(o.config, renderer_);
  std::unique_ptr<Agent> oracle = task::make_oracle(&env);
  size_t seen = 0;
  const std::vector<EpisodeRecord> made =
      play(&run, oracle.get(), &env, [&](const EpisodeRecord&, size_t done, size_t total) {
        ++seen;
        EXPECT_EQ(done, seen);
        EXPECT_EQ(total, 8u);
      });
  ASSERT_EQ(made.size(), 8u);
  EXPECT_TRUE(run.complete());
  EXPECT_EQ(run.available(), 0u);
  for (const EpisodeRecord& r : made) {
    EXPECT_FALSE(r.failed) << r.episode_id << ": " << r.reason;
    EXPECT_EQ(r.metrics.success, 1.0f) << r.episode_id;
    EXPECT_EQ(r.agent, "oracle");
    EXPECT_EQ(r.session, "in-process");
    EXPECT_TRUE(fs::exists(o.run_dir / "traces" / (episode_key(r.scene_id, r.episode_id) + ".jsonl")));
    // the trace's SGE is the ground truth's, observed every step
    const TraceFile t = read_trace(o.run_dir / "traces" / (episode_key(r.scene_id, r.episode_id) + ".jsonl"));
    EXPECT_EQ(static_cast<int>(t.steps.size()), r.metrics.steps);
  }
  run.write_results();
  const json j = results(o.run_dir);
  EXPECT_EQ(j["episodes"], 8);
  EXPECT_EQ(j["complete"], true);
  EXPECT_EQ(j["unplayable_episodes"], 0);
  EXPECT_EQ(j["success"]["mean"], 1.0);
  EXPECT_EQ(j["identity"]["agent"], "oracle");
  EXPECT_NE(results_table(o.run_dir).find("all"), std::string::npos);
}

TEST_F(RunTest, AResumedRunRecordsEachEpisodeOnce) {
  RunOptions first = options();
  first.max_episodes = 3;
  {
    service::Run run(first, Log::silent());
    task::Environment env(first.config, renderer_);
    std::unique_ptr<Agent> forward = agent::make_forward();
    EXPECT_EQ(play(&run, forward.get(), &env).size(), 3u);
  }
  // the whole split over the same directory: only the five left are played
  const RunOptions all = options();
  service::Run run(all, Log::silent());
  EXPECT_EQ(run.available(), 5u);
  EXPECT_FALSE(run.complete());
  // onav-server's handler sees the same run
  {
    ServiceOptions s;
    s.split = all.split;
    s.scenes = all.scenes;
    s.run_dir = all.run_dir;
    s.server_id = "test";
    RequestHandler handler(s, renderer_, Log::silent());
    EXPECT_EQ(handler.available_episodes(), 5u);
    EXPECT_EQ(handler.run().records().size(), 3u);
  }
  task::Environment env(all.config, renderer_);
  std::unique_ptr<Agent> oracle = task::make_oracle(&env);
  EXPECT_EQ(play(&run, oracle.get(), &env).size(), 5u);
  EXPECT_TRUE(run.complete());
  std::map<std::string, int> times;
  for (const EpisodeRecord& r : run.records()) ++times[episode_key(r.scene_id, r.episode_id)];
  EXPECT_EQ(times.size(), 8u);
  for (const auto& [key, n] : times) EXPECT_EQ(n, 1) << key;
  EXPECT_EQ(run.journal().duplicate_records(), 0);
}

TEST_F(RunTest, AnUnplayableEpisodeIsAFailureInTheDenominator) {
  // one start far off the house: not near the navmesh
  task::Dataset d = task::read_dataset(split_->split());
  d.episodes[1].start_position = Eigen::Vector3f(500, 0, 500);
  const fs::path split = dir_ / "off.json.gz";
  task::write_dataset(d, split);
  const RunOptions o = options(split);
  service::Run run(o, Log::silent());
  task::Environment env(o.config, renderer_);
  std::unique_ptr<Agent> oracle = task::make_oracle(&env);
  const std::vector<EpisodeRecord> made = play(&run, oracle.get(), &env);
  ASSERT_EQ(made.size(), 8u);
  const EpisodeRecord& bad = made[1];
  EXPECT_EQ(bad.episode_id, d.episodes[1].episode_id);
  EXPECT_TRUE(bad.failed);
  EXPECT_EQ(bad.failure_mode, kUnplayable);
  EXPECT_NE(bad.reason.find("not near the navmesh"), std::string::npos) << bad.reason;
  run.write_results();
  const json j = results(o.run_dir);
  EXPECT_EQ(j["episodes"], 8);
  EXPECT_EQ(j["unplayable_episodes"], 1);
  EXPECT_EQ(j["failed_episodes"], 1);
  EXPECT_NEAR(j["success"]["mean"].get<double>(), 7.0 / 8.0, 1e-9) << "in the denominator, scored 0";
}

TEST_F(RunTest, TheBaselinesScoreBelowTheOracle) {
  for (const char* name : {"random", "forward"}) {
    RunOptions o = options();
    o.run_dir = dir_ / name;
    o.max_episodes = 6;
    service::Run run(o, Log::silent());
    task::Environment env(o.config, renderer_);
    std::unique_ptr<Agent> agent = agent::make_baseline(name, 1, 0.01f);
    play(&run, agent.get(), &env);
    const Summary s = summarise(run.records());
    EXPECT_EQ(s.episodes, 6u);
    EXPECT_LT(s.spl.mean, 0.95) << name;
  }
  EXPECT_THROW(agent::make_baseline("clever", 0, 0.01f), Error);
}

TEST_F(RunTest, AnAgentThatRefusesTheSessionCostsNoEpisode) {
  struct Refuser : Agent {
    std::string name() const override { return "refuser"; }
    void begin(const SessionInfo& s) override {
      EXPECT_FALSE(s.semantics) << "challenge mode announces no semantics";
      throw Error("refuser: no");
    }
    void reset(const SessionInfo&, const EpisodeInfo&, const Observation&) override {}
    Action act(const Observation&) override { return Action::kStop; }
  } refuser;
  const RunOptions o = options();
  service::Run run(o, Log::silent());
  task::Environment env(o.config, renderer_);
  EXPECT_THROW(play(&run, &refuser, &env), Error);
  EXPECT_EQ(run.available(), 8u);
  EXPECT_TRUE(run.records().empty());
}

TEST_F(RunTest, InProcessAgentsAreToldWhatRemoteOnesAre) {
  // an agent that keeps what each reset told it and stops at once
  struct Recorder : Agent {
    std::vector<EpisodeInfo> seen;
    std::string name() const override { return "recorder"; }
    void reset(const SessionInfo&, const EpisodeInfo& e, const Observation&) override { seen.push_back(e); }
    Action act(const Observation&) override { return Action::kStop; }
  };
  for (const Mode mode : {Mode::kChallenge, Mode::kGt}) {
    RunOptions o = options();
    o.run_dir = dir_ / ("run-" + std::string(mode_name(mode)));
    o.config = task::config_for(mode);
    o.max_episodes = 3;
    service::Run run(o, Log::silent());
    task::Environment env(o.config, renderer_);
    Recorder recorder;
    play(&run, &recorder, &env);
    ASSERT_EQ(recorder.seen.size(), 3u);
    for (size_t i = 0; i < 3; ++i) {
      const EpisodeInfo& e = recorder.seen[i];
      // the handle the handler sends, and what the agent seeds from
      EXPECT_EQ(e.handle, run.handle(i));
      EXPECT_EQ(episode_seed(7, e), 7 ^ fnv1a64(e.handle));
      EXPECT_EQ(e.index, static_cast<int>(i));
      if (mode == Mode::kChallenge) {
        EXPECT_TRUE(e.episode_id.empty());
        EXPECT_TRUE(e.scene_id.empty());
        EXPECT_TRUE(e.object_category.empty());
      } else {
        EXPECT_EQ(e.episode_id, run.episode(i).episode_id);
        EXPECT_EQ(e.scene_id, run.episode(i).scene_id);
      }
    }
    // the run directory keeps every name, server side
    for (const EpisodeRecord& r : run.records()) {
      EXPECT_FALSE(r.episode_id.empty());
      EXPECT_FALSE(r.scene_id.empty());
      EXPECT_FALSE(r.category.empty());
    }
  }
  // handles depend on the episode and the split alone: a second run directory agrees
  RunOptions o = options();
  o.run_dir = dir_ / "again";
  service::Run again(o, Log::silent());
  RunOptions first = options();
  first.run_dir = dir_ / "run-challenge";
  service::Run before(first, Log::silent());
  for (size_t i = 0; i < again.size(); ++i) EXPECT_EQ(again.handle(i), before.handle(i));
}

// Sharded evaluation: three servers' runs of shards 0/3, 1/3 and 2/3 (here in process) cover
// the split in contiguous blocks, each episode in one shard; merge_shards joins them into the
// results one run of the whole split gives, and refuses overlaps, gaps, unfinished shards, runs
// that are not shards and a directory that already holds a journal.
TEST_F(RunTest, ShardsCoverTheSplitOnceAndMergeIntoOneRun) {
  const auto run_shard = [&](size_t index, size_t count, const fs::path& dir, int max_episodes = -1) {
    RunOptions o = options();
    o.run_dir = dir;
    o.shard_index = index;
    o.shard_count = count;
    service::Run run(o, Log::silent());
    task::Environment env(o.config, renderer_);
    if (max_episodes >= 0) {
      // an unfinished shard: start and record only some of its episodes
      for (int i = 0; i < max_episodes; ++i) {
        const std::optional<size_t> next = run.start_next(&env, Player{"forward", "in-process"});
        ASSERT_TRUE(next.has_value());
        while (!env.done()) env.step(Action::kStop);
        run.record(*next, env, Player{"forward", "in-process"}, "", "", 0.0);
      }
      run.write_results();
      return;
    }
    std::unique_ptr<Agent> agent = agent::make_baseline("forward", 1, 0.05f);
    play(&run, agent.get(), &env);
    run.write_results();
  };
  std::vector<fs::path> dirs;
  std::set<std::string> seen;
  for (size_t i = 0; i < 3; ++i) {
    dirs.push_back(dir_ / ("shard-" + std::to_string(i)));
    run_shard(i, 3, dirs.back());
    const json r = results(dirs.back());
    EXPECT_EQ(r["split_episodes"], i == 0 ? 2u : 3u) << "8 episodes in blocks [0, 2), [2, 5), [5, 8)";
    EXPECT_TRUE(r["complete"].get<bool>());
    EXPECT_EQ(r["shard"]["index"], i);
    EXPECT_EQ(r["shard"]["split_episodes"], 8u);
    for (const EpisodeRecord& rec : read_journal_records(dirs.back()))
      EXPECT_TRUE(seen.insert(episode_key(rec.scene_id, rec.episode_id)).second) << "an episode in two shards";
  }
  EXPECT_EQ(seen.size(), 8u);

  EXPECT_EQ(merge_shards({dirs[2], dirs[0], dirs[1]}, dir_ / "merged"), 8u);
  const json merged = results(dir_ / "merged");
  EXPECT_TRUE(merged["complete"].get<bool>());
  EXPECT_EQ(merged["episodes"], 8u);
  EXPECT_EQ(merged["split_episodes"], 8u);
  EXPECT_FALSE(merged.contains("shard"));
  EXPECT_EQ(merged["merged_from"].size(), 3u);
  EXPECT_EQ(merged["identity"]["agent"], "forward");
  EXPECT_EQ(merged["identity"]["dataset_hash"], results(dirs[0])["identity"]["dataset_hash"]);
  EXPECT_EQ(read_journal_records(dir_ / "merged").size(), 8u);

  const auto error_of = [&](const std::vector<fs::path>& shards, const fs::path& out) {
    try {
      merge_shards(shards, out);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error_of({dirs[0], dirs[1], dirs[1]}, dir_ / "m1").find("an overlap"), std::string::npos);
  EXPECT_NE(error_of({dirs[0], dirs[2]}, dir_ / "m2").find("shard 1/3 is missing"), std::string::npos)
      << error_of({dirs[0], dirs[2]}, dir_ / "m2");
  EXPECT_NE(error_of(dirs, dir_ / "merged").find("exists: merge into a new directory"), std::string::npos);
  run_shard(1, 3, dir_ / "unfinished", 1);
  EXPECT_NE(error_of({dirs[0], dir_ / "unfinished", dirs[2]}, dir_ / "m3").find("is not finished (1 of 3"),
            std::string::npos)
      << error_of({dirs[0], dir_ / "unfinished", dirs[2]}, dir_ / "m3");
  EXPECT_NE(error_of({dir_ / "merged"}, dir_ / "m4").find("not a shard's run"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir_ / "m1" / "results.json"));
  // a shard index beyond its count is refused when the run opens
  RunOptions bad = options();
  bad.run_dir = dir_ / "bad";
  bad.shard_index = 3;
  bad.shard_count = 3;
  EXPECT_THROW(service::Run(bad, Log::silent()), Error);
}

}  // namespace
}  // namespace onav::service
