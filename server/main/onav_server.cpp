// onav-server: serves a split to agents over DDS (docs/PROTOCOL.md) and keeps the run in
// RUN_DIR (docs/FORMATS.md, "Run directories").
//   onav-server --split FILE --scenes DIR --mode challenge|gt --out RUN_DIR [--domain N]
//               [--actions 4|6] [--trace] [--step-deadline S] [--serve-forever]
//               [--max-sessions N]
//   onav-server --print-results RUN_DIR      the results table of a finished run
// Exit status: 0 when every episode is recorded (results.json written), 1 on an error at start,
// 128 + the signal on SIGINT / SIGTERM (the episodes in flight are given back).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "common/check.h"
#include "server/service/server.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

double number(const json& j) {
  if (j.is_number()) return j.get<double>();
  return j.is_string() && j.get<std::string>() == "inf" ? HUGE_VAL : std::nan("");
}

// "0.312 +- 0.041"
std::string stat_text(const json& s) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3f +- %.3f", number(s.at("mean")), number(s.at("ci95")));
  return buf;
}

// The table of RUN_DIR/results.json (or of the file itself).
int print_results(fs::path path) {
  if (fs::is_directory(path)) path /= "results.json";
  std::ifstream in(path);
  if (!in) throw onav::Error(path.string() + ": cannot read (is the run finished?)");
  json r;
  try {
    r = json::parse(in);
    const json& id = r.at("identity");
    std::printf("run %s: %s, %d of %d episodes%s, agent %s, server %s\n", path.parent_path().string().c_str(),
                id.at("mode").get<std::string>().c_str(), r.at("episodes").get<int>(),
                r.at("split_episodes").get<int>(), r.at("complete").get<bool>() ? "" : " (incomplete)",
                id.at("agent").get<std::string>().c_str(), id.at("server_version").get<std::string>().c_str());
    std::printf("dataset %s (sha256 %.16s...)\n", id.at("dataset_path").get<std::string>().c_str(),
                id.at("dataset_hash").get<std::string>().c_str());
    std::printf("\n%-18s %4s  %-15s  %-15s  %-15s\n", "category", "n", "success", "spl", "softspl");
    for (const auto& [category, g] : r.at("by_category").items()) {
      std::printf("%-18s %4d  %-15s  %-15s  %-15s\n", category.c_str(), g.at("n").get<int>(),
                  stat_text(g.at("success")).c_str(), stat_text(g.at("spl")).c_str(),
                  stat_text(g.at("softspl")).c_str());
    }
    std::printf("%-18s %4d  %-15s  %-15s  %-15s\n", "all", r.at("episodes").get<int>(),
                stat_text(r.at("success")).c_str(), stat_text(r.at("spl")).c_str(), stat_text(r.at("softspl")).c_str());
    std::printf("\ndistance_to_goal %s m (%d unreachable), %d failed episodes (agent lost, left, hung)\n",
                stat_text(r.at("distance_to_goal")).c_str(), r.at("distance_to_goal").at("infinite").get<int>(),
                r.at("failed_episodes").get<int>());
    std::string modes;
    for (const auto& [mode, n] : r.at("failure_modes").items()) {
      modes += (modes.empty() ? "" : ", ") + mode + " " + std::to_string(n.get<int>());
    }
    std::printf("failure modes: %s\n", modes.c_str());
  } catch (const json::exception& e) {
    throw onav::Error(path.string() + ": not an onav results file (" + e.what() + ")");
  }
  return 0;
}

}  // namespace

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
  app.add_flag("--serve-forever", options.serve_forever, "keep serving once every episode is recorded");
  app.add_option("--max-sessions", options.service.max_sessions, "sessions served at once")
      ->capture_default_str()
      ->check(CLI::Range(1, 4096));
  app.add_option("--cuda-device", options.cuda_device, "the renderer's NVIDIA device (-1: the first, else Mesa)")
      ->capture_default_str();
  app.add_option("--progress-interval", options.progress_interval_s, "seconds between progress lines")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag_callback("--version", [] {
    std::printf("onav-server %s\n", onav::service::version());
    throw CLI::Success();
  });
  CLI11_PARSE(app, argc, argv);

  try {
    if (!print.empty()) return print_results(print);
    for (const CLI::Option* o : {split, scenes, out}) {
      if (o->count() == 0) throw onav::Error(o->get_name() + " is required (see --help)");
    }
    options.service.mode = *onav::task::mode_from_name(mode);
    return onav::service::run_server(options);
  } catch (const onav::Error& e) {
    std::fprintf(stderr, "onav-server: %s\n", e.what());
    return 1;
  }
}
