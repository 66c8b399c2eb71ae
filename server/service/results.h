// RUN_DIR/results.json: the scores of a finished run (means with 95 % confidence intervals of
// success, spl, softspl, distance_to_goal; breakdowns per goal category and per scene;
// failure-mode counts) and the run's identity (dataset hash, server version, configuration,
// agent name), and the trace files of single episodes. Format: docs/FORMATS.md.
#pragma once

#include <filesystem>
#include <optional>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "server/service/journal.h"
#include "server/task/env.h"
#include "server/task/rules.h"

namespace onav::service {

// Which block of the split a sharded run holds (onav-server --shard i/N, RunOptions).
struct Shard {
  size_t index = 0, count = 1;
  size_t first_episode = 0;    // the block's first episode, in split order
  size_t split_episodes = 0;   // the whole split's episodes, all shards
};

struct RunIdentity {
  std::string dataset_path;
  std::string dataset_hash;      // task::dataset_hash
  std::string server_version;    // onav's version (CMake project version + git describe)
  std::string mode;              // challenge / gt
  task::TaskConfig config;
  std::string agent;             // the agent names seen, comma-separated
  size_t split_episodes = 0;     // episodes in the split
  int journal_skipped_lines = 0; // journal lines skipped as not records (Journal::skipped_lines)
  std::optional<Shard> shard;    // a shard's run: split_episodes counts the shard's episodes
  std::string entry;             // the run's name on a leaderboard, given by the organiser
                                 // (onav-server --entry: the agent's image); empty: the agents'
};

// Mean and 95 % confidence half-width (normal approximation, 1.96 * s / sqrt(n)). With fewer
// than two values the interval is undefined: ci95 is NaN (JSON null, "n/a" in tables).
struct Stat {
  double mean = 0;
  double ci95 = std::numeric_limits<double>::quiet_NaN();
  size_t n = 0;
};
Stat stat_of(const std::vector<double>& values);
// "0.312 +- 0.041", or "1.000 +- n/a" when the interval is undefined.
std::string stat_text(const Stat& stat);

// The scores of a group of episodes (all, a category, a scene). An episode cut short (failed:
// the agent was lost, left, hung, or the episode could not be played) scores 0 on success,
// spl and softspl whatever its metrics say; every record is in the denominator.
struct GroupSummary {
  size_t n = 0;
  Stat success, spl, softspl;
};

// The one summary of a run's records: results.json, onav-eval's table and last line, and the
// trainer's evaluations are all made from it.
struct Summary {
  size_t episodes = 0;              // records
  size_t failed = 0;                // cut short, unplayable ones included
  size_t unplayable = 0;            // of them, episodes that could not be played
  Stat success, spl, softspl;
  Stat distance_to_goal;            // over the finite distances
  size_t infinite_distances = 0;
  std::map<std::string, GroupSummary> by_category, by_scene;
  std::map<std::string, size_t> failure_modes, agents, servers;
  int64_t anomalies = 0;
  int64_t body_intersections = 0;   // steps whose body intersected the scene's geometry
  double wall_total = 0, wall_max = 0;  // seconds
};
Summary summarise(const std::vector<EpisodeRecord>& records);

// The failure mode of a record of an episode that could not be played.
inline constexpr const char* kUnplayable = "unplayable";

// Writes results.json atomically (temp + rename). Throws onav::Error when it cannot.
void write_results(const std::filesystem::path& path, const RunIdentity& identity,
                   const std::vector<EpisodeRecord>& records);

// Joins the run directories of a sharded evaluation, one per shard index, each finished, into
// `out_dir`: an episodes.jsonl of every shard's records (in shard order) and a results.json as
// one server running the whole split would write it (no "shard"; "merged_from" lists the
// shards). Throws onav::Error naming the directory and the problem, writing nothing: a run that
// is not a shard, shards of different splits, modes, configurations or shard counts, a shard
// index twice (an overlap) or missing (a gap), a shard not finished, an episode in two shards,
// or an out_dir that already holds a journal. Returns the episodes merged.
size_t merge_shards(const std::vector<std::filesystem::path>& shard_dirs, const std::filesystem::path& out_dir);

// The results table of a results.json (a run directory or the file): the run's identity, one
// row per category and "all" with 95 % intervals, distances, failed episodes, failure modes.
// Throws onav::Error naming the file when it cannot be read or is not a results file.
std::string results_table(std::filesystem::path path);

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
