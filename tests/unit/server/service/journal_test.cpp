// The journal with real files and, where concurrency is the point, real processes (fork).
#include "server/service/journal.h"

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <limits>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "common/check.h"

namespace onav::service {
namespace {

namespace fs = std::filesystem;

constexpr float kInf = std::numeric_limits<float>::infinity();

class JournalTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("onav-journal-test-" + std::to_string(::getpid()) + "-" + info->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string journal_text() const {
    std::ifstream in(dir_ / "episodes.jsonl", std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

  fs::path dir_;
};

EpisodeRecord record(const std::string& scene, const std::string& id, float success = 1) {
  EpisodeRecord r;
  r.episode_id = id;
  r.scene_id = scene;
  r.category = "chair";
  r.agent = "oracle";
  r.session = "s-1";
  r.server = Journal::server_identity();
  r.metrics.success = success;
  r.metrics.distance_to_goal = 0.05f;
  r.failure_mode = success > 0 ? "success" : "explore";
  return r;
}

// Every field distinct from its default; distance_to_goal +inf.
EpisodeRecord full_record() {
  EpisodeRecord r;
  r.episode_id = "1486";
  r.scene_id = "mp3d/x8F5xyUWy9e/x8F5xyUWy9e.glb";
  r.category = "chest_of_drawers";
  r.agent = "my \"agent\" v2";
  r.session = "session-7";
  r.server = "node3:4242";
  r.metrics.distance_to_goal = kInf;
  r.metrics.success = 0;
  r.metrics.spl = 0.25f;
  r.metrics.softspl = 0.1f;
  r.metrics.d0 = 7.123456f;
  r.metrics.steps = 500;
  r.metrics.path_length = 31.3f;
  r.metrics.collisions = 12;
  r.metrics.coverage_voxels = 9;
  r.metrics.coverage_cells = 140;
  r.metrics.called_stop = true;
  r.metrics.max_sge = 0.0625f;
  r.metrics.anomalies = 2;
  r.failure_mode = "agent_lost";
  r.failed = true;
  r.reason = "no action within 30 s\nlast seen step 41";
  r.action_entropy = 1.2345678f;
  r.wall_seconds = 12.75;
  return r;
}

void expect_equal(const EpisodeRecord& a, const EpisodeRecord& b) {
  EXPECT_EQ(a.episode_id, b.episode_id);
  EXPECT_EQ(a.scene_id, b.scene_id);
  EXPECT_EQ(a.category, b.category);
  EXPECT_EQ(a.agent, b.agent);
  EXPECT_EQ(a.session, b.session);
  EXPECT_EQ(a.server, b.server);
  EXPECT_EQ(a.metrics.distance_to_goal, b.metrics.distance_to_goal);
  EXPECT_EQ(a.metrics.success, b.metrics.success);
  EXPECT_EQ(a.metrics.spl, b.metrics.spl);
  EXPECT_EQ(a.metrics.softspl, b.metrics.softspl);
  EXPECT_EQ(a.metrics.d0, b.metrics.d0);
  EXPECT_EQ(a.metrics.steps, b.metrics.steps);
  EXPECT_EQ(a.metrics.path_length, b.metrics.path_length);
  EXPECT_EQ(a.metrics.collisions, b.metrics.collisions);
  EXPECT_EQ(a.metrics.coverage_voxels, b.metrics.coverage_voxels);
  EXPECT_EQ(a.metrics.coverage_cells, b.metrics.coverage_cells);
  EXPECT_EQ(a.metrics.called_stop, b.metrics.called_stop);
  EXPECT_EQ(a.metrics.max_sge, b.metrics.max_sge);
  EXPECT_EQ(a.metrics.anomalies, b.metrics.anomalies);
  EXPECT_EQ(a.failure_mode, b.failure_mode);
  EXPECT_EQ(a.failed, b.failed);
  EXPECT_EQ(a.reason, b.reason);
  EXPECT_EQ(a.action_entropy, b.action_entropy);
  EXPECT_EQ(a.wall_seconds, b.wall_seconds);
}

// A pid that is certainly dead: a child that exited and was reaped.
pid_t dead_pid() {
  const pid_t pid = ::fork();
  if (pid == 0) ::_exit(0);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return pid;
}

std::string hostname_of(const std::string& identity) { return identity.substr(0, identity.rfind(':')); }

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(RecordJson, RoundTripsEveryFieldIncludingInfinity) {
  const EpisodeRecord r = full_record();
  const std::string line = record_to_json(r);
  EXPECT_EQ(line.find('\n'), std::string::npos);
  EXPECT_NE(line.find("\"distance_to_goal\":\"inf\""), std::string::npos) << line;
  EXPECT_NE(line.find("\"d0\":7.123456,"), std::string::npos) << "shortest float text: " << line;
  expect_equal(record_from_json(line), r);

  // -inf and nan too
  EpisodeRecord odd = r;
  odd.metrics.distance_to_goal = -kInf;
  odd.metrics.max_sge = std::nanf("");
  const EpisodeRecord back = record_from_json(record_to_json(odd));
  EXPECT_EQ(back.metrics.distance_to_goal, -kInf);
  EXPECT_TRUE(std::isnan(back.metrics.max_sge));
}

TEST(RecordJson, RefusesMalformedLinesNamingTheField) {
  EXPECT_THROW(record_from_json("{\"episode_id\": "), Error);
  std::string line = record_to_json(full_record());
  try {
    std::string bad = line;
    bad.replace(bad.find("\"steps\":500"), 11, "\"steps\":\"many\"");
    record_from_json(bad);
    FAIL() << "accepted " << bad;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("metrics.steps must be an integer"), std::string::npos) << e.what();
  }
  try {
    std::string bad = line;
    bad.replace(bad.find("\"inf\""), 5, "\"infinite\"");
    record_from_json(bad);
    FAIL() << "accepted " << bad;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("metrics.distance_to_goal must be a number"), std::string::npos) << e.what();
  }
  try {
    std::string bad = line;
    bad.replace(bad.find("\"reason\""), 8, "\"cause\"");
    record_from_json(bad);
    FAIL() << "accepted " << bad;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("reason is missing"), std::string::npos) << e.what();
  }
}

TEST(EpisodeKey, IsAFileNameAndTellsPairsApart) {
  EXPECT_EQ(episode_key("mp3d/x8F5xyUWy9e/x8F5xyUWy9e.glb", "12"), "mp3d%2Fx8F5xyUWy9e%2Fx8F5xyUWy9e.glb@12");
  EXPECT_NE(episode_key("a/b", "c"), episode_key("a", "b/c"));
  EXPECT_NE(episode_key("a@b", "c"), episode_key("a", "b@c"));
  const std::string long_key = episode_key(std::string(300, 'x'), "1");
  const std::string other = episode_key(std::string(300, 'x'), "2");
  EXPECT_EQ(long_key.size(), 200u);
  EXPECT_NE(long_key, other);
  for (const char c : long_key + episode_key("../é x", "\n")) {
    EXPECT_TRUE(std::isalnum(static_cast<unsigned char>(c)) || std::string("._-%@~").find(c) != std::string::npos) << c;
  }
}

TEST_F(JournalTest, AppendsAndReadsBackEveryField) {
  const EpisodeRecord r = full_record();
  {
    Journal journal(dir_, Log::silent());
    EXPECT_TRUE(journal.records().empty());
    journal.append(r);
    ASSERT_EQ(journal.records().size(), 1u);
    expect_equal(journal.records()[0], r);
  }
  Journal again(dir_, Log::silent());
  ASSERT_EQ(again.records().size(), 1u);
  expect_equal(again.records()[0], r);
  EXPECT_TRUE(again.recorded(episode_key(r.scene_id, r.episode_id)));
  const std::string text = journal_text();
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1);
  EXPECT_EQ(text.back(), '\n');
}

