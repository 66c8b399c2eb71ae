// onav-server: serves a split to agents over DDS (docs/PROTOCOL.md) and keeps the run in
// RUN_DIR (docs/FORMATS.md, "Run directories").
//   onav-server --split FILE --scenes DIR --mode challenge|gt --out RUN_DIR [--domain N]
//               [--actions 4|6] [--trace] [--step-deadline S] [--serve-forever]
//               [--max-sessions N] [--max-sessions-per-client N]
//               [--shard i/N]                 serve the i-th of N contiguous blocks of the split
//   onav-server --merge OUT_DIR SHARD_DIR...  join the N finished shards' run directories
//   onav-server --print-results RUN_DIR      the results table of a finished run
// Exit status: 0 when every episode is recorded (results.json written), 1 on an error at start,
// 128 + the signal on SIGINT / SIGTERM (the episodes in flight are given back).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <vector>

#include "common/check.h"
#include "server/service/results.h"
#include "server/service/server.h"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  CLI::App app{"onav-server: serve a split to agents over DDS and record the run"};
  onav::service::ServerOptions options;
  std::string mode = "challenge";
  fs::path print;
  app.add_option("--print-results", print, "print the results table of RUN_DIR (or a results.json) and exit");
  CLI::Option* split = app.add_option("--split", options.service.split, "the episode file (.json.gz)");
  CLI::Option* scenes = app.add_option("--scenes", options.service.scenes, "the directory scene ids are relative to");
  CLI::Option* out =
      app.add_option("--out", options.service.run_dir, "the run directory (journal, results.json, traces)");
  app.add_option("--mode", mode, "challenge or gt")->capture_default_str()->check(CLI::IsMember({"challenge", "gt"}));
  app.add_option("--domain", options.domain, "the DDS domain id")->capture_default_str()->check(CLI::Range(0, 230));
  app.add_option("--actions", options.service.num_actions, "the action space: 4 or 6")
      ->capture_default_str()
      ->check(CLI::IsMember({4, 6}));
  app.add_flag("--trace", options.service.trace, "write RUN_DIR/traces/<episode>.jsonl");
  app.add_option("--step-deadline", options.service.step_deadline_s,
                 "seconds an agent may take to send its next request before its episode fails")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--repair-journal", options.service.repair_journal,
               "move the journal's lines that are not records to RUN_DIR/episodes.rejected.jsonl first "
               "(with no other server on the run directory)");
  app.add_flag("--serve-forever", options.serve_forever, "keep serving once every episode is recorded");
  app.add_flag("--stop-on-refusal", options.stop_on_refusal,
               "exit 4 with the reason when an agent refuses the session (it cannot play this mode or action "
               "space) before any episode started: an evaluation of one agent image")
      ->excludes("--serve-forever");
  app.add_option("--max-sessions", options.service.max_sessions, "sessions served at once")
      ->capture_default_str()
      ->check(CLI::Range(1, 4096));
  app.add_option("--max-request-rate", options.service.max_request_rate,
                 "requests a second per client key (bursts of a second of it); beyond, dropped unanswered (0: no limit)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-sessions-per-client", options.service.max_sessions_per_client,
                 "sessions one client key may hold open at once")
      ->capture_default_str()
      ->check(CLI::Range(1, 4096));
  app.add_option("--cuda-device", options.cuda_device, "the renderer's NVIDIA device (-1: the first, else Mesa)")
      ->capture_default_str();
  app.add_option("--progress-interval", options.progress_interval_s, "seconds between progress lines")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  std::string security;
  app.add_option("--security", security,
                 "DDS Security: the directory of onav-security init (or its server/ directory)");
  app.add_option("--entry", options.service.entry,
                 "the run's name on a leaderboard, in results.json (e.g. the agent's image; default: the agents' names)");
  std::string shard;
  app.add_option("--shard", shard, "serve one shard of the split: i/N, the i-th (from 0) of N contiguous blocks");
  std::vector<fs::path> merge;
  app.add_option("--merge", merge, "OUT_DIR SHARD_DIR...: merge a sharded run's directories into OUT_DIR and exit")
      ->expected(2, -1);
  app.add_flag_callback("--version", [] {
    std::printf("onav-server %s\n", onav::service::version());
    throw CLI::Success();
  });
  CLI11_PARSE(app, argc, argv);

  try {
    if (!print.empty()) {
      std::fputs(onav::service::results_table(print).c_str(), stdout);
      return 0;
    }
    if (!merge.empty()) {
      const fs::path out_dir = merge.front();
      const size_t n = onav::service::merge_shards({merge.begin() + 1, merge.end()}, out_dir);
      std::printf("merged %zu shards (%zu episodes) into %s\n", merge.size() - 1, n, out_dir.c_str());
      std::fputs(onav::service::results_table(out_dir).c_str(), stdout);
      return 0;
    }
    if (!shard.empty()) {
      size_t index = 0, count = 0;
      char tail = 0;
      if (std::sscanf(shard.c_str(), "%zu/%zu%c", &index, &count, &tail) != 2 || count < 1 || index >= count)
        throw onav::Error("--shard " + shard + ": expected i/N with 0 <= i < N (e.g. 0/4)");
      options.service.shard_index = index;
      options.service.shard_count = count;
    }
    for (const CLI::Option* o : {split, scenes, out}) {
      if (o->count() == 0) throw onav::Error(o->get_name() + " is required (see --help)");
    }
    options.service.mode = *onav::mode_from_name(mode);
    if (!security.empty()) {
      options.security_dir = fs::is_regular_file(fs::path(security) / "server" / "identity.pem")
                                 ? (fs::path(security) / "server").string()
                                 : security;
    }
    return onav::service::run_server(options);
  } catch (const onav::Error& e) {
    std::fprintf(stderr, "onav-server: %s\n", e.what());
    return 1;
  }
}
