// onav-bench's shared pieces: results are JSON lines
// {"suite":"sim","name":"render_240x320_fps","value":812.4,"unit":"fps"} on stdout, one per
// measurement; progress and context go to stderr.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace onav::policy {
struct PolicyOptions;
}  // namespace onav::policy

namespace onav::bench {

struct Options {
  bool quick = false;   // finish in well under a minute
  uint64_t seed = 1;
  // learn --curriculum (bench_curriculum.cpp): a training run on an easy curriculum
  std::string curriculum;  // the split's directory
  std::string config, out, warm_start;
  int64_t frames = -1;
  bool resume = false;
};

// Prints one result line (and flushes, so a killed run keeps what it measured).
void emit(const std::string& suite, const std::string& name, double value, const std::string& unit,
          const std::string& note = "");

// Calls `body` repeatedly for at least `min_seconds` (and at least `min_calls` times) and
// returns calls per second.
double rate(const std::function<void()>& body, double min_seconds, int min_calls = 3);

using Clock = std::chrono::steady_clock;
inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The suites.
int run_sim(const Options& options);
int run_task(const Options& options);
int run_dds(const Options& options);
int run_policy(const Options& options);  // bench_policy.cpp, built with ONAV_BENCH_POLICY
int run_train(const Options& options);   // bench_train.cpp, built with ONAV_BENCH_TRAIN
int run_learn(const Options& options);   // bench_learn.cpp, built with ONAV_BENCH_LEARN
int run_curriculum(const Options& options);  // bench_curriculum.cpp: learn --curriculum
int run_python(const Options& options);      // bench_python.py, where the Python module is built

// Multiply-accumulates of one policy step (one frame through the network), from the layout:
// convolutions, linears, GRUs; norms, pooling and activations left out (bench_policy.cpp).
double policy_macs(const policy::PolicyOptions& options);

// The dds suite's gRPC comparison (bench_dds_grpc.cpp, built with ONAV_BENCH_GRPC where gRPC is
// installed): a unary service answering each call with a width x height observation, run
// until the process is ended (writes its port and a newline to ready_fd once it listens); and
// the client side: round trips in milliseconds, empty when a call failed.
int grpc_serve(int width, int height, int ready_fd);
std::vector<double> grpc_round_trips(int port, int warmup, int rounds, size_t expect_bytes);

}  // namespace onav::bench