TEST_F(JournalTest, ATornLastLineIsIgnoredAndTheNextAppendCutsItOff) {
  {
    Journal journal(dir_, Log::silent());
    journal.append(record("s", "1"));
    journal.append(record("s", "2"));
  }
  // a crash in the middle of the third line
  const std::string third = record_to_json(record("s", "3"));
  {
    std::ofstream out(dir_ / "episodes.jsonl", std::ios::binary | std::ios::app);
    out << third.substr(0, third.size() / 2);
  }
  std::vector<std::string> logged;
  const Log log([&](LogLevel, const std::string& m) { logged.push_back(m); });
  Journal journal(dir_, log);
  EXPECT_EQ(journal.records().size(), 2u);
  EXPECT_EQ(journal.torn_lines(), 1);
  EXPECT_FALSE(journal.recorded(episode_key("s", "3")));
  ASSERT_FALSE(logged.empty());
  EXPECT_NE(logged[0].find("episodes.jsonl:3: a torn line"), std::string::npos) << logged[0];
  EXPECT_EQ(journal.torn_lines(), 1) << "counted once, however often it is read";

  // the next append leaves the file one whole record per line
  EXPECT_TRUE(journal.claim(episode_key("s", "3")));
  journal.append(record("s", "3"));
  const std::string text = journal_text();
  EXPECT_EQ(text.back(), '\n');
  std::istringstream lines(text);
  std::string line;
  int n = 0;
  while (std::getline(lines, line)) {
    EXPECT_NO_THROW(record_from_json(line)) << "line " << n + 1 << ": " << line;
    ++n;
  }
  EXPECT_EQ(n, 3);
  Journal fresh(dir_, Log::silent());
  EXPECT_EQ(fresh.records().size(), 3u);
  EXPECT_EQ(fresh.torn_lines(), 0);
  EXPECT_EQ(fresh.records()[2].episode_id, "3");
}

