// results.json against hand-computed means and confidence intervals, progress lines, and
// trace files, with real files in a temporary directory.
#include "server/service/results.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/check.h"

namespace onav::service {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr double kTol = 1e-6;

class ResultsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("onav-results-test-" + std::to_string(::getpid()) + "-" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

EpisodeRecord rec(const std::string& scene, const std::string& id, const std::string& category, float success,
                  float spl, float softspl, float distance, const std::string& mode, double wall) {
  EpisodeRecord r;
  r.scene_id = scene;
  r.episode_id = id;
  r.category = category;
  r.agent = "oracle";
  r.server = id == "5" ? "b:2" : "a:1";
  r.metrics.success = success;
  r.metrics.spl = spl;
  r.metrics.softspl = softspl;
  r.metrics.distance_to_goal = distance;
  r.metrics.anomalies = id == "2" ? 3 : 0;
  r.failure_mode = mode;
  r.wall_seconds = wall;
  return r;
}

// Five episodes over two scenes and three categories; one unreachable (+inf), one failed (the
// agent was lost: it scores 0 whatever its metrics say).
std::vector<EpisodeRecord> records() {
  std::vector<EpisodeRecord> r = {
      rec("A", "1", "chair", 1, 0.8f, 0.9f, 0.05f, "success", 10),
      rec("A", "2", "bed", 0, 0, 0.4f, 2.0f, "explore", 20),
      rec("B", "3", "chair", 1, 0.5f, 0.6f, 0.08f, "success", 30),
      rec("B", "4", "tv_monitor", 0, 0, 0, kInf, "quit", 5),
      rec("B", "5", "chair", 0, 0, 0.7f, 1.5f, "agent_lost", 2.5),
  };
  r[4].failed = true;
  r[4].reason = "the agent stopped answering";
  r[4].metrics.spl = 0.3f;  // what the metrics said when it was lost: not counted
  return r;
}

RunIdentity identity() {
  RunIdentity id;
  id.dataset_path = "/data/val.json.gz";
  id.dataset_hash = "ab12";
  id.server_version = "0.1.0-g1234567";
  id.mode = "challenge";
  id.config = task::config_for(onav::Mode::kChallenge);
  id.agent = "oracle";
  id.split_episodes = 6;
  return id;
}

void expect_stat(const json& s, double mean, double ci95, size_t n, const std::string& what) {
  EXPECT_NEAR(s.at("mean").get<double>(), mean, kTol) << what;
  if (std::isnan(ci95)) EXPECT_TRUE(s.at("ci95").is_null()) << what << ": an undefined interval is null";
  else EXPECT_NEAR(s.at("ci95").get<double>(), ci95, kTol) << what;
  EXPECT_EQ(s.at("n").get<size_t>(), n) << what;
}

TEST_F(ResultsTest, MeansAndConfidenceIntervalsAreTheHandComputedOnes) {
  const fs::path path = dir_ / "run" / "results.json";
  write_results(path, identity(), records());
  const json j = json::parse(read_file(path));

  // 1.96 * sample standard deviation / sqrt(n)
  expect_stat(j["success"], 0.4, 0.48009999, 5, "success");
  expect_stat(j["spl"], 0.26, 0.325619655, 5, "spl");
  expect_stat(j["softspl"], 0.38, 0.341737677, 5, "softspl");
  expect_stat(j["distance_to_goal"], 0.9075, 0.974213165, 4, "distance_to_goal (finite ones)");
  EXPECT_EQ(j["distance_to_goal"]["infinite"], 1);

  EXPECT_EQ(j["episodes"], 5);
  EXPECT_EQ(j["split_episodes"], 6);
  EXPECT_EQ(j["complete"], false);
  EXPECT_EQ(j["failed_episodes"], 1);
  EXPECT_EQ(j["failure_modes"], json({{"agent_lost", 1}, {"explore", 1}, {"quit", 1}, {"success", 2}}));
  EXPECT_EQ(j["agents"], json({{"oracle", 5}}));
  EXPECT_EQ(j["servers"], json({{"a:1", 4}, {"b:2", 1}}));
  EXPECT_EQ(j["anomalies"], 3);
  EXPECT_NEAR(j["wall_seconds"]["total"].get<double>(), 67.5, kTol);
  EXPECT_NEAR(j["wall_seconds"]["mean"].get<double>(), 13.5, kTol);
  EXPECT_NEAR(j["wall_seconds"]["max"].get<double>(), 30, kTol);

  // the run's identity
  const json& id = j["identity"];
  EXPECT_EQ(j["format"], "onav-results");
  EXPECT_EQ(id["dataset_path"], "/data/val.json.gz");
  EXPECT_EQ(id["dataset_hash"], "ab12");
  EXPECT_EQ(id["server_version"], "0.1.0-g1234567");
  EXPECT_EQ(id["mode"], "challenge");
  EXPECT_EQ(id["agent"], "oracle");
  EXPECT_EQ(id["config"]["mode"], "challenge");
  EXPECT_EQ(id["config"]["rules"]["max_steps"], 500);
  EXPECT_EQ(id["config"]["rules"]["success_distance"], 0.1);
  EXPECT_EQ(id["config"]["rules"]["sliding"], false);
  EXPECT_EQ(id["config"]["sensors"]["width"], 640);
  EXPECT_EQ(id["config"]["sensors"]["semantics"], false);
}

TEST_F(ResultsTest, BreakdownsPerCategoryAndPerScene) {
  const fs::path path = dir_ / "results.json";
  write_results(path, identity(), records());
  const json j = json::parse(read_file(path));

  const json& chair = j["by_category"]["chair"];
  EXPECT_EQ(chair["n"], 3);
  expect_stat(chair["success"], 2.0 / 3, 0.653333333, 3, "chair success");
  expect_stat(chair["spl"], 0.433333333, 0.457333333, 3, "chair spl");
  expect_stat(chair["softspl"], 0.5, 0.518567257, 3, "chair softspl");
  EXPECT_EQ(j["by_category"]["bed"]["n"], 1);
  expect_stat(j["by_category"]["bed"]["softspl"], 0.4, NAN, 1, "bed softspl (one episode: no interval)");
  EXPECT_EQ(j["by_category"].size(), 3u);

  const json& a = j["by_scene"]["A"];
  EXPECT_EQ(a["n"], 2);
  expect_stat(a["success"], 0.5, 0.98, 2, "A success");
  expect_stat(a["spl"], 0.4, 0.784, 2, "A spl");
  expect_stat(a["softspl"], 0.65, 0.49, 2, "A softspl");
  const json& b = j["by_scene"]["B"];
  EXPECT_EQ(b["n"], 3);
  expect_stat(b["success"], 1.0 / 3, 0.653333333, 3, "B success");
  expect_stat(b["spl"], 1.0 / 6, 0.326666667, 3, "B spl");
  expect_stat(b["softspl"], 0.2, 0.392, 3, "B softspl");
}

TEST_F(ResultsTest, TheFileIsDeterministicSortedAndWrittenAtomically) {
  const fs::path path = dir_ / "results.json";
  write_results(path, identity(), records());
  const std::string first = read_file(path);
  write_results(path, identity(), records());
  EXPECT_EQ(read_file(path), first);
  EXPECT_EQ(json::parse(first).dump(1) + "\n", first) << "keys sorted, indented by one space";
  for (const auto& e : fs::directory_iterator(dir_)) EXPECT_EQ(e.path().filename(), "results.json");

  // an empty run: zero means, no interval
  write_results(path, identity(), {});
  const json empty = json::parse(read_file(path));
  expect_stat(empty["success"], 0, NAN, 0, "empty");
  EXPECT_TRUE(empty["by_category"].is_object());

  // a place it cannot write
  write_file(dir_ / "a-file", "x");
  EXPECT_THROW(write_results(dir_ / "a-file" / "results.json", identity(), records()), Error);
}

TEST(StatText, AnUndefinedIntervalIsNotAZeroOne) {
  EXPECT_EQ(stat_text(stat_of({0.5, 1.0, 0.0})), "0.500 +- 0.566");
  EXPECT_EQ(stat_text(stat_of({1.0})), "1.000 +- n/a");
  EXPECT_EQ(stat_text(stat_of({})), "0.000 +- n/a");
}

TEST_F(ResultsTest, TheTableShowsEveryCategoryAndNamesAnUndefinedInterval) {
  write_results(dir_ / "results.json", identity(), records());
  const std::string table = results_table(dir_);
  EXPECT_NE(table.find("bed                   1  0.000 +- n/a"), std::string::npos) << table;
  EXPECT_NE(table.find("all                   5  0.400 +- 0.480"), std::string::npos) << table;
  EXPECT_NE(table.find("1 failed episodes"), std::string::npos) << table;
  write_file(dir_ / "bad.json", "{}");
  EXPECT_THROW(results_table(dir_ / "bad.json"), Error);
}

TEST(ProgressLine, HasTheRunningMeansTheRateAndTheEta) {
  EXPECT_EQ(progress_line(412, 1000, 0.312, 0.201, 412 / 3.1),
            "412/1000 episodes, success 0.312 spl 0.201, 3.1 episodes/s, ETA 3m10s");
  EXPECT_EQ(progress_line(0, 1000, 0, 0, 12), "0/1000 episodes") << "no means and no ETA before the first";
  EXPECT_EQ(progress_line(1000, 1000, 0.5, 0.25, 100), "1000/1000 episodes, success 0.500 spl 0.250, 10.0 episodes/s, ETA 0s");
  EXPECT_EQ(progress_line(10, 1000, 1, 1, 600), "10/1000 episodes, success 1.000 spl 1.000, 1.0 episodes/min, ETA 16h30m");
  EXPECT_EQ(progress_line(1, 10000, 0, 0, 100), "1/10000 episodes, success 0.000 spl 0.000, 0.6 episodes/min, ETA 11d13h");
  EXPECT_EQ(progress_line(3, 10, 0, 0, 0), "3/10 episodes, success 0.000 spl 0.000") << "no rate without time";
}

task::EpisodeSpec spec() {
  task::EpisodeSpec e;
  e.episode_id = "77";
  e.scene_id = "hm3d/abc/abc.basis.glb";
  e.start.position = Eigen::Vector3f(1.5f, 0.1f, -2.25f);
  e.start.rotation = Eigen::Quaternionf(Eigen::AngleAxisf(0.7f, Eigen::Vector3f::UnitY()));
  e.goal_category = 4;
  e.goal_object_ids = {12, 4000000000u};
  e.view_points = {Eigen::Vector3f(0.1f, 0, 0.2f), Eigen::Vector3f(-3.3f, 0, 1e-7f)};
  return e;
}

std::vector<task::TraceStep> steps() {
  std::vector<task::TraceStep> t(3);
  for (int k = 0; k < 3; ++k) {
    t[k].step = k + 1;
    t[k].position = Eigen::Vector3f(1.5f + 0.25f * static_cast<float>(k), 0.1f, -2.25f);
    t[k].yaw = 0.7f - 0.1f * static_cast<float>(k);
    t[k].pitch = -0.5235988f * static_cast<float>(k);
    t[k].sge = 0.01f * static_cast<float>(k);
    t[k].voxel_visits = k + 1;
    t[k].voxels = 1;
    t[k].cells = k + 2;
  }
  t[0].action = onav::Action::kMoveForward;
  t[0].collided = true;
  t[0].distance_to_goal = kInf;
  t[1].action = onav::Action::kLookDown;
  t[1].distance_to_goal = 3.125f;
  t[2].action = onav::Action::kStop;
  t[2].distance_to_goal = 0.09f;
  return t;
}

TEST_F(ResultsTest, TracesRoundTrip) {
  const fs::path path = dir_ / "traces" / "key.jsonl";
  write_trace(path, spec(), steps());
  const std::string text = read_file(path);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 4) << "a header and one line per step";
  const TraceFile t = read_trace(path);
  const task::EpisodeSpec e = spec();
  EXPECT_EQ(t.episode.episode_id, e.episode_id);
  EXPECT_EQ(t.episode.scene_id, e.scene_id);
  EXPECT_EQ(t.episode.start.position, e.start.position);
  EXPECT_EQ(t.episode.start.rotation.coeffs(), e.start.rotation.coeffs());
  EXPECT_EQ(t.episode.goal_category, e.goal_category);
  EXPECT_EQ(t.episode.goal_object_ids, e.goal_object_ids);
  ASSERT_EQ(t.episode.view_points.size(), e.view_points.size());
  for (size_t k = 0; k < e.view_points.size(); ++k) EXPECT_EQ(t.episode.view_points[k], e.view_points[k]);
  const std::vector<task::TraceStep> want = steps();
  ASSERT_EQ(t.steps.size(), want.size());
  for (size_t k = 0; k < want.size(); ++k) {
    EXPECT_EQ(t.steps[k].step, want[k].step);
    EXPECT_EQ(t.steps[k].action, want[k].action);
    EXPECT_EQ(t.steps[k].position, want[k].position);
    EXPECT_EQ(t.steps[k].yaw, want[k].yaw);
    EXPECT_EQ(t.steps[k].pitch, want[k].pitch);
    EXPECT_EQ(t.steps[k].collided, want[k].collided);
    EXPECT_EQ(t.steps[k].distance_to_goal, want[k].distance_to_goal);
    EXPECT_EQ(t.steps[k].sge, want[k].sge);
    EXPECT_EQ(t.steps[k].voxel_visits, want[k].voxel_visits);
    EXPECT_EQ(t.steps[k].voxels, want[k].voxels);
    EXPECT_EQ(t.steps[k].cells, want[k].cells);
  }

  // an empty episode: the header only
  write_trace(dir_ / "empty.jsonl", spec(), {});
  EXPECT_TRUE(read_trace(dir_ / "empty.jsonl").steps.empty());
}

// The message read_trace gives for the trace with line `line` (1-based) replaced, or "".
std::string error_with_line(const fs::path& path, int line, const std::string& replacement) {
  write_trace(path, spec(), steps());
  std::istringstream in(read_file(path));
  std::string text, l;
  for (int k = 1; std::getline(in, l); ++k) {
    if (k == line && replacement == "<drop>") continue;
    text += (k == line ? replacement : l) + "\n";
  }
  write_file(path, text);
  try {
    read_trace(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST_F(ResultsTest, AMalformedTraceIsRefusedWithFileAndLine) {
  const fs::path path = dir_ / "t.jsonl";
  const std::string p = path.string();
  auto expect = [&](const std::string& got, const std::string& want) {
    EXPECT_NE(got.find(want), std::string::npos) << "got: " << got << "\nwant: " << want;
  };
  expect(error_with_line(path, 3, "{\"step\": 2, \"action\""), p + ":3: invalid JSON");
  const json step2 = json::parse(std::string(R"({"action":"LOOK_DOWN","cells":3,"collided":false,)") +
                                 R"("distance_to_goal":3.125,"pitch":-0.5235988,"position":[1.75,0.1,-2.25],)" +
                                 R"("sge":0.01,"step":2,"voxel_visits":2,"voxels":1,"yaw":0.6})");
  json bad = step2;
  bad["action"] = "JUMP";
  expect(error_with_line(path, 3, bad.dump()), p + ":3: action \"JUMP\" is not one of STOP, MOVE_FORWARD");
  bad = step2;
  bad["step"] = 5;
  expect(error_with_line(path, 3, bad.dump()), p + ":3: step 5 where step 2 was due");
  bad = step2;
  bad.erase("sge");
  expect(error_with_line(path, 3, bad.dump()), p + ":3: sge is missing");
  bad = step2;
  bad["position"] = {1, 2};
  expect(error_with_line(path, 3, bad.dump()), p + ":3: position must be 3 numbers");
  expect(error_with_line(path, 1, step2.dump()), p + ":1: format is missing");
  expect(error_with_line(path, 4, "<drop>"), p + ": the header says 3 steps, the file has 2");
  write_file(path, "");
  EXPECT_THROW(read_trace(path), Error);
  try {
    read_trace(dir_ / "missing.jsonl");
    FAIL();
  } catch (const Error& e) {
    expect(e.what(), "missing.jsonl: cannot open");
  }
}

}  // namespace
}  // namespace onav::service
