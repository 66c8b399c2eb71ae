// onav-bench SUITE [--quick] [--seed N]: the components' benchmarks, as JSON lines.
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>
#include <map>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/check.h"
#include "tests/bench/bench.h"

namespace onav::bench {

void emit(const std::string& suite, const std::string& name, double value, const std::string& unit,
          const std::string& note) {
  nlohmann::json j = {{"suite", suite}, {"name", name}, {"value", value}, {"unit", unit}};
  if (!note.empty()) j["note"] = note;
  std::printf("%s\n", j.dump().c_str());
  std::fflush(stdout);
}

double rate(const std::function<void()>& body, double min_seconds, int min_calls) {
  body();  // warm up
  int calls = 0;
  const Clock::time_point t0 = Clock::now();
  while (calls < min_calls || seconds_since(t0) < min_seconds) {
    body();
    ++calls;
  }
  return calls / seconds_since(t0);
}

#ifdef ONAV_BENCH_PYTHON
// the python suite is tests/bench/bench_python.py, run by the interpreter the module is built
// for, with the build's Python packages on its path
int run_python(const Options& options) {
  ::setenv("PYTHONPATH", ONAV_BENCH_PYTHON_PATH, 1);
  std::vector<std::string> args = {ONAV_BENCH_PYTHON, ONAV_BENCH_PYTHON_SCRIPT, "--bin", ONAV_BENCH_BIN,
                                   "--bridge", std::string(ONAV_BENCH_PYTHON_PATH) + "/onav_habitat_bridge.py",
                                   "--seed", std::to_string(options.seed)};
  if (options.quick) args.push_back("--quick");
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  ::execv(ONAV_BENCH_PYTHON, argv.data());
  throw Error(std::string("cannot run ") + ONAV_BENCH_PYTHON + ": " + std::strerror(errno));
}
#endif

}  // namespace onav::bench

int main(int argc, char** argv) {
  CLI::App app{"onav-bench: benchmarks of onav's components, printed as JSON lines"};
  app.require_subcommand(1);
  onav::bench::Options options;
  std::map<std::string, int (*)(const onav::bench::Options&)> suites = {
      {"sim", onav::bench::run_sim}, {"task", onav::bench::run_task}, {"dds", onav::bench::run_dds}};
#ifdef ONAV_BENCH_POLICY
  suites["policy"] = onav::bench::run_policy;
#endif
#ifdef ONAV_BENCH_TRAIN
  suites["train"] = onav::bench::run_train;
#endif
#ifdef ONAV_BENCH_LEARN
  suites["learn"] = onav::bench::run_learn;
#endif
#ifdef ONAV_BENCH_PYTHON
  suites["python"] = onav::bench::run_python;
#endif
  for (const auto& [name, run] : suites) {
    CLI::App* sub = app.add_subcommand(name, "the " + name + " suite");
    sub->add_flag("--quick", options.quick, "a short run (under a minute)");
    sub->add_option("--seed", options.seed, "the seed of the generated scene and poses");
    if (name == "learn") {
      sub->add_option("--curriculum", options.curriculum,
                      "train on this easy curriculum's split instead (hours): success against frames");
      sub->add_option("--config", options.config, "--curriculum: the training configuration");
      sub->add_option("--out", options.out, "--curriculum: the run directory");
      sub->add_option("--warm-start", options.warm_start, "--curriculum: a checkpoint to start from");
      sub->add_option("--frames", options.frames, "--curriculum: overrides run.frames");
      sub->add_flag("--resume", options.resume, "--curriculum: continue the run directory's run");
    }
  }
  CLI11_PARSE(app, argc, argv);
  try {
    for (const auto& [name, run] : suites) {
      if (app.got_subcommand(name)) return run(options);
    }
  } catch (const onav::Error& e) {
    std::fprintf(stderr, "onav-bench: %s\n", e.what());
    return 1;
  }
  return 2;
}