TEST_F(JournalTest, AMalformedCompleteLineIsAnErrorNamingFileAndLine) {
  {
    Journal journal(dir_, Log::silent());
    journal.append(record("s", "1"));
  }
  {
    std::ofstream out(dir_ / "episodes.jsonl", std::ios::binary | std::ios::app);
    out << "{\"not\": \"a record\"}\n";
  }
  try {
    Journal journal(dir_, Log::silent());
    FAIL() << "accepted a malformed line";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("episodes.jsonl:2: format_version is missing"), std::string::npos) << e.what();
  }
}

TEST_F(JournalTest, ABadLineAppendedWhileItRunsIsSkippedAndRepairMovesItAside) {
  std::vector<std::string> errors;
  const Log log([&](LogLevel level, const std::string& m) {
    if (level == LogLevel::kError) errors.push_back(m);
  });
  {
    Journal running(dir_, log);
    running.append(record("s", "1"));
    // another writer (a newer server, say) appends what this one cannot read
    std::ofstream(dir_ / "episodes.jsonl", std::ios::binary | std::ios::app)
        << "{\"format_version\": 99, \"episode_id\": \"x\"}\n";
    running.append(record("s", "2"));
    EXPECT_EQ(running.records().size(), 2u);
    EXPECT_TRUE(running.recorded(episode_key("s", "2")));
    EXPECT_EQ(running.skipped_lines(), 1);
    ASSERT_EQ(errors.size(), 1u);
    EXPECT_NE(errors[0].find("episodes.jsonl:2: format_version 99"), std::string::npos) << errors[0];
    EXPECT_NE(errors[0].find("skipped"), std::string::npos) << errors[0];
  }
  // at the start it still refuses, naming the line and the way out
  try {
    Journal again(dir_, Log::silent());
    FAIL() << "opened a journal with a bad line";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("episodes.jsonl:2:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--repair-journal"), std::string::npos) << e.what();
  }
  // --repair-journal: the line moves aside, every record stays
  Journal repaired(dir_, Log::silent(), /*repair=*/true);
  EXPECT_EQ(repaired.records().size(), 2u);
  EXPECT_EQ(repaired.skipped_lines(), 0);
  std::ifstream rejected(dir_ / "episodes.rejected.jsonl");
  std::string line;
  ASSERT_TRUE(std::getline(rejected, line));
  EXPECT_NE(line.find("\"format_version\": 99"), std::string::npos) << line;
  repaired.append(record("s", "3"));
  EXPECT_EQ(Journal(dir_, Log::silent()).records().size(), 3u);
}

