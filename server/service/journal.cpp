#include "server/service/journal.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <set>
#include <system_error>

#include "common/check.h"
#include "common/file.h"
#include "common/hash.h"
#include "server/service/json_io.h"

namespace onav::service {

namespace fs = std::filesystem;
using json_io::json;

namespace {

constexpr int kFormatVersion = 1;
constexpr size_t kMaxKeyBytes = 200;
constexpr size_t kKeyPrefixBytes = kMaxKeyBytes - 17;  // + "~" + 16 hex digits
// a claim with no readable owner (its creator died between create and write) is stale after
constexpr double kOwnerlessClaimSeconds = 60;
constexpr const char* kTakeoverLock = ".takeover.lock";

std::string error_text(int err) { return std::error_code(err, std::generic_category()).message(); }

// "<path>: <what> (<errno text>)"
[[noreturn]] void throw_errno(const fs::path& path, const std::string& what, int err) {
  throw Error(path.string() + ": " + what + " (" + error_text(err) + ")");
}

// A file descriptor closed on scope exit.
class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};

// flock() held for a scope. flock locks belong to the open file description, so two Journals
// (two opens) exclude each other even within one process.
class FileLock {
 public:
  FileLock(int fd, int operation, const fs::path& what) : fd_(fd) {
    while (::flock(fd, operation) != 0) {
      if (errno != EINTR) throw_errno(what, "cannot lock", errno);
    }
  }
  ~FileLock() { ::flock(fd_, LOCK_UN); }
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_;
};

// Reads [offset, offset + size) of a file; short only at its end.
std::string read_range(int fd, uint64_t offset, uint64_t size, const fs::path& path) {
  std::string out(size, '\0');
  uint64_t got = 0;
  while (got < size) {
    const ssize_t n = ::pread(fd, out.data() + got, size - got, static_cast<off_t>(offset + got));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw_errno(path, "cannot read", errno);
    if (n == 0) break;
    got += static_cast<uint64_t>(n);
  }
  out.resize(got);
  return out;
}

uint64_t file_size(int fd, const fs::path& path) {
  struct stat st{};
  if (::fstat(fd, &st) != 0) throw_errno(path, "cannot stat", errno);
  return static_cast<uint64_t>(st.st_size);
}

// The offset just after the last '\n' before `size` (0 when there is none).
uint64_t end_of_last_line(int fd, uint64_t size, const fs::path& path) {
  constexpr uint64_t kChunk = 4096;
  uint64_t end = size;
  while (end > 0) {
    const uint64_t begin = end > kChunk ? end - kChunk : 0;
    const std::string chunk = read_range(fd, begin, end - begin, path);
    const size_t nl = chunk.rfind('\n');
    if (nl != std::string::npos) return begin + nl + 1;
    end = begin;
  }
  return 0;
}

void fsync_directory(const fs::path& dir) {
  Fd fd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (fd.get() < 0 || ::fsync(fd.get()) != 0) throw_errno(dir, "cannot sync the directory", errno);
}

// The claims held by every Journal of this process (canonical claim paths). A claim file
// naming this process is ours only when it is in here: otherwise an earlier process with the
// same host and pid (a restarted container is pid 1 again) left it, and it is stale.
std::mutex& held_mutex() {
  static std::mutex m;
  return m;
}
std::set<std::string>& held_in_process() {
  static std::set<std::string> s;
  return s;
}

// The owner written in a claim file; "" when it cannot be read (or is empty).
std::string read_owner(const fs::path& path, int* err) {
  Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) {
    *err = errno;
    return "";
  }
  *err = 0;
  std::string s = read_range(fd.get(), 0, 512, path);
  while (!s.empty() && (s.back() == '\n' || s.back() == '\0')) s.pop_back();
  return s;
}

