// The leaderboard (onav-leaderboard): finished run directories of one split ranked by SPL, each
// entry tested against the leader on the same episodes, as the paper bolds its tables: a paired
// t-test on SPL and McNemar's exact test on success. Runs of different splits (dataset hash),
// modes or episode sets are never mixed. Written as markdown, a static HTML page (sortable by
// any column, no network) and JSON.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "server/service/results.h"

namespace onav::service {

// Two-sided p-values (exact, no normal approximation):
// Student's t with `df` degrees of freedom: P(|T| >= |t|).
double student_t_p(double t, double df);
// A paired t-test of a - b (same length, >= 2 pairs): p, and the mean difference. Identical
// pairs throughout (zero variance) give p = 1 when the mean difference is 0, else 0.
struct PairedTest {
  double mean_difference = 0;
  double p = 1;
  size_t n = 0;
};
PairedTest paired_t_test(const std::vector<double>& a, const std::vector<double>& b);
// McNemar's exact test on paired successes: b = episodes only the first succeeds on, c = only
// the second; p = min(1, 2 P(X <= min(b, c))), X ~ Binomial(b + c, 1/2).
double mcnemar_exact_p(int b, int c);

// One run directory, read: its results.json and its journal (the per-episode scores).
struct LeaderboardEntry {
  std::filesystem::path run_dir;
  std::string agent, mode, dataset_hash, dataset_path, server_version;
  std::string entry;  // results.json's identity.entry (the organiser's name: the image), else the agents
  std::string date;   // when the run finished (results.json's finished_at, else its mtime), UTC
  std::map<std::string, GroupSummary> by_category;  // the journal's episodes per goal category
  size_t episodes = 0, split_episodes = 0;
  bool complete = false;
  Stat success, spl, softspl;
  // per episode key: success and spl as the summary scores them (an episode cut short: 0)
  std::map<std::string, std::pair<double, double>> scores;
  // against the leader on the same episodes (the leader itself: p = 1)
  PairedTest spl_test;
  double success_p = 1;
  bool differs = false;  // either p < 0.05
};

// Reads a finished run directory. Throws onav::Error naming the file and what is wrong.
LeaderboardEntry read_entry(const std::filesystem::path& run_dir);

// Ranks entries by SPL (then success) and tests each against the leader. Throws onav::Error
// naming both runs when two differ in dataset hash, mode, or their set of episodes.
std::vector<LeaderboardEntry> rank(std::vector<LeaderboardEntry> entries);

// A candidate run against a stored baseline of the same episodes (leaderboard-style CI,
// docker/ci/evaluate): worse on SPL when its mean is lower and the paired t-test's p < alpha,
// worse on success when its mean is lower and McNemar's exact p < alpha. Throws as rank() does
// when the two are not of one split, mode and set of episodes.
struct BaselineComparison {
  PairedTest spl;                   // baseline - candidate, per episode
  double success_p = 1;
  double spl_difference = 0;        // candidate's mean - baseline's
  double success_difference = 0;
  bool spl_worse = false, success_worse = false;
  bool worse() const { return spl_worse || success_worse; }
};
BaselineComparison compare_to_baseline(const LeaderboardEntry& baseline, LeaderboardEntry candidate, double alpha = 0.05);

// The entry's name in a table: its entry, with the agents' names when they differ from it.
std::string entry_label(const LeaderboardEntry& e);

// The ranked table: markdown, a standalone HTML page, JSON. Each also gives success per goal
// category for every entry (markdown: a table; HTML: a bar chart in SVG).
std::string leaderboard_markdown(const std::vector<LeaderboardEntry>& ranked);
std::string leaderboard_html(const std::vector<LeaderboardEntry>& ranked);
std::string leaderboard_json(const std::vector<LeaderboardEntry>& ranked);

}  // namespace onav::service
