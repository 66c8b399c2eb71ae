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
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/log.h"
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
  onav::Metrics metrics;
  std::string failure_mode;       // task::failure_mode_name, or "agent_lost", "deadline", ...
  bool failed = false;            // the episode was cut short by the agent (died, hung, left)
  std::string reason;             // why, when failed
  float action_entropy = 0;
  double wall_seconds = 0;
};

// The key of an episode within a split: scene_id + "/" + episode_id (episode ids repeat across
// scenes in per-scene splits), made safe as a file name: each part percent-encoded (every byte
// outside [A-Za-z0-9._-] as %XX) and the two joined by "@", so distinct pairs give distinct
// keys ("mp3d%2Fx8F5xyUWy9e%2Fx8F5xyUWy9e.glb@12"); a key longer than 200 bytes is cut to 183
// and ends in "~" and the FNV-1a 64 of the whole key (16 hex digits).
std::string episode_key(const std::string& scene_id, const std::string& episode_id);

class Journal {
 public:
  // Opens (creating when needed) RUN_DIR and its journal; reads every complete line already
  // there (a torn last line from a crash is ignored and reported by torn_lines()). Throws
  // onav::Error naming the file when the directory cannot be made or a complete line is not
  // a valid record. `log` gets torn lines, duplicates and stale claims taken over.
  // A Journal belongs to one process and one thread at a time: after fork(), each process
  // opens its own.
  // While the Journal is open, a line another writer appended that is not a valid record (a
  // newer format, garbage) is logged with its file, line and reason, skipped and counted
  // (skipped_lines()): a running server never dies of it. `repair` (onav-server
  // --repair-journal; with no other server on the directory) first moves every complete line
  // that is not a valid record to RUN_DIR/episodes.rejected.jsonl, so a journal that refuses
  // to open can be opened.
  explicit Journal(const std::filesystem::path& run_dir, const Log& log = Log::standard(), bool repair = false);
  // Releases the claims still held (their episodes will be run again).
  ~Journal();
  Journal(const Journal&) = delete;
  Journal& operator=(const Journal&) = delete;

  const std::filesystem::path& run_dir() const { return run_dir_; }

  // Whether an episode is already recorded (by any server sharing the directory: re-reads
  // lines appended by others since the last call).
  bool recorded(const std::string& key);
  // Atomically claims an unrecorded episode for this server: true when the claim is ours
  // (claiming one already held is true again). A claim whose owner (host:pid) is this host and
  // no longer alive is taken over, as is one naming this process that no Journal of it holds
  // (left by an earlier process with the same pid) and an ownerless one older than 60 s;
  // another host's claim never is. Throws onav::Error when the claim file cannot be made.
  bool claim(const std::string& key);
  // Whether anyone (any server sharing the directory) holds a claim on the episode.
  bool claimed(const std::string& key) const;
  // Where the trace of an episode goes (the layout is the journal's: docs/FORMATS.md).
  std::filesystem::path trace_path(const std::string& key) const;
  // Releases a claim without recording (the episode will be run again, e.g. after SIGTERM).
  // Does nothing for a claim this Journal does not hold.
  void release(const std::string& key);
  // Appends the record (one line, O_APPEND, fsync) and drops the claim. Throws onav::Error
  // when the write fails (nothing is half-written: the line is written whole or the torn
  // tail is ignored on reading). A torn last line left by a crash is cut off first.
  void append(const EpisodeRecord& record);

  // Every record in the journal, in order (re-read from disk). A key recorded twice (which
  // must never happen) keeps its first record; the later one is logged and counted.
  std::vector<EpisodeRecord> records();
  int torn_lines() const { return torn_lines_; }
  int duplicate_records() const { return duplicates_; }
  int skipped_lines() const { return skipped_; }

  // This server's identity in claims and records: "<hostname>:<pid>".
  static std::string server_identity();

 private:
  void refresh();

  std::filesystem::path claim_path(const std::string& key) const;
  bool take_over_stale(const std::string& key);

  std::filesystem::path run_dir_;
  std::filesystem::path journal_path_;
  const Log* log_;
  std::string identity_;
  int fd_ = -1;                        // O_WRONLY | O_APPEND: appends
  int read_fd_ = -1;                   // O_RDONLY: refresh()
  uint64_t read_offset_ = 0;           // the end of the last complete line read
  int lines_read_ = 0;                 // complete lines read (for file:line messages)
  uint64_t torn_offset_ = UINT64_MAX;  // where the last counted torn line starts
  std::map<std::string, int> recorded_;  // key -> its (first) journal line, 1-based
  std::set<std::string> held_;         // claims this Journal holds
  std::vector<EpisodeRecord> records_;
  int torn_lines_ = 0;
  int duplicates_ = 0;
  int skipped_ = 0;
  bool opened_ = false;                // the first refresh() is over: bad lines are skipped
};

// JSON (one line, no newline) of a record, and back (format: docs/FORMATS.md, "Run
// directories"). A non-finite float (distance_to_goal is +inf when no view point is reachable)
// is written as the string "inf", "-inf" or "nan" and read back as that value. Throws
// onav::Error on a malformed line, naming the field.
std::string record_to_json(const EpisodeRecord& record);
EpisodeRecord record_from_json(const std::string& line);

// The records of a finished run directory's journal, read only (no Journal: it would take
// locks and create claims/ in a directory it may not own), in journal order, the first record
// of each episode kept as the Journal keeps it; blank lines skipped. Throws onav::Error naming
// the file (and the line) when it cannot be read or a line is not a record.
std::vector<EpisodeRecord> read_journal_records(const std::filesystem::path& run_dir);

}  // namespace onav::service
