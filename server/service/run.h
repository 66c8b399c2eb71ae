// One run of a split into a run directory (docs/FORMATS.md, "Run directories"), whichever way
// the agent connects: onav-server's sessions (handler.h), onav-eval's in-process loop and the
// trainer's evaluations all schedule and record through a Run, so they write the same journal,
// traces and results.json, and one run directory can be resumed by any of them.
//
// A Run claims episodes in split order through the journal (servers sharing the directory
// never run one twice), starts them in an environment, records each the moment it ends (with
// its trace), and records an episode that cannot be played (its scene does not load, its start
// is not near the navmesh, no view point is reachable) as a failure with its reason: it stays
// in the denominator and is counted in results.json ("unplayable_episodes").
//
// Threading: one thread (the journal's rule).
#pragma once

#include <cstdint>
#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/agent.h"
#include "common/log.h"
#include "server/service/journal.h"
#include "server/service/results.h"
#include "server/sim/scene_loader.h"
#include "server/task/dataset.h"
#include "server/task/env.h"
#include "server/task/rules.h"

namespace onav::service {

struct RunOptions {
  std::filesystem::path split;    // the episode file (.json.gz)
  std::filesystem::path scenes;   // the directory scene ids are relative to
  std::filesystem::path run_dir;  // journal, claims, traces, results.json
  task::TaskConfig config;        // the mode's configuration (task::config_for, then options)
  bool trace = false;             // write RUN_DIR/traces/<key>.jsonl per episode
  int max_episodes = -1;          // the first N episodes of the split are the run (all when < 0)
  // Sharded evaluation (onav-server --shard i/N): the run is the shard_index-th of shard_count
  // contiguous blocks of those episodes, in split order (block i: [n i / N, n (i + 1) / N)), so
  // that a shard loads few scenes; merge_shards() joins the N run directories.
  size_t shard_index = 0, shard_count = 1;
  bool repair_journal = false;    // move the journal's lines that are not records aside first
  std::string entry;              // the run's name on a leaderboard (results.json's identity):
                                  // the organiser's, e.g. the agent's image; empty: the agents'
};

// Who plays an episode, as the journal records it.
struct Player {
  std::string agent;    // the agent's name (printable)
  std::string session;  // the session id ("in-process" in process)
};

// The version onav reports in results.json and hello ("0.1.0-g<describe>").
const char* version();

class Run {
 public:
  // Reads the split and checks it whole (task::validate; unique episodes; every episode's scene
  // file exists), opens RUN_DIR's journal and hashes the dataset. Throws onav::Error naming the
  // file and the problem.
  explicit Run(const RunOptions& options, const Log& log = Log::standard());
  // Gives back the claims of episodes started and not recorded (they will be run again).
  ~Run();
  Run(const Run&) = delete;
  Run& operator=(const Run&) = delete;

  // Claims the next episode in split order that nobody has recorded or claimed and resets
  // `env` to it (the scene from this run's cache; no observation rendered). An episode that
  // cannot be played is recorded failed (kUnplayable, with the reason) for `player` and the next
  // is tried (each such record is appended to *unplayable when given). Returns the episode's
  // index in this run (split order, within the shard when sharded: episode(index)), or nullopt
  // when none is left to start. Throws onav::Error when the journal cannot be written.
  std::optional<size_t> start_next(task::Environment* env, const Player& player,
                                   std::vector<EpisodeRecord>* unplayable = nullptr);

  // Records episode `index`, started by start_next and played in `env` (its metrics, its
  // failure mode from the trace, the trace file when tracing); a normal end when
  // `failure_mode` is empty, else cut short (failed) with `reason`. Returns the record. Throws
  // onav::Error when the journal cannot be written (the claim is then given back, so the
  // episode will be run again).
  EpisodeRecord record(size_t index, const task::Environment& env, const Player& player,
                       const std::string& failure_mode, const std::string& reason, double wall_seconds);

  // Gives back the claim of a started episode without recording it (it will be run again).
  void release(size_t index);

  // Whether every episode of the run is recorded (by anyone sharing RUN_DIR).
  bool complete();
  // Episodes not yet recorded nor claimed by anyone.
  size_t available();
  // The journal's records of this run's episodes, in journal order.
  std::vector<EpisodeRecord> records();
  // Writes RUN_DIR/results.json from records(); `agent` names the agents seen (empty: the
  // records' agent names, comma-separated). Throws onav::Error.
  void write_results();
  // progress_line() over records().
  std::string progress(double elapsed_seconds);

  const task::Dataset& dataset() const { return dataset_; }
  // The run's episode `index` (start_next's index: split order within this run's shard).
  const task::Episode& episode(size_t index) const { return dataset_.episodes.at(first_episode_ + index); }
  // Episode `index`'s opaque handle: FNV-1a 64 of the dataset's hash and the episode's key,
  // through splitmix64's finaliser, in hex, so the same whenever this split is run and telling nothing to an agent that does not
  // hold the split file (one that does could tell episodes apart by their order anyway).
  std::string handle(size_t index) const;
  // What an agent is told of episode `index`, its `index_in_session`-th (reset's reply, and the
  // same in process): in challenge mode only the handle and the index; in gt and train modes
  // the episode id, scene id and category too (docs/SERVICE.md).
  EpisodeInfo episode_info(size_t index, int index_in_session) const;
  // The run's episodes (the split's first max_episodes).
  size_t size() const { return keys_.size(); }
  size_t in_flight() const { return in_flight_.size(); }
  const std::string& dataset_hash() const { return dataset_hash_; }
  const task::TaskConfig& config() const { return options_.config; }
  const std::filesystem::path& run_dir() const { return options_.run_dir; }
  sim::SceneCache& scenes() { return scenes_; }
  const Journal& journal() const { return *journal_; }
  // This process's identity in records ("<host>:<pid>").
  const std::string& server_identity() const { return server_identity_; }

 private:
  EpisodeRecord record_unplayable(size_t index, const Player& player, const std::string& error);
  void append(const EpisodeRecord& record, size_t index);
  void advance_first_open();
  EpisodeRecord base_record(size_t index, const Player& player) const;

  RunOptions options_;
  const Log* log_;
  task::Dataset dataset_;
  std::string dataset_hash_;
  std::vector<std::string> keys_;   // episode_key per run episode, split order
  std::set<std::string> run_keys_;
  std::unique_ptr<Journal> journal_;
  std::string server_identity_;
  sim::SceneCache scenes_;
  size_t first_open_ = 0;           // every episode before it is recorded
  size_t first_episode_ = 0;        // the shard's first episode in the split
  size_t dataset_episodes_ = 0;     // the split's episodes (after max_episodes), all shards
  std::set<size_t> in_flight_;      // started here, not yet recorded
};

// What service::play reports of each episode as it ends.
using EpisodeCallback = std::function<void(const EpisodeRecord& record, size_t done, size_t total)>;

// Plays `run` in process with `agent` until no episode is left to start: for each, start_next,
// agent.reset with the first observation, act / step / observe until done, record. The agent
// sees exactly what a remote agent of the mode would (task::session_info; in challenge mode no
// semantics). Returns the records it made (unplayable ones included). Throws onav::Error when
// the agent refuses the session (Agent::begin) or the journal cannot be written. `stop`, when
// set, ends the loop before the next episode (the one in flight is finished and recorded):
// the run directory resumes from there.
std::vector<EpisodeRecord> play(Run* run, Agent* agent, task::Environment* env,
                                const EpisodeCallback& progress = {}, const std::atomic<bool>* stop = nullptr);

}  // namespace onav::service
