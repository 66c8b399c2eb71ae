// onav-leaderboard: finished run directories of one split ranked by SPL, each entry tested
// against the leader on the same episodes (server/service/leaderboard.h).
//   onav-leaderboard RUN_DIR... --out DIR   writes DIR/leaderboard.md, index.html, leaderboard.json
// and prints the markdown table.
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
  app.add_option("--out", out, "the directory to write leaderboard.md, index.html and leaderboard.json to")->required();
  CLI11_PARSE(app, argc, argv);
  try {
    std::vector<onav::service::LeaderboardEntry> entries;
    for (const std::string& r : runs) entries.push_back(onav::service::read_entry(r));
    const auto ranked = onav::service::rank(std::move(entries));
    fs::create_directories(out);
    const std::string md = onav::service::leaderboard_markdown(ranked);
    onav::write_file_atomically(fs::path(out) / "leaderboard.md", md);
    onav::write_file_atomically(fs::path(out) / "index.html", onav::service::leaderboard_html(ranked));
    onav::write_file_atomically(fs::path(out) / "leaderboard.json", onav::service::leaderboard_json(ranked));
    std::fputs(md.c_str(), stdout);
  } catch (const onav::Error& e) {
    std::fprintf(stderr, "onav-leaderboard: %s\n", e.what());
    return 1;
  } catch (const fs::filesystem_error& e) {
    std::fprintf(stderr, "onav-leaderboard: %s\n", e.what());
    return 1;
  }
  return 0;
}
