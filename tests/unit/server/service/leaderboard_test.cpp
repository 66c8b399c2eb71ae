// The leaderboard's statistics against values computed by hand and from tables, and
// ranking real run directories written as onav-server writes them (journal + results.json).
#include "server/service/leaderboard.h"

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "common/check.h"
#include "server/service/journal.h"
#include "tests/support/temp_dir.h"

namespace onav::service {
namespace {

namespace fs = std::filesystem;

TEST(LeaderboardStats, StudentTMatchesTables) {
  EXPECT_NEAR(student_t_p(0.0, 5), 1.0, 1e-12);
  // two-sided P(|T| >= 2), df 10 = 0.073388
  EXPECT_NEAR(student_t_p(2.0, 10), 0.073388, 1e-5);
  EXPECT_NEAR(student_t_p(-2.0, 10), 0.073388, 1e-5);
  // the table's 97.5 % quantile for df 4: p = 0.05
  EXPECT_NEAR(student_t_p(2.776445, 4), 0.05, 1e-5);
  // large df: the normal's 1.959964 -> 0.05
  EXPECT_NEAR(student_t_p(1.959964, 1e7), 0.05, 1e-5);
}

TEST(LeaderboardStats, PairedTTestAndMcNemarByHand) {
  // d = {0, 1, 1, 2, 2}: mean 1.2, sd sqrt(0.7), t = 1.2 / (sqrt(0.7) / sqrt(5)) = 3.2071, df 4
  const PairedTest t = paired_t_test({1, 2, 3, 4, 5}, {1, 1, 2, 2, 3});
  EXPECT_NEAR(t.mean_difference, 1.2, 1e-12);
  EXPECT_NEAR(t.p, 0.0326779, 1e-6);  // 2 * the integral of the t density (df 4) from 3.2071
  EXPECT_EQ(paired_t_test({1, 1}, {1, 1}).p, 1.0);
  EXPECT_EQ(paired_t_test({1, 1, 1}, {0, 0, 0}).p, 0.0);
  // exact McNemar: 2 * P(X <= min(b, c)), X ~ Bin(b + c, 1/2)
  EXPECT_NEAR(mcnemar_exact_p(0, 6), 2.0 / 64, 1e-12);
  EXPECT_NEAR(mcnemar_exact_p(9, 1), 2.0 * 11 / 1024, 1e-12);
  EXPECT_EQ(mcnemar_exact_p(5, 5), 1.0);
  EXPECT_EQ(mcnemar_exact_p(0, 0), 1.0);
}

// a finished run directory: `success[i]` per episode (spl = success * 0.8)
void write_run(const fs::path& dir, const std::string& agent, const std::vector<int>& success,
               const std::string& hash = "abc123", const std::string& mode = "gt") {
  std::vector<EpisodeRecord> records;
  {
    Journal journal(dir, Log::silent());
    for (size_t i = 0; i < success.size(); ++i) {
      EpisodeRecord r;
      r.scene_id = "house.glb";
      r.episode_id = std::to_string(i);
      r.category = "chair";
      r.agent = agent;
      r.server = "h:1";
      r.metrics.success = static_cast<float>(success[i]);
      r.metrics.spl = 0.8f * static_cast<float>(success[i]);
      r.metrics.softspl = 0.5f;
      r.metrics.distance_to_goal = success[i] ? 0.05f : 3.0f;
      journal.append(r);
      records.push_back(r);
    }
  }
  RunIdentity id;
  id.dataset_path = "val.json.gz";
  id.dataset_hash = hash;
  id.server_version = "test";
  id.mode = mode;
  id.agent = agent;
  id.split_episodes = success.size();
  write_results(dir / "results.json", id, records);
}

TEST(Leaderboard, RanksBySplAndMarksWhatDiffersFromTheLeader) {
  onav::testing::TempDir tmp("leaderboard");
  std::vector<int> good(40, 0), same(40, 0), bad(40, 0);
  for (int i = 0; i < 30; ++i) good[static_cast<size_t>(i)] = 1;
  for (int i = 0; i < 29; ++i) same[static_cast<size_t>(i)] = 1;
  same[35] = 1;  // 30 successes, two episodes swapped: not significantly different
  for (int i = 0; i < 4; ++i) bad[static_cast<size_t>(i)] = 1;
  write_run(tmp.path() / "bad", "random", bad);
  write_run(tmp.path() / "good", "starter", good);
  write_run(tmp.path() / "same", "starter-2", same);
  std::vector<LeaderboardEntry> entries;
  for (const char* r : {"bad", "good", "same"}) entries.push_back(read_entry(tmp.path() / r));
  const std::vector<LeaderboardEntry> ranked = rank(entries);
  ASSERT_EQ(ranked.size(), 3u);
  EXPECT_EQ(ranked[2].agent, "random");
  EXPECT_NEAR(ranked[0].success.mean, 0.75, 1e-9);
  EXPECT_NEAR(ranked[2].spl.mean, 0.8 * 4 / 40, 1e-6);
  EXPECT_FALSE(ranked[0].differs);
  EXPECT_FALSE(ranked[1].differs);
  EXPECT_TRUE(ranked[2].differs);
  EXPECT_NEAR(ranked[2].success_p, mcnemar_exact_p(26, 0), 1e-12);
  EXPECT_LT(ranked[2].spl_test.p, 1e-6);
  EXPECT_NEAR(ranked[1].success_p, 1.0, 1e-12);  // one each way

  const std::string md = leaderboard_markdown(ranked);
  EXPECT_NE(md.find("| 1 | **starter"), std::string::npos) << md;
  EXPECT_NE(md.find("| 3 | random |"), std::string::npos) << md;
  const std::string html = leaderboard_html(ranked);
  EXPECT_NE(html.find("<tr class=\"differs\">"), std::string::npos);
  EXPECT_NE(html.find("addEventListener('click'"), std::string::npos);
  EXPECT_NE(leaderboard_json(ranked).find("\"differs_from_leader\": true"), std::string::npos);
}

TEST(Leaderboard, NeverMixesSplitsModesOrEpisodes) {
  onav::testing::TempDir tmp("leaderboard");
  write_run(tmp.path() / "a", "a", {1, 0, 1});
  write_run(tmp.path() / "other-split", "b", {1, 0, 1}, "fff999");
  write_run(tmp.path() / "other-mode", "c", {1, 0, 1}, "abc123", "challenge");
  write_run(tmp.path() / "fewer", "d", {1, 0});
  const auto error_of = [&](const char* other) {
    try {
      rank({read_entry(tmp.path() / "a"), read_entry(tmp.path() / other)});
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error_of("other-split").find("different splits"), std::string::npos) << error_of("other-split");
  EXPECT_NE(error_of("other-mode").find("different modes (challenge and gt)"), std::string::npos);
  EXPECT_NE(error_of("fewer").find("different episodes (2 and 3 recorded)"), std::string::npos) << error_of("fewer");
  // a directory that is not a finished run is named
  try {
    read_entry(tmp.path() / "missing");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing/results.json: cannot read"), std::string::npos) << e.what();
  }
}

TEST(Leaderboard, ABaselineComparisonFailsOnlyWhatIsSignificantlyWorse) {
  onav::testing::TempDir tmp("leaderboard");
  std::vector<int> baseline(40, 0), worse(40, 0), better(40, 0), noise(40, 0);
  for (size_t i = 0; i < 20; ++i) baseline[i] = 1;
  for (size_t i = 0; i < 3; ++i) worse[i] = 1;    // 17 fewer successes
  for (size_t i = 0; i < 35; ++i) better[i] = 1;  // 15 more
  noise = baseline;
  noise[0] = 0;  // one fewer: lower, not significantly
  write_run(tmp.path() / "baseline", "starter", baseline);
  write_run(tmp.path() / "worse", "random", worse);
  write_run(tmp.path() / "better", "next", better);
  write_run(tmp.path() / "noise", "retrain", noise);
  write_run(tmp.path() / "fewer", "short", {1, 0});
  const LeaderboardEntry base = read_entry(tmp.path() / "baseline");

  const BaselineComparison w = compare_to_baseline(base, read_entry(tmp.path() / "worse"));
  EXPECT_TRUE(w.worse());
  EXPECT_TRUE(w.spl_worse);
  EXPECT_TRUE(w.success_worse);
  EXPECT_NEAR(w.success_difference, -17.0 / 40, 1e-9);
  EXPECT_NEAR(w.success_p, mcnemar_exact_p(17, 0), 1e-12);
  EXPECT_EQ(w.spl.n, 40u);

  const BaselineComparison b = compare_to_baseline(base, read_entry(tmp.path() / "better"));
  EXPECT_FALSE(b.worse());  // significant, but better
  EXPECT_LT(b.success_p, 0.05);

  const BaselineComparison n = compare_to_baseline(base, read_entry(tmp.path() / "noise"));
  EXPECT_FALSE(n.worse());
  EXPECT_LT(n.spl_difference, 0);
  EXPECT_NEAR(n.success_p, 1.0, 1e-12);

  const BaselineComparison same = compare_to_baseline(base, base);
  EXPECT_FALSE(same.worse());
  EXPECT_EQ(same.spl.p, 1.0);
  // a stricter alpha lets the 17-episode drop fail still, and refuses what is not comparable
  EXPECT_TRUE(compare_to_baseline(base, read_entry(tmp.path() / "worse"), 1e-4).worse());
  EXPECT_THROW(compare_to_baseline(base, read_entry(tmp.path() / "fewer")), Error);
  EXPECT_THROW(compare_to_baseline(base, base, 0.0), Error);
}

}  // namespace
}  // namespace onav::service