// "host:pid" -> (host, pid); pid -1 when the text is not of that form.
std::pair<std::string, long> parse_owner(const std::string& owner) {
  const size_t colon = owner.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 >= owner.size()) return {"", -1};
  long pid = 0;
  for (size_t i = colon + 1; i < owner.size(); ++i) {
    if (owner[i] < '0' || owner[i] > '9' || pid > (1L << 31)) return {"", -1};
    pid = pid * 10 + (owner[i] - '0');
  }
  if (pid <= 0 || pid > INT32_MAX) return {"", -1};
  return {owner.substr(0, colon), pid};
}

std::string hostname() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0 || buf[0] == '\0') return "unknown-host";
  return buf;
}

// Creates `path` with O_EXCL holding `owner`: true when created; false when it exists;
// onav::Error for anything else.
bool create_claim(const fs::path& path, const std::string& owner) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) {
    if (errno == EEXIST) return false;
    throw_errno(path, "cannot create the claim", errno);
  }
  Fd closer(fd);
  const ssize_t n = ::write(fd, owner.data(), owner.size());
  if (n != static_cast<ssize_t>(owner.size())) {
    const int err = n < 0 ? errno : ENOSPC;
    ::unlink(path.c_str());
    throw_errno(path, "cannot write the claim", err);
  }
  return true;
}

// the metrics object of a record line
json metrics_to_json(const onav::Metrics& m) {
  using json_io::number;
  return {{"distance_to_goal", number(m.distance_to_goal)},
          {"success", number(m.success)},
          {"spl", number(m.spl)},
          {"softspl", number(m.softspl)},
          {"d0", number(m.d0)},
          {"steps", m.steps},
          {"path_length", number(m.path_length)},
          {"collisions", m.collisions},
          {"coverage_voxels", m.coverage_voxels},
          {"coverage_cells", m.coverage_cells},
          {"called_stop", m.called_stop},
          {"max_sge", number(m.max_sge)},
          {"anomalies", m.anomalies},
          {"body_intersections", m.body_intersections}};
}

onav::Metrics metrics_from_json(const json& j) {
  using namespace json_io;
  const std::string w = "metrics.";
  if (!j.is_object()) throw Error("metrics must be an object, got " + type_of(j));
  onav::Metrics m;
  m.distance_to_goal = get_float(j, "distance_to_goal", w);
  m.success = get_float(j, "success", w);
  m.spl = get_float(j, "spl", w);
  m.softspl = get_float(j, "softspl", w);
  m.d0 = get_float(j, "d0", w);
  m.steps = get_int32(j, "steps", w);
  m.path_length = get_float(j, "path_length", w);
  m.collisions = get_int32(j, "collisions", w);
  m.coverage_voxels = get_int32(j, "coverage_voxels", w);
  m.coverage_cells = get_int32(j, "coverage_cells", w);
  m.called_stop = get_bool(j, "called_stop", w);
  m.max_sge = get_float(j, "max_sge", w);
  m.anomalies = get_int32(j, "anomalies", w);
  // journals written before the field existed count none
  m.body_intersections = j.contains("body_intersections") ? get_int32(j, "body_intersections", w) : 0;
  return m;
}

void append_escaped(const std::string& part, std::string* out) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  for (const char c : part) {
    const auto u = static_cast<unsigned char>(c);
    const bool safe = (u >= 'a' && u <= 'z') || (u >= 'A' && u <= 'Z') || (u >= '0' && u <= '9') ||
                      u == '.' || u == '_' || u == '-';
    if (safe) {
      out->push_back(c);
    } else {
      out->push_back('%');
      out->push_back(kHex[u >> 4]);
      out->push_back(kHex[u & 15]);
    }
  }
}

}  // namespace

std::string episode_key(const std::string& scene_id, const std::string& episode_id) {
  std::string key;
  append_escaped(scene_id, &key);
  key.push_back('@');
  append_escaped(episode_id, &key);
  if (key.size() <= kMaxKeyBytes) return key;
  // too long for a file name: a prefix and the hash of the whole key
  return key.substr(0, kKeyPrefixBytes) + "~" + hex64(fnv1a64(key));
}