TEST_F(JournalTest, ARestartedServerResumesFromTheJournal) {
  {
    Journal first(dir_, Log::silent());
    for (const char* id : {"1", "2", "3"}) {
      ASSERT_TRUE(first.claim(episode_key("s", id)));
      first.append(record("s", id));
    }
    // one in flight when the server stops: released, not recorded
    ASSERT_TRUE(first.claim(episode_key("s", "4")));
  }
  Journal second(dir_, Log::silent());
  for (const char* id : {"1", "2", "3"}) EXPECT_TRUE(second.recorded(episode_key("s", id))) << id;
  EXPECT_FALSE(second.recorded(episode_key("s", "4")));
  EXPECT_FALSE(second.claim(episode_key("s", "2"))) << "a recorded episode is never claimed again";
  EXPECT_TRUE(second.claim(episode_key("s", "4")));
  const std::vector<EpisodeRecord> records = second.records();
  ASSERT_EQ(records.size(), 3u);
  EXPECT_EQ(records[0].episode_id, "1");
  EXPECT_EQ(records[2].episode_id, "3");
}

TEST_F(JournalTest, AClaimLeftBehindByACrashAfterItsAppendIsRemovedOnOpen) {
  {
    Journal first(dir_, Log::silent());
    ASSERT_TRUE(first.claim(episode_key("s", "1")));
    first.append(record("s", "1"));
  }
  // a server killed between the append's fsync and the claim's removal leaves this
  const fs::path claim = dir_ / "claims" / (episode_key("s", "1") + ".claim");
  std::ofstream(claim) << "otherhost:1";
  const fs::path unrecorded = dir_ / "claims" / (episode_key("s", "2") + ".claim");
  std::ofstream(unrecorded) << "otherhost:1";
  Journal second(dir_, Log::silent());
  EXPECT_FALSE(fs::exists(claim));
  EXPECT_TRUE(fs::exists(unrecorded)) << "a claim of an unrecorded episode is not ours to drop";
}

TEST_F(JournalTest, RecordedSeesLinesAppendedByOthers) {
  Journal a(dir_, Log::silent());
  Journal b(dir_, Log::silent());
  EXPECT_FALSE(b.recorded(episode_key("s", "1")));
  a.append(record("s", "1"));
  EXPECT_TRUE(b.recorded(episode_key("s", "1")));
  a.append(record("s", "2"));
  a.append(record("s", "3"));
  EXPECT_EQ(b.records().size(), 3u);
  EXPECT_FALSE(b.claim(episode_key("s", "2")));
}

TEST_F(JournalTest, ADuplicateIsReportedAndTheFirstRecordKept) {
  std::vector<std::string> errors;
  const Log log([&](LogLevel level, const std::string& m) {
    if (level == LogLevel::kError) errors.push_back(m);
  });
  Journal journal(dir_, log);
  journal.append(record("s", "1", 1));
  journal.append(record("s", "2", 0));
  journal.append(record("s", "1", 0));
  const std::vector<EpisodeRecord> records = journal.records();
  ASSERT_EQ(records.size(), 2u);
  EXPECT_EQ(records[0].metrics.success, 1.0f) << "the first is kept";
  EXPECT_EQ(journal.duplicate_records(), 1);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_NE(errors[0].find("episodes.jsonl:3: episode s@1 is recorded again (first at line 1)"), std::string::npos)
      << errors[0];
  Journal reader(dir_, Log::silent());
  EXPECT_EQ(reader.duplicate_records(), 1);
}

