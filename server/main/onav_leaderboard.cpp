// onav-leaderboard: finished run directories of one split ranked by SPL, each entry tested
// against the leader on the same episodes (server/service/leaderboard.h).
//   onav-leaderboard RUN_DIR... --out DIR   writes DIR/leaderboard.md, index.html, leaderboard.json
// and prints the markdown table.
//   onav-leaderboard RUN_DIR --baseline BASELINE_DIR [--alpha 0.05] [--out DIR]
// leaderboard-style CI (docker/ci/evaluate): prints both runs' table and the verdict, and exits
// 3 when RUN_DIR is significantly worse than the baseline on success or SPL (paired tests on
// the same episodes), 0 when not.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "common/check.h"
#include "common/file.h"
#include "server/service/leaderboard.h"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  CLI::App app("onav-leaderboard: rank finished run directories of one split (paired tests against the leader)");
  std::vector<std::string> runs;
  std::string out;
  app.add_option("run_dirs", runs, "finished run directories (results.json + episodes.jsonl)")->required();
  CLI::Option* out_option =
      app.add_option("--out", out, "the directory to write leaderboard.md, index.html and leaderboard.json to");
  std::string baseline;
  double alpha = 0.05;
  CLI::Option* baseline_option = app.add_option(
      "--baseline", baseline, "a stored run of the same split: exit 3 when the one run is significantly worse than it");
  app.add_option("--alpha", alpha, "the tests' significance level with --baseline")
      ->capture_default_str()
      ->check(CLI::Range(1e-6, 0.5))
      ->needs(baseline_option);
  CLI11_PARSE(app, argc, argv);
  if (baseline_option->count() == 0 && out_option->count() == 0) {
    std::fprintf(stderr, "onav-leaderboard: --out DIR is required (or --baseline DIR to compare one run)\n");
    return 2;
  }
  if (baseline_option->count() > 0 && runs.size() != 1) {
    std::fprintf(stderr, "onav-leaderboard: --baseline compares one run directory, not %zu\n", runs.size());
    return 2;
  }
  // the table as markdown (returned), and, with --out, the three files
  const auto write_board = [&](const std::vector<onav::service::LeaderboardEntry>& ranked) {
    const std::string md = onav::service::leaderboard_markdown(ranked);
    if (!out.empty()) {
      fs::create_directories(out);
      onav::write_file_atomically(fs::path(out) / "leaderboard.md", md);
      onav::write_file_atomically(fs::path(out) / "index.html", onav::service::leaderboard_html(ranked));
      onav::write_file_atomically(fs::path(out) / "leaderboard.json", onav::service::leaderboard_json(ranked));
    }
    return md;
  };
  try {
    if (baseline_option->count() > 0) {
      const onav::service::LeaderboardEntry base = onav::service::read_entry(baseline);
      const onav::service::LeaderboardEntry run = onav::service::read_entry(runs.front());
      const onav::service::BaselineComparison c = onav::service::compare_to_baseline(base, run, alpha);
      std::fputs(write_board(onav::service::rank({base, run})).c_str(), stdout);
      std::printf("\n%s against the baseline %s (%zu paired episodes, alpha %.3g):\n", runs.front().c_str(),
                  baseline.c_str(), c.spl.n, alpha);
      std::printf("  SPL     %+.4f (paired t-test p = %.4g)%s\n", c.spl_difference, c.spl.p,
                  c.spl_worse ? "  WORSE" : "");
      std::printf("  success %+.4f (McNemar exact p = %.4g)%s\n", c.success_difference, c.success_p,
                  c.success_worse ? "  WORSE" : "");
      std::printf("%s\n", c.worse() ? "FAIL: significantly worse than the baseline" : "PASS: not significantly worse");
      return c.worse() ? 3 : 0;
    }
    std::vector<onav::service::LeaderboardEntry> entries;
    for (const std::string& r : runs) entries.push_back(onav::service::read_entry(r));
    std::fputs(write_board(onav::service::rank(std::move(entries))).c_str(), stdout);
  } catch (const onav::Error& e) {
    std::fprintf(stderr, "onav-leaderboard: %s\n", e.what());
    return 1;
  } catch (const fs::filesystem_error& e) {
    std::fprintf(stderr, "onav-leaderboard: %s\n", e.what());
    return 1;
  }
  return 0;
}