std::string record_to_json(const EpisodeRecord& r) {
  const json j = {{"format_version", kFormatVersion},
                  {"episode_id", r.episode_id},
                  {"scene_id", r.scene_id},
                  {"category", r.category},
                  {"agent", r.agent},
                  {"session", r.session},
                  {"server", r.server},
                  {"metrics", metrics_to_json(r.metrics)},
                  {"failure_mode", r.failure_mode},
                  {"failed", r.failed},
                  {"reason", r.reason},
                  {"action_entropy", json_io::number(r.action_entropy)},
                  {"wall_seconds", json_io::number(r.wall_seconds)}};
  // invalid UTF-8 (from an agent's name or a reason) is replaced, not an exception
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

EpisodeRecord record_from_json(const std::string& line) {
  using namespace json_io;
  json j;
  try {
    j = json::parse(line);
  } catch (const json::parse_error& e) {
    throw Error(std::string("invalid JSON: ") + e.what());
  }
  if (!j.is_object()) throw Error("a record must be a JSON object, got " + type_of(j));
  const int64_t version = get_int(j, "format_version", "");
  if (version != kFormatVersion) {
    throw Error("format_version " + std::to_string(version) + " is not " + std::to_string(kFormatVersion));
  }
  EpisodeRecord r;
  r.episode_id = get_string(j, "episode_id", "");
  r.scene_id = get_string(j, "scene_id", "");
  r.category = get_string(j, "category", "");
  r.agent = get_string(j, "agent", "");
  r.session = get_string(j, "session", "");
  r.server = get_string(j, "server", "");
  r.metrics = metrics_from_json(field(j, "metrics", ""));
  r.failure_mode = get_string(j, "failure_mode", "");
  r.failed = get_bool(j, "failed", "");
  r.reason = get_string(j, "reason", "");
  r.action_entropy = get_float(j, "action_entropy", "");
  r.wall_seconds = get_double(j, "wall_seconds", "");
  return r;
}

std::string Journal::server_identity() { return hostname() + ":" + std::to_string(::getpid()); }

namespace {

// --repair-journal: the complete lines that are not records go to episodes.rejected.jsonl, the
// rest (the torn tail included) replace the journal (temp + rename); returns how many moved
int repair_journal(const fs::path& journal, const fs::path& rejected) {
  Fd fd(::open(journal.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) return errno == ENOENT ? 0 : (throw_errno(journal, "cannot open the journal to repair it", errno), 0);
  FileLock lock(fd.get(), LOCK_EX, journal);
  const std::string bytes = read_range(fd.get(), 0, file_size(fd.get(), journal), journal);
  std::string good, bad;
  size_t pos = 0;
  int moved = 0;
  for (size_t nl = bytes.find('\n'); nl != std::string::npos; nl = bytes.find('\n', pos)) {
    const std::string line = bytes.substr(pos, nl - pos + 1);
    bool ok = line.find_first_not_of(" \t\r\n") == std::string::npos;
    if (!ok) {
      try {
        record_from_json(line.substr(0, line.size() - 1));
        ok = true;
      } catch (const Error&) {
      }
    }
    (ok ? good : bad) += line;
    moved += ok ? 0 : 1;
    pos = nl + 1;
  }
  if (moved == 0) return 0;
  good += bytes.substr(pos);
  {
    Fd out(::open(rejected.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644));
    if (out.get() < 0 || ::write(out.get(), bad.data(), bad.size()) != static_cast<ssize_t>(bad.size()) ||
        ::fsync(out.get()) != 0)
      throw_errno(rejected, "cannot write the rejected lines", errno);
  }
  write_file_atomically(journal, good);
  return moved;
}

}  // namespace

Journal::Journal(const fs::path& run_dir, const Log& log, bool repair) : log_(&log), identity_(server_identity()) {
  // the directories, then the journal (its creation made durable)
  std::error_code ec;
  fs::create_directories(run_dir / "claims", ec);
  if (ec) throw Error(run_dir.string() + ": cannot create the run directory (" + ec.message() + ")");
  run_dir_ = fs::canonical(run_dir, ec);
  if (ec) throw Error(run_dir.string() + ": cannot resolve the run directory (" + ec.message() + ")");
  journal_path_ = run_dir_ / "episodes.jsonl";
  if (repair) {
    const fs::path rejected = run_dir_ / "episodes.rejected.jsonl";
    const int moved = repair_journal(journal_path_, rejected);
    if (moved > 0) log_->warning(journal_path_.string() + ": --repair-journal moved " + std::to_string(moved) +
                                 " line(s) that are not records to " + rejected.string());
  }
  fd_ = ::open(journal_path_.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw_errno(journal_path_, "cannot open the journal", errno);
  read_fd_ = ::open(journal_path_.c_str(), O_RDONLY | O_CLOEXEC);
  if (read_fd_ < 0) {
    const int err = errno;
    ::close(fd_);
    throw_errno(journal_path_, "cannot open the journal for reading", err);
  }
  try {
    fsync_directory(run_dir_);
    fsync_directory(run_dir_ / "claims");
    refresh();
    opened_ = true;
    // a claim of a recorded episode is left by a crash between an append and the claim's
    // removal: it guards nothing now, so it goes
    for (const fs::directory_entry& entry : fs::directory_iterator(run_dir_ / "claims", ec)) {
      const std::string name = entry.path().filename().string();
      constexpr std::string_view kSuffix = ".claim";
      if (name.size() > kSuffix.size() && name.ends_with(kSuffix) &&
          recorded_.count(name.substr(0, name.size() - kSuffix.size()))) {
        log_->info(entry.path().string() + ": removed the claim of a recorded episode (left by a crash)");
        ::unlink(entry.path().c_str());
      }
    }
  } catch (...) {
    ::close(fd_);
    ::close(read_fd_);
    throw;
  }
}

Journal::~Journal() {
  // claims still held are released: their episodes run again (the header's release())
  for (const std::string& key : std::set<std::string>(held_)) {
    try {
      release(key);
    } catch (const Error& e) {
      log_->warning(e.what());
    }
  }
  ::close(fd_);
  ::close(read_fd_);
}

fs::path Journal::claim_path(const std::string& key) const { return run_dir_ / "claims" / (key + ".claim"); }

fs::path Journal::trace_path(const std::string& key) const { return run_dir_ / "traces" / (key + ".jsonl"); }

bool Journal::claimed(const std::string& key) const {
  std::error_code ec;
  return fs::exists(claim_path(key), ec);
}

void Journal::refresh() {
  // under a shared lock no append is in progress, so bytes after the last newline are a line
  // torn by a crash, never one being written
  FileLock lock(read_fd_, LOCK_SH, journal_path_);
  const uint64_t size = file_size(read_fd_, journal_path_);
  if (size < read_offset_) {
    throw Error(journal_path_.string() + ": the journal shrank from " + std::to_string(read_offset_) +
                " to " + std::to_string(size) + " bytes (was it edited or replaced?)");
  }
  if (size == read_offset_) return;
  const std::string bytes = read_range(read_fd_, read_offset_, size - read_offset_, journal_path_);

  // every complete line, in order
  size_t pos = 0;
  for (size_t nl = bytes.find('\n'); nl != std::string::npos; nl = bytes.find('\n', pos)) {
    const std::string line = bytes.substr(pos, nl - pos);
    const int line_no = lines_read_ + 1;
    if (line.find_first_not_of(" \t\r") != std::string::npos) {
      EpisodeRecord r;
      bool valid = true;
      try {
        r = record_from_json(line);
      } catch (const Error& e) {
        const std::string where = journal_path_.string() + ":" + std::to_string(line_no) + ": " + e.what();
        // at the start it refuses (its records may be lost otherwise); a line another writer
        // appends while this one runs is skipped
        if (!opened_) throw Error(where + " (onav-server --repair-journal moves such lines aside)");
        log_->error(where + ": skipped (not a record of this format; counted in results.json)");
        ++skipped_;
        valid = false;
      }
      if (valid) {
        const std::string key = episode_key(r.scene_id, r.episode_id);
        const auto [it, inserted] = recorded_.emplace(key, line_no);
        if (inserted) {
          records_.push_back(std::move(r));
        } else {
          ++duplicates_;
          log_->error(journal_path_.string() + ":" + std::to_string(line_no) + ": episode " + key +
                      " is recorded again (first at line " + std::to_string(it->second) +
                      "): the first record is kept");
        }
      }
    }
    lines_read_ = line_no;
    read_offset_ += nl + 1 - pos;
    pos = nl + 1;
  }

  // a torn tail, counted once
  if (pos < bytes.size() && torn_offset_ != read_offset_) {
    torn_offset_ = read_offset_;
    ++torn_lines_;
    log_->warning(journal_path_.string() + ":" + std::to_string(lines_read_ + 1) + ": a torn line (" +
                  std::to_string(bytes.size() - pos) +
                  " bytes with no newline, left by a crash) is ignored; the next append cuts it off");
  }
}

bool Journal::recorded(const std::string& key) {
  refresh();
  return recorded_.count(key) > 0;
}

bool Journal::claim(const std::string& key) {
  refresh();
  if (recorded_.count(key) > 0) return false;
  if (held_.count(key) > 0) return true;
  const fs::path path = claim_path(key);
  if (!create_claim(path, identity_) && !take_over_stale(key)) return false;
  held_.insert(key);
  {
    std::lock_guard<std::mutex> lock(held_mutex());
    held_in_process().insert(path.string());
  }
  // recorded by another server between the refresh and the claim: it appends before it drops
  // its claim, so its line is in the journal by now
  refresh();
  if (recorded_.count(key) > 0) {
    release(key);
    return false;
  }
  return true;
}

bool Journal::take_over_stale(const std::string& key) {
  const fs::path path = claim_path(key);
  // one takeover at a time across processes: two servers that both saw the dead owner must
  // not both unlink and claim (the second would unlink the first's fresh claim)
  const fs::path lock_path = run_dir_ / "claims" / kTakeoverLock;
  Fd lock_fd(::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644));
  if (lock_fd.get() < 0) throw_errno(lock_path, "cannot open", errno);
  FileLock lock(lock_fd.get(), LOCK_EX, lock_path);

  int err = 0;
  const std::string owner = read_owner(path, &err);
  if (err == ENOENT) return create_claim(path, identity_);  // released meanwhile
  if (err != 0) throw_errno(path, "cannot read the claim", err);

  // whether the owner is gone
  std::string why;
  const auto [host, pid] = parse_owner(owner);
  if (pid < 0) {
    // no owner written: stale once old enough that its creator cannot still be writing it
    std::error_code ec;
    const auto age = fs::file_time_type::clock::now() - fs::last_write_time(path, ec);
    if (ec || std::chrono::duration<double>(age).count() < kOwnerlessClaimSeconds) return false;
    why = "with no owner (\"" + owner + "\") for " +
          std::to_string(static_cast<long>(std::chrono::duration<double>(age).count())) + " s";
  } else if (owner == identity_) {
    std::lock_guard<std::mutex> held_lock(held_mutex());
    if (held_in_process().count(path.string()) > 0) return false;  // another Journal of ours
    why = "of an earlier process with this host and pid (" + owner + ")";
  } else {
    if (host != hostname()) return false;  // cannot tell whether it lives: not taken over
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) return false;  // alive (or EPERM)
    why = "of " + owner + ", which is no longer running";
  }

  // take it over: unlink, then O_EXCL as any claim (a fresh claimer may win the gap: fine)
  if (::unlink(path.c_str()) != 0 && errno != ENOENT) throw_errno(path, "cannot remove the stale claim", errno);
  if (!create_claim(path, identity_)) return false;
  log_->info("claims/" + key + ".claim: took over the claim " + why);
  return true;
}

void Journal::release(const std::string& key) {
  if (held_.erase(key) == 0) return;
  const fs::path path = claim_path(key);
  {
    std::lock_guard<std::mutex> lock(held_mutex());
    held_in_process().erase(path.string());
  }
  int err = 0;
  const std::string owner = read_owner(path, &err);
  if (err == ENOENT) return;
  if (owner != identity_) {
    log_->warning(path.string() + ": the claim is now " + owner + "'s, not ours (" + identity_ + "): left as it is");
    return;
  }
  if (::unlink(path.c_str()) != 0 && errno != ENOENT) throw_errno(path, "cannot remove the claim", errno);
}

void Journal::append(const EpisodeRecord& record) {
  const std::string line = record_to_json(record) + "\n";
  {
    FileLock lock(fd_, LOCK_EX, journal_path_);
    // a torn tail (a crashed writer's) is cut off first, so that the file stays one record
    // per line: terminating it instead would leave an invalid line for every reader to skip
    // forever. No append is in progress while we hold the lock, so the tail is truly torn.
    uint64_t size = file_size(fd_, journal_path_);
    if (size > 0 && read_range(read_fd_, size - 1, 1, journal_path_) != "\n") {
      const uint64_t end = end_of_last_line(read_fd_, size, journal_path_);
      if (::ftruncate(fd_, static_cast<off_t>(end)) != 0) throw_errno(journal_path_, "cannot cut off a torn line", errno);
      if (torn_offset_ != end) {
        torn_offset_ = end;
        ++torn_lines_;
      }
      log_->warning(journal_path_.string() + ": cut off a torn last line of " + std::to_string(size - end) +
                    " bytes (left by a crash) before appending");
      size = end;
    }

    // the whole line in one write(), then fsync; a short write is undone
    ssize_t n = -1;
    do {
      n = ::write(fd_, line.data(), line.size());
    } while (n < 0 && errno == EINTR);
    if (n != static_cast<ssize_t>(line.size())) {
      const int err = n < 0 ? errno : ENOSPC;
      if (n > 0 && ::ftruncate(fd_, static_cast<off_t>(size)) != 0) {
        log_->error(journal_path_.string() + ": cannot undo a short write (" + error_text(errno) + ")");
      }
      throw_errno(journal_path_, "cannot append episode " + record.episode_id, err);
    }
    if (::fsync(fd_) != 0) throw_errno(journal_path_, "cannot sync after appending episode " + record.episode_id, errno);
  }
  // the claim is dropped only once the record is on disk
  release(episode_key(record.scene_id, record.episode_id));
  refresh();
}

std::vector<EpisodeRecord> Journal::records() {
  refresh();
  return records_;
}

std::vector<EpisodeRecord> read_journal_records(const fs::path& run_dir) {
  const fs::path journal = run_dir / "episodes.jsonl";
  std::ifstream lines(journal);
  if (!lines) throw Error(journal.string() + ": cannot read the run's journal");
  std::vector<EpisodeRecord> records;
  std::set<std::string> seen;
  int n = 0;
  for (std::string line; std::getline(lines, line);) {
    ++n;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    EpisodeRecord rec;
    try {
      rec = record_from_json(line);
    } catch (const Error& x) {
      throw Error(journal.string() + ":" + std::to_string(n) + ": " + x.what());
    }
    if (seen.insert(episode_key(rec.scene_id, rec.episode_id)).second) records.push_back(std::move(rec));
  }
  return records;
}

}  // namespace onav::service