TEST_F(JournalTest, AClaimIsExclusiveAndReleaseGivesItBack) {
  Journal a(dir_, Log::silent());
  Journal b(dir_, Log::silent());
  const std::string key = episode_key("s", "1");
  EXPECT_TRUE(a.claim(key));
  EXPECT_TRUE(a.claim(key)) << "claiming what one holds is idempotent";
  EXPECT_EQ(read_file(dir_ / "claims" / (key + ".claim")), Journal::server_identity());
  EXPECT_FALSE(b.claim(key)) << "another Journal of this process";
  b.release(key);  // not b's: nothing happens
  EXPECT_TRUE(fs::exists(dir_ / "claims" / (key + ".claim")));
  a.release(key);
  EXPECT_FALSE(fs::exists(dir_ / "claims" / (key + ".claim")));
  EXPECT_TRUE(b.claim(key));
  b.append(record("s", "1"));
  EXPECT_FALSE(fs::exists(dir_ / "claims" / (key + ".claim"))) << "append drops the claim";
  EXPECT_FALSE(a.claim(key));
}

TEST_F(JournalTest, AClaimIsExclusiveAcrossProcesses) {
  Journal parent(dir_, Log::silent());
  const std::string key = episode_key("s", "1");
  ASSERT_TRUE(parent.claim(key));
  // a child (another pid, alive owner) cannot take it; once released it can
  auto child_claims = [&]() {
    const pid_t pid = ::fork();
    if (pid == 0) {
      int code = 2;
      try {
        Journal child(dir_, Log::silent());
        code = child.claim(key) ? 0 : 1;
        if (code == 0) child.append(record("s", "1"));
      } catch (...) {
      }
      ::_exit(code);
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  EXPECT_EQ(child_claims(), 1);
  parent.release(key);
  EXPECT_EQ(child_claims(), 0);
  EXPECT_TRUE(parent.recorded(key));
}

TEST_F(JournalTest, ConcurrentServersRecordEveryEpisodeExactlyOnce) {
  constexpr int kServers = 4;
  constexpr int kEpisodes = 60;
  { Journal setup(dir_, Log::silent()); }
  int go[2];
  ASSERT_EQ(::pipe(go), 0);
  std::vector<pid_t> children;
  for (int s = 0; s < kServers; ++s) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(go[1]);
      char c;
      const bool started = ::read(go[0], &c, 1) == 0;  // EOF: every server starts at once
      int code = started ? 0 : 3;
      try {
        Journal journal(dir_, Log::silent());
        // every server walks the split in order, as servers sharing one split do; every other
        // episode one of them gives back once before running it (a SIGTERM'd episode)
        for (int e = 0; e < kEpisodes; ++e) {
          const std::string id = std::to_string(e);
          const std::string key = episode_key("scene", id);
          if (journal.recorded(key) || !journal.claim(key)) continue;
          if (e % 2 == 0 && s == e % kServers) {
            journal.release(key);
            if (!journal.claim(key)) continue;
          }
          EpisodeRecord r = record("scene", id);
          journal.append(r);
        }
      } catch (const std::exception&) {
        code = 2;
      }
      ::_exit(code);
    }
    children.push_back(pid);
  }
  ::close(go[0]);
  ::close(go[1]);
  for (const pid_t pid : children) {
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "status " << status;
  }

  // every key exactly once, the file line-valid, no claim left
  Journal journal(dir_, Log::silent());
  EXPECT_EQ(journal.duplicate_records(), 0);
  EXPECT_EQ(journal.torn_lines(), 0);
  const std::vector<EpisodeRecord> records = journal.records();
  EXPECT_EQ(records.size(), static_cast<size_t>(kEpisodes));
  std::set<std::string> ids, servers;
  for (const EpisodeRecord& r : records) {
    ids.insert(r.episode_id);
    servers.insert(r.server);
  }
  EXPECT_EQ(ids.size(), static_cast<size_t>(kEpisodes));
  const std::string text = journal_text();
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), kEpisodes);
  for (const auto& entry : fs::directory_iterator(dir_ / "claims")) {
    EXPECT_NE(entry.path().extension(), ".claim") << entry.path();
  }
  std::cout << "[ info ] " << servers.size() << " of " << kServers << " servers recorded episodes\n";
}

