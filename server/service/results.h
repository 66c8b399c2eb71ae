// RUN_DIR/results.json: the scores of a finished run (means with 95 % confidence intervals of
// success, spl, softspl, distance_to_goal; breakdowns per goal category and per scene;
// failure-mode counts) and the run's identity (dataset hash, server version, configuration,
// agent name), and the trace files of single episodes. Format: docs/FORMATS.md.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "server/service/journal.h"
#include "server/task/env.h"
#include "server/task/rules.h"

namespace onav::service {

struct RunIdentity {
  std::string dataset_path;
  std::string dataset_hash;      // task::dataset_hash
  std::string server_version;    // onav's version (CMake project version + git describe)
  std::string mode;              // challenge / gt
  task::TaskConfig config;
  std::string agent;             // the agent names seen, comma-separated
  size_t split_episodes = 0;     // episodes in the split
};

// Writes results.json atomically (temp + rename). Throws onav::Error when it cannot.
void write_results(const std::filesystem::path& path, const RunIdentity& identity,
                   const std::vector<EpisodeRecord>& records);

// A progress line: "412/1000 episodes, success 0.312 spl 0.201, 3.1 episodes/s, ETA 3m10s".
std::string progress_line(size_t done, size_t total, double mean_success, double mean_spl,
                          double elapsed_seconds);

// Writes RUN_DIR/traces/<key>.jsonl: one JSON object per step (step, action, position, yaw,
// pitch, collided, distance_to_goal, sge, ...) after a header line with the episode's id,
// scene, start pose, goal category and view points. Throws onav::Error when it cannot.
void write_trace(const std::filesystem::path& path, const task::EpisodeSpec& episode,
                 const std::vector<task::TraceStep>& trace);

// Reads a trace written by write_trace. Throws onav::Error naming the file and line.
struct TraceFile {
  task::EpisodeSpec episode;
  std::vector<task::TraceStep> steps;
};
TraceFile read_trace(const std::filesystem::path& path);

}  // namespace onav::service
