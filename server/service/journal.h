// The run directory of an evaluation (DESIGN.md, "Reliability"): every episode's result is
// appended to RUN_DIR/episodes.jsonl (one JSON line, fsync'd) the moment it ends; several
// servers may share one run directory and claim episodes atomically, so each episode is
// evaluated exactly once; a restarted server resumes from the journal.
//
// Layout:
//   RUN_DIR/episodes.jsonl        the journal (append-only; one line per finished episode)
//   RUN_DIR/claims/<key>.claim    one file per claimed episode (created with O_EXCL)
//   RUN_DIR/traces/<id>.jsonl     per-step traces (with --trace)
//   RUN_DIR/results.json          the summary, once every episode is recorded
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "server/task/env.h"
#include "server/task/failure.h"

namespace onav::service {

// One finished (or failed) episode, as a journal line.
struct EpisodeRecord {
  std::string episode_id;
  std::string scene_id;
  std::string category;
  std::string agent;              // the agent's name from its hello
  std::string session;
  std::string server;             // which server ran it (host:pid)
  task::EpisodeMetrics metrics;
  std::string failure_mode;       // task::failure_mode_name, or "agent_lost", "deadline", ...
  bool failed = false;            // the episode was cut short by the agent (died, hung, left)
  std::string reason;             // why, when failed
  float action_entropy = 0;
  double wall_seconds = 0;
};

// The key of an episode within a split: scene_id + "/" + episode_id (episode ids repeat across
// scenes in per-scene splits), made safe as a file name.
std::string episode_key(const std::string& scene_id, const std::string& episode_id);

class Journal {
 public:
  // Opens (creating when needed) RUN_DIR and its journal; reads every complete line already
  // there (a torn last line from a crash is ignored and reported by torn_lines()). Throws
  // onav::Error naming the file when the directory cannot be made or a complete line is not
  // a valid record.
  explicit Journal(const std::filesystem::path& run_dir);
  ~Journal();

  const std::filesystem::path& run_dir() const { return run_dir_; }

  // Whether an episode is already recorded (by any server sharing the directory: re-reads
  // lines appended by others since the last call).
  bool recorded(const std::string& key);
  // Atomically claims an unrecorded episode for this server: true when the claim is ours.
  // A claim whose owner (host:pid) is this host and no longer alive is taken over.
  bool claim(const std::string& key);
  // Releases a claim without recording (the episode will be run again, e.g. after SIGTERM).
  void release(const std::string& key);
  // Appends the record (one line, O_APPEND, fsync) and drops the claim. Throws onav::Error
  // when the write fails (nothing is half-written: the line is written whole or the torn
  // tail is ignored on reading).
  void append(const EpisodeRecord& record);

  // Every record in the journal, in order (re-read from disk).
  std::vector<EpisodeRecord> records();
  int torn_lines() const { return torn_lines_; }

  // This server's identity in claims and records: "<hostname>:<pid>".
  static std::string server_identity();

 private:
  void refresh();

  std::filesystem::path run_dir_;
  int fd_ = -1;
  uint64_t read_offset_ = 0;
  std::set<std::string> recorded_;
  std::vector<EpisodeRecord> records_;
  int torn_lines_ = 0;
};

// JSON (one line, no newline) of a record, and back. Throws onav::Error on a malformed line.
std::string record_to_json(const EpisodeRecord& record);
EpisodeRecord record_from_json(const std::string& line);

}  // namespace onav::service