TEST_F(JournalTest, AStaleClaimOfADeadProcessOfThisHostIsTakenOver) {
  const std::string me = Journal::server_identity();
  const std::string host = hostname_of(me);
  const std::string key = episode_key("s", "1");
  fs::create_directories(dir_ / "claims");
  write_file(dir_ / "claims" / (key + ".claim"), host + ":" + std::to_string(dead_pid()));

  std::vector<std::string> logged;
  const Log log([&](LogLevel, const std::string& m) { logged.push_back(m); });
  Journal journal(dir_, log);
  EXPECT_TRUE(journal.claim(key));
  EXPECT_EQ(read_file(dir_ / "claims" / (key + ".claim")), me);
  ASSERT_FALSE(logged.empty());
  EXPECT_NE(logged.back().find("which is no longer running"), std::string::npos) << logged.back();
}

TEST_F(JournalTest, LiveForeignAndFreshOwnerlessClaimsAreNotTakenOver) {
  const std::string host = hostname_of(Journal::server_identity());
  fs::create_directories(dir_ / "claims");
  // a live process of this host: a child waiting on a pipe
  int hold[2];
  ASSERT_EQ(::pipe(hold), 0);
  const pid_t alive = ::fork();
  if (alive == 0) {
    ::close(hold[1]);
    char c;
    [[maybe_unused]] const ssize_t n = ::read(hold[0], &c, 1);
    ::_exit(0);
  }
  ::close(hold[0]);
  const std::string live = episode_key("s", "live"), foreign = episode_key("s", "foreign"),
                    ownerless = episode_key("s", "ownerless"), old_ownerless = episode_key("s", "old");
  write_file(dir_ / "claims" / (live + ".claim"), host + ":" + std::to_string(alive));
  write_file(dir_ / "claims" / (foreign + ".claim"), "some-other-host.example:" + std::to_string(dead_pid()));
  write_file(dir_ / "claims" / (ownerless + ".claim"), "");
  write_file(dir_ / "claims" / (old_ownerless + ".claim"), "");
  const fs::path old_path = dir_ / "claims" / (old_ownerless + ".claim");
  fs::last_write_time(old_path, fs::last_write_time(old_path) - std::chrono::minutes(5));

  Journal journal(dir_, Log::silent());
  EXPECT_FALSE(journal.claim(live));
  EXPECT_FALSE(journal.claim(foreign)) << "another host's pids cannot be checked";
  EXPECT_FALSE(journal.claim(ownerless)) << "its creator may still be writing it";
  EXPECT_TRUE(journal.claim(old_ownerless)) << "a creator that died between create and write";

  // once the owner dies, its claim is taken over
  ::close(hold[1]);
  int status = 0;
  ::waitpid(alive, &status, 0);
  EXPECT_TRUE(journal.claim(live));
}

TEST_F(JournalTest, AClaimOfAnEarlierProcessWithOurPidIsTakenOver) {
  // a restarted container runs as the same host and pid as the server it replaces
  const std::string key = episode_key("s", "1");
  fs::create_directories(dir_ / "claims");
  write_file(dir_ / "claims" / (key + ".claim"), Journal::server_identity());
  Journal journal(dir_, Log::silent());
  EXPECT_TRUE(journal.claim(key));
}

}  // namespace
}  // namespace onav::service
