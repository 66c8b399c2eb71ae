#include "server/task/dataset.h"

#include <cmath>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <unistd.h>
#include <zlib.h>

#include "common/check.h"

namespace onav::task {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kValMini =
    fs::path(ONAV_TEST_DATA_DIR) / "habitat-val-mini" / "objectnav_mp3d_val_mini.json.gz";

// A fresh folder per test, removed after it.
class DatasetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("onav_dataset_test_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << bytes;
}

// gzip written by zlib's own gzip writer, not by the code under test
void write_gzip(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  gzFile f = gzopen(p.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(gzwrite(f, text.data(), static_cast<unsigned>(text.size())),
            static_cast<int>(text.size()));
  ASSERT_EQ(gzclose(f), Z_OK);
}

json read_json_gz(const fs::path& p) {
  gzFile f = gzopen(p.c_str(), "rb");
  EXPECT_NE(f, nullptr) << p;
  if (!f) return nullptr;
  std::string text;
  char buf[1 << 16];
  int n = 0;
  while ((n = gzread(f, buf, sizeof buf)) > 0) text.append(buf, static_cast<size_t>(n));
  gzclose(f);
  return json::parse(text);
}

// Equal as JSON, numbers compared at float precision (relative 1e-6); the first difference.
std::string json_diff(const json& a, const json& b, const std::string& at) {
  if (a.is_number() && b.is_number()) {
    const double x = static_cast<float>(a.get<double>());
    const double y = static_cast<float>(b.get<double>());
    if (std::abs(x - y) <= 1e-6 * std::max(std::abs(x), std::abs(y))) return "";
    return at + ": " + a.dump() + " vs " + b.dump();
  }
  if (a.type() != b.type()) return at + ": " + a.type_name() + " vs " + b.type_name();
  if (a.is_array()) {
    if (a.size() != b.size()) {
      return at + ": array sizes " + std::to_string(a.size()) + " vs " + std::to_string(b.size());
    }
    for (size_t i = 0; i < a.size(); ++i) {
      std::string d = json_diff(a[i], b[i], at + "[" + std::to_string(i) + "]");
      if (!d.empty()) return d;
    }
    return "";
  }
  if (a.is_object()) {
    if (a.size() != b.size()) {
      return at + ": object sizes " + std::to_string(a.size()) + " vs " + std::to_string(b.size());
    }
    for (auto it = a.begin(); it != a.end(); ++it) {
      if (!b.contains(it.key())) return at + ": key " + it.key() + " missing";
      std::string d = json_diff(it.value(), b[it.key()], at + "." + it.key());
      if (!d.empty()) return d;
    }
    return "";
  }
  return a == b ? "" : at + ": " + a.dump() + " vs " + b.dump();
}

// The message of the onav::Error `f` throws ("" when it throws none).
template <typename F>
std::string error_of(F f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// A small valid dataset in the file's JSON, to break in one place.
json small_dataset_json() {
  json ep = {{"episode_id", "7"},
             {"scene_id", "mp3d/s1/s1.glb"},
             {"start_position", {1.5, 0.1, -2.25}},
             {"start_rotation", {0, 0.7071068, 0, 0.7071068}},
             {"object_category", "chair"},
             {"goals", json::array()},
             {"info", {{"geodesic_distance", 3.5}, {"euclidean_distance", 2.5},
                       {"closest_goal_object_id", 4}}}};
  json goal = {{"object_id", 4},
               {"object_name", "0_1_4"},
               {"object_category", "chair"},
               {"position", {2.0, 0.5, -1.0}},
               {"radius", nullptr},
               {"view_points",
                {{{"agent_state", {{"position", {1.8, 0.1, -1.0}}, {"rotation", {0, 0, 0, 1}}}},
                  {"iou", 0.25}}}}};
  json d = {{"category_to_task_category_id", {{"chair", 0}, {"bed", 6}}},
            {"category_to_mp3d_category_id", {{"chair", 3}, {"bed", 11}}},
            {"episodes", json::array()},
            {"goals_by_category", {{"s1.glb_chair", {goal}}}}};
  for (int i = 0; i < 5; ++i) {
    ep["episode_id"] = std::to_string(10 + i);
    d["episodes"].push_back(ep);
  }
  return d;
}

TEST_F(DatasetTest, RealChallengeFileLoadsExactly) {
  const Dataset d = read_dataset(kValMini);

  // the counts of the README
  const DatasetCounts c = count(d);
  EXPECT_EQ(c.episodes, 30u);
  EXPECT_EQ(c.goal_instances, 27u);
  EXPECT_EQ(c.view_points, 5932u);
  EXPECT_EQ(d.goals_by_category.size(), 8u);
  EXPECT_EQ(d.category_to_task_category_id.size(), 21u);
  EXPECT_EQ(d.category_to_scene_category_id.size(), 21u);
  EXPECT_EQ(d.scene_category_key, "category_to_mp3d_category_id");
  EXPECT_EQ(d.category_to_scene_category_id.at("towel"), 20);
  EXPECT_EQ(c.episodes_per_scene.size(), 1u);
  EXPECT_EQ(c.episodes_per_scene.at("mp3d/x8F5xyUWy9e/x8F5xyUWy9e.glb"), 30u);

  // episode 2706, field by field
  const Episode& e = d.episodes[0];
  ASSERT_EQ(e.episode_id, "2706");
  EXPECT_EQ(e.scene_id, "mp3d/x8F5xyUWy9e/x8F5xyUWy9e.glb");
  EXPECT_FLOAT_EQ(e.start_position.x(), -6.59814f);
  EXPECT_FLOAT_EQ(e.start_position.y(), 1.04611f);
  EXPECT_FLOAT_EQ(e.start_position.z(), -2.87544f);
  EXPECT_FLOAT_EQ(e.start_rotation.x(), 0.0f);
  EXPECT_FLOAT_EQ(e.start_rotation.y(), 0.9828f);
  EXPECT_FLOAT_EQ(e.start_rotation.z(), 0.0f);
  EXPECT_FLOAT_EQ(e.start_rotation.w(), 0.18469f);
  EXPECT_EQ(e.object_category, "towel");
  EXPECT_FLOAT_EQ(e.geodesic_distance, 7.12287f);
  EXPECT_FLOAT_EQ(e.euclidean_distance, 6.65629f);
  EXPECT_EQ(e.closest_goal_object_id, 237);

  // what onav does not interpret is kept as JSON objects
  const json extra = json::parse(e.extra_json);
  EXPECT_TRUE(extra.contains("shortest_paths"));
  EXPECT_TRUE(extra.contains("start_room"));
  EXPECT_TRUE(extra.contains("goals"));
  EXPECT_FALSE(extra.contains("episode_id"));
  const json info = json::parse(e.info_extra_json);
  EXPECT_TRUE(info.contains("navigation_bounds"));
  EXPECT_FALSE(info.contains("geodesic_distance"));
  EXPECT_EQ(json::parse(d.extra_json), json::object());

  // the goals of its category in its scene, and goal 230
  EXPECT_EQ(goals_key(e.scene_id, e.object_category), "x8F5xyUWy9e.glb_towel");
  const std::vector<GoalObject>& goals = goals_of(d, e);
  ASSERT_FALSE(goals.empty());
  const GoalObject* g230 = nullptr;
  for (const auto& [key, gs] : d.goals_by_category) {
    for (const GoalObject& g : gs) {
      if (g.object_id == 230) g230 = &g;
    }
  }
  ASSERT_NE(g230, nullptr);
  EXPECT_EQ(g230->object_name, "0_9_230");
  EXPECT_EQ(g230->object_category, "towel");
  EXPECT_FLOAT_EQ(g230->position.x(), -0.91688f);
  ASSERT_FALSE(g230->view_points.empty());
  EXPECT_FLOAT_EQ(g230->view_points[0].position.x(), 0.19105f);
  EXPECT_FLOAT_EQ(g230->view_points[0].rotation.y(), 0.60794f);
  EXPECT_FLOAT_EQ(g230->view_points[0].rotation.w(), 0.79398f);
  EXPECT_FLOAT_EQ(g230->view_points[0].iou, 0.08376f);
  EXPECT_TRUE(json::parse(g230->extra_json).contains("radius"));

  // the real file is clean
  EXPECT_EQ(validate(d), std::vector<std::string>{});
}

TEST_F(DatasetTest, RoundTripKeepsEveryFieldIncludingShortestPaths) {
  const Dataset d = read_dataset(kValMini);
  const fs::path out = dir_ / "val_mini.json.gz";
  write_dataset(d, out);

  // the decoded file written back equals the original, field for field
  const json original = read_json_gz(kValMini);
  const json written = read_json_gz(out);
  EXPECT_EQ(json_diff(original, written, "$"), "");
  EXPECT_EQ(written["episodes"][0]["shortest_paths"], original["episodes"][0]["shortest_paths"]);

  // floats print as their shortest decimal
  EXPECT_EQ(written["episodes"][0]["start_position"].dump(), "[-6.59814,1.04611,-2.87544]");
  EXPECT_EQ(written["episodes"][0]["info"]["geodesic_distance"].dump(), "7.12287");

  // and it reads back to the same dataset
  EXPECT_EQ(dataset_hash(read_dataset(out)), dataset_hash(d));
  EXPECT_FALSE(fs::exists(dir_ / "val_mini.json.gz.tmp"));
}

TEST_F(DatasetTest, PerSceneLayoutRoundTripsWithTheSameHash) {
  const Dataset d = read_dataset(kValMini);
  const fs::path top = dir_ / "split" / "val_mini.json.gz";
  write_dataset(d, top, Layout::kPerScene);

  // the top-level file: empty episodes and goals, the maps
  const json t = read_json_gz(top);
  EXPECT_EQ(t["episodes"], json::array());
  EXPECT_EQ(t["goals_by_category"], json::object());
  EXPECT_EQ(t["category_to_task_category_id"].size(), 21u);
  EXPECT_EQ(t["category_to_mp3d_category_id"].size(), 21u);

  // one content file for the one scene, with its episodes and goals
  const fs::path content = dir_ / "split" / "content" / "x8F5xyUWy9e.json.gz";
  ASSERT_TRUE(fs::exists(content));
  const json c = read_json_gz(content);
  EXPECT_EQ(c["episodes"].size(), 30u);
  EXPECT_EQ(c["goals_by_category"].size(), 8u);
  EXPECT_FALSE(c.contains("category_to_task_category_id"));

  // reading it back gives the same data
  const Dataset back = read_dataset(top);
  EXPECT_EQ(dataset_hash(back), dataset_hash(d));
  EXPECT_EQ(count(back).view_points, 5932u);
  ASSERT_EQ(back.episodes.size(), 30u);
  EXPECT_EQ(back.episodes[0].episode_id, "2706");

  // and back to one file, equal to the original as JSON
  const fs::path single = dir_ / "single.json.gz";
  write_dataset(back, single);
  EXPECT_EQ(json_diff(read_json_gz(kValMini), read_json_gz(single), "$"), "");
}

TEST_F(DatasetTest, PerSceneSplitsScenesAndDropsStaleContent) {
  // two scenes, one episode each, interleaved goals
  Dataset d = read_dataset(kValMini);
  d.episodes.resize(3);
  d.episodes[1].scene_id = "hm3d/abc/abc.basis.glb";
  d.episodes[1].object_category = "chair";
  d.goals_by_category["abc.basis.glb_chair"] = d.goals_by_category.at("x8F5xyUWy9e.glb_chair");
  const fs::path top = dir_ / "top.json.gz";
  write_bytes(dir_ / "content" / "stale.json.gz", "old");
  write_dataset(d, top, Layout::kPerScene);

  EXPECT_FALSE(fs::exists(dir_ / "content" / "stale.json.gz"));
  const json a = read_json_gz(dir_ / "content" / "abc.basis.json.gz");
  const json x = read_json_gz(dir_ / "content" / "x8F5xyUWy9e.json.gz");
  EXPECT_EQ(a["episodes"].size(), 1u);
  EXPECT_EQ(a["goals_by_category"].size(), 1u);
  EXPECT_EQ(x["episodes"].size(), 2u);
  EXPECT_EQ(x["goals_by_category"].size(), 8u);

  // read back: scenes in content-file order, the same hash (episodes hash scene by scene)
  const Dataset back = read_dataset(top);
  ASSERT_EQ(back.episodes.size(), 3u);
  EXPECT_EQ(back.episodes[0].scene_id, "hm3d/abc/abc.basis.glb");
  EXPECT_EQ(back.goals_by_category.size(), 9u);
  EXPECT_EQ(dataset_hash(back), dataset_hash(d));
}

TEST_F(DatasetTest, WritingTwiceGivesByteIdenticalFiles) {
  const Dataset d = read_dataset(kValMini);
  write_dataset(d, dir_ / "a.json.gz");
  write_dataset(d, dir_ / "b.json.gz");
  const std::string a = read_bytes(dir_ / "a.json.gz");
  EXPECT_EQ(a, read_bytes(dir_ / "b.json.gz"));

  // a gzip header with no time stamp, and the same bytes again over the old file
  ASSERT_GT(a.size(), 10u);
  EXPECT_EQ(static_cast<unsigned char>(a[0]), 0x1f);
  EXPECT_EQ(static_cast<unsigned char>(a[1]), 0x8b);
  EXPECT_EQ(a.substr(4, 4), std::string(4, '\0'));
  write_dataset(read_dataset(dir_ / "a.json.gz"), dir_ / "a.json.gz");
  EXPECT_EQ(read_bytes(dir_ / "a.json.gz"), a);

  // the per-scene layout too
  write_dataset(d, dir_ / "p" / "top.json.gz", Layout::kPerScene);
  write_dataset(d, dir_ / "q" / "top.json.gz", Layout::kPerScene);
  EXPECT_EQ(read_bytes(dir_ / "p" / "top.json.gz"), read_bytes(dir_ / "q" / "top.json.gz"));
  EXPECT_EQ(read_bytes(dir_ / "p" / "content" / "x8F5xyUWy9e.json.gz"),
            read_bytes(dir_ / "q" / "content" / "x8F5xyUWy9e.json.gz"));
}

TEST_F(DatasetTest, ContentFilesMergeWithTheTopLevelMapsWinning) {
  // a top-level file with the maps, two content files with their own goals (and a stray map)
  json top = small_dataset_json();
  top["episodes"] = json::array();
  top["goals_by_category"] = json::object();
  top["category_to_scene_annotation_category_id"] = top["category_to_mp3d_category_id"];
  top.erase("category_to_mp3d_category_id");
  top["note"] = "top";
  write_gzip(dir_ / "val.json.gz", top.dump());
  json b = small_dataset_json();
  b.erase("category_to_mp3d_category_id");
  b["category_to_task_category_id"] = {{"chair", 99}, {"sofa", 5}};
  b["note"] = "content";
  json a = b;
  for (json& e : a["episodes"]) e["scene_id"] = "mp3d/s0/s0.glb";
  a["goals_by_category"] = {{"s0.glb_chair", b["goals_by_category"]["s1.glb_chair"]}};
  write_gzip(dir_ / "content" / "s1.json.gz", b.dump());
  write_gzip(dir_ / "content" / "s0.json.gz", a.dump());

  const Dataset d = read_dataset(dir_ / "val.json.gz");
  ASSERT_EQ(d.episodes.size(), 10u);
  EXPECT_EQ(d.episodes[0].scene_id, "mp3d/s0/s0.glb");  // content files sorted by name
  EXPECT_EQ(d.episodes[9].scene_id, "mp3d/s1/s1.glb");
  EXPECT_EQ(d.goals_by_category.size(), 2u);
  EXPECT_EQ(d.category_to_task_category_id.at("chair"), 0);  // the top-level file wins
  EXPECT_EQ(d.category_to_task_category_id.at("sofa"), 5);   // and a new key is merged
  EXPECT_EQ(d.scene_category_key, "category_to_scene_annotation_category_id");
  EXPECT_EQ(json::parse(d.extra_json)["note"], "top");
  EXPECT_EQ(validate(d), std::vector<std::string>{});

  // the scene map keeps its key on write
  write_dataset(d, dir_ / "out.json.gz");
  const json out = read_json_gz(dir_ / "out.json.gz");
  EXPECT_TRUE(out.contains("category_to_scene_annotation_category_id"));
  EXPECT_FALSE(out.contains("category_to_mp3d_category_id"));
  EXPECT_EQ(out["note"], "top");

  // a goals key given by two content files is refused
  write_gzip(dir_ / "content" / "s2.json.gz", b.dump());
  const std::string msg = error_of([&] { read_dataset(dir_ / "val.json.gz"); });
  EXPECT_NE(msg.find("s2.json.gz"), std::string::npos) << msg;
  EXPECT_NE(msg.find("s1.glb_chair"), std::string::npos) << msg;
}

TEST_F(DatasetTest, MalformedFilesAreRefusedNamingTheFile) {
  const std::string real = read_bytes(kValMini);
  // `expect` is in the message, which starts with the file's path
  auto check = [&](const fs::path& p, const std::string& expect, fs::path named = {}) {
    if (named.empty()) named = p;
    const std::string msg = error_of([&] { read_dataset(p); });
    ASSERT_FALSE(msg.empty()) << p << " was not refused";
    EXPECT_EQ(msg.rfind(named.string() + ": ", 0), 0u) << msg;
    EXPECT_NE(msg.find(expect), std::string::npos) << msg;
  };

  // the file itself
  check(dir_ / "missing.json.gz", "cannot open");
  write_bytes(dir_ / "truncated.json.gz", real.substr(0, real.size() / 2));
  check(dir_ / "truncated.json.gz", "truncated");
  write_bytes(dir_ / "no_trailer.json.gz", real.substr(0, real.size() - 4));
  check(dir_ / "no_trailer.json.gz", "truncated");
  write_bytes(dir_ / "plain.json.gz", small_dataset_json().dump());
  check(dir_ / "plain.json.gz", "not a gzip file");
  write_bytes(dir_ / "empty.json.gz", "");
  check(dir_ / "empty.json.gz", "not a gzip file");
  std::string flipped = real;
  flipped[flipped.size() / 2] = static_cast<char>(flipped[flipped.size() / 2] ^ 0x55);
  write_bytes(dir_ / "flipped.json.gz", flipped);
  check(dir_ / "flipped.json.gz", "corrupt gzip");
  write_gzip(dir_ / "bad_json.json.gz", "{\"episodes\": [ {\"episode_id\": ");
  check(dir_ / "bad_json.json.gz", "invalid JSON");
  write_gzip(dir_ / "array.json.gz", "[1, 2]");
  check(dir_ / "array.json.gz", "expected an object");
  check(dir_, "is a directory");
  write_gzip(dir_ / "deep.json.gz", "{\"episodes\": [], \"x\": " + std::string(100000, '[') +
                                        std::string(100000, ']') + "}");
  check(dir_ / "deep.json.gz", "nested deeper than");

  // one field of one episode or goal
  auto broken = [&](const std::string& name, auto edit, const std::string& expect) {
    json d = small_dataset_json();
    edit(d);
    write_gzip(dir_ / name, d.dump());
    check(dir_ / name, expect);
  };
  broken("no_start.json.gz", [](json& d) { d["episodes"][2].erase("start_position"); },
         "episode 2 (episode_id \"12\"): start_position is missing");
  broken("short_start.json.gz", [](json& d) { d["episodes"][3]["start_position"] = {1, 2}; },
         "episode 3 (episode_id \"13\"): start_position must be 3 numbers");
  broken("rot3.json.gz", [](json& d) { d["episodes"][1]["start_rotation"] = {0, 0, 1}; },
         "episode 1 (episode_id \"11\"): start_rotation must be 4 numbers");
  broken("rot_str.json.gz", [](json& d) { d["episodes"][0]["start_rotation"] = "up"; },
         "start_rotation must be 4 numbers");
  broken("id_int.json.gz", [](json& d) { d["episodes"][4]["episode_id"] = 14; },
         "episode 4: episode_id must be a string");
  broken("no_info.json.gz", [](json& d) { d["episodes"][0]["info"].erase("geodesic_distance"); },
         "info: geodesic_distance is missing");
  broken("no_episodes.json.gz", [](json& d) { d.erase("episodes"); }, "episodes is missing");
  broken("huge.json.gz", [](json& d) { d["episodes"][0]["start_position"][0] = 1e300; },
         "float's range");
  broken("vp_rot.json.gz",
         [](json& d) {
           d["goals_by_category"]["s1.glb_chair"][0]["view_points"][0]["agent_state"]["rotation"] =
               {0, 1, 0};
         },
         "goals_by_category[\"s1.glb_chair\"] goal 0 (object_id 4): view point 0: agent_state: "
         "rotation must be 4 numbers");
  broken("goal_id.json.gz",
         [](json& d) { d["goals_by_category"]["s1.glb_chair"][0]["object_id"] = -3; },
         "object_id is out of range");
  broken("vp_extra.json.gz",
         [](json& d) { d["goals_by_category"]["s1.glb_chair"][0]["view_points"][0]["x"] = 1; },
         "\"x\" is a field onav does not know");
  broken("map.json.gz", [](json& d) { d["category_to_task_category_id"]["bed"] = "six"; },
         "category_to_task_category_id[\"bed\"] must be an integer");

  // a corrupt content file of the per-scene layout: the message names it
  json top = small_dataset_json();
  top["episodes"] = json::array();
  top["goals_by_category"] = json::object();
  write_gzip(dir_ / "split" / "val.json.gz", top.dump());
  write_gzip(dir_ / "split" / "content" / "s1.json.gz", small_dataset_json().dump());
  const fs::path s2 = dir_ / "split" / "content" / "s2.json.gz";
  write_bytes(s2, real.substr(0, 100));
  check(dir_ / "split" / "val.json.gz", "truncated", s2);
  write_gzip(s2, "{\"episodes\": 3}");
  check(dir_ / "split" / "val.json.gz", "episodes must be an array", s2);
  write_gzip(s2, "{\"episodes\": [{\"episode_id\": \"9\"}]}");
  check(dir_ / "split" / "val.json.gz", "episode 0 (episode_id \"9\"): scene_id is missing", s2);
}

TEST_F(DatasetTest, EveryCorruptionIsAnErrorNotACrash) {
  // every prefix of the JSON text, and every byte of the gzip file flipped
  const std::string text = small_dataset_json().dump();
  const fs::path p = dir_ / "cut.json.gz";
  for (size_t n = 0; n < text.size(); n += 7) {
    write_gzip(p, text.substr(0, n));
    EXPECT_NE(error_of([&] { read_dataset(p); }), "") << n;
  }
  write_gzip(dir_ / "whole.json.gz", text);
  const std::string gz = read_bytes(dir_ / "whole.json.gz");
  for (size_t i = 0; i < gz.size(); ++i) {
    std::string bad = gz;
    bad[i] = static_cast<char>(bad[i] ^ 0xff);
    write_bytes(p, bad);
    try {
      read_dataset(p);  // a flip in a header byte zlib ignores may still read
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()).rfind(p.string(), 0), 0u) << e.what();
    }
  }
}

TEST_F(DatasetTest, ValidateNamesUnusableEpisodesAndTheRestStillLoads) {
  Dataset d = read_dataset(kValMini);
  // one episode with no goals in its scene, one goal with no view points
  d.episodes[3].object_category = "sofa";  // no sofa in this scene, but a task category
  const std::string bad_id = d.episodes[3].episode_id;
  d.goals_by_category.at("x8F5xyUWy9e.glb_bed").front().view_points.clear();
  write_dataset(d, dir_ / "bad.json.gz");

  // the split still loads whole; validate names what is wrong
  const Dataset back = read_dataset(dir_ / "bad.json.gz");
  EXPECT_EQ(back.episodes.size(), 30u);
  const std::vector<std::string> problems = validate(back);
  size_t beds = 0;
  for (const Episode& e : back.episodes) beds += e.object_category == "bed";
  ASSERT_GT(beds, 0u);
  ASSERT_EQ(problems.size(), 1 + beds);
  size_t no_goals = 0, no_view_points = 0;
  for (const std::string& p : problems) {
    if (p.find("no goals for category \"sofa\"") != std::string::npos) {
      ++no_goals;
      EXPECT_NE(p.find("episode 3 (episode_id \"" + bad_id + "\")"), std::string::npos) << p;
    }
    if (p.find("has no view points") != std::string::npos) {
      ++no_view_points;
      EXPECT_NE(p.find("x8F5xyUWy9e.glb_bed"), std::string::npos) << p;
    }
  }
  EXPECT_EQ(no_goals, 1u);
  EXPECT_EQ(no_view_points, beds);

  // the other checks: a category with no task id, a non-unit rotation, a duplicate id
  Dataset e = read_dataset(kValMini);
  e.episodes.resize(3);
  e.goals_by_category["x8F5xyUWy9e.glb_lamp"] = e.goals_by_category.at("x8F5xyUWy9e.glb_towel");
  e.episodes[0].object_category = "lamp";  // goals, but no task category
  e.episodes[1].start_rotation = Eigen::Quaternionf(2, 0, 0, 0);
  e.episodes[2].episode_id = e.episodes[1].episode_id;
  const std::vector<std::string> more = validate(e);
  ASSERT_EQ(more.size(), 3u);
  EXPECT_NE(more[0].find("episode 0"), std::string::npos);
  EXPECT_NE(more[0].find("missing from category_to_task_category_id"), std::string::npos);
  EXPECT_NE(more[1].find("episode 1"), std::string::npos);
  EXPECT_NE(more[1].find("not a unit quaternion"), std::string::npos);
  EXPECT_NE(more[2].find("episode 2"), std::string::npos);
  EXPECT_NE(more[2].find("duplicate episode_id"), std::string::npos);

  // the same id in another scene is another episode
  e.episodes[2].scene_id = "mp3d/other/other.glb";
  for (const std::string& p : validate(e)) EXPECT_EQ(p.find("duplicate"), std::string::npos) << p;
}

TEST_F(DatasetTest, KeysHashesAndDefaults) {
  EXPECT_EQ(goals_key("mp3d/x/x.glb", "towel"), "x.glb_towel");
  EXPECT_EQ(goals_key("x.glb", "chest_of_drawers"), "x.glb_chest_of_drawers");

  // an episode with no goals gets the shared empty list
  const Dataset d = read_dataset(kValMini);
  Episode lost = d.episodes[0];
  lost.scene_id = "mp3d/none/none.glb";
  EXPECT_TRUE(goals_of(d, lost).empty());
  EXPECT_EQ(&goals_of(d, lost), &goals_of(Dataset{}, lost));

  // the hash: hex SHA-256, stable, and changed by any field
  const std::string h = dataset_hash(d);
  EXPECT_EQ(h.size(), 64u);
  EXPECT_EQ(h.find_first_not_of("0123456789abcdef"), std::string::npos);
  EXPECT_EQ(dataset_hash(read_dataset(kValMini)), h);
  Dataset changed = d;
  changed.episodes[5].start_position.x() += 0.01f;
  EXPECT_NE(dataset_hash(changed), h);
  changed = d;
  changed.goals_by_category.begin()->second[0].view_points.pop_back();
  EXPECT_NE(dataset_hash(changed), h);

  // a dataset built in code (empty extras) writes and reads back; folders are created
  Dataset made;
  Episode ep;
  ep.episode_id = "0";
  ep.scene_id = "gen/house_0.glb";
  ep.object_category = "bed";
  ep.geodesic_distance = 0.1f;
  made.episodes.push_back(ep);
  made.category_to_task_category_id["bed"] = 6;
  GoalObject g;
  g.object_id = 1;
  g.object_category = "bed";
  g.view_points.push_back(ViewPoint{});
  made.goals_by_category[goals_key(ep.scene_id, "bed")].push_back(g);
  const fs::path out = dir_ / "a" / "b" / "made.json.gz";
  write_dataset(made, out);
  const Dataset back = read_dataset(out);
  EXPECT_EQ(dataset_hash(back), dataset_hash(made));
  EXPECT_FLOAT_EQ(back.episodes[0].geodesic_distance, 0.1f);
  EXPECT_EQ(read_json_gz(out)["episodes"][0]["info"]["geodesic_distance"].dump(), "0.1");
  EXPECT_EQ(validate(back), std::vector<std::string>{});

  // what cannot be written is refused
  made.episodes[0].start_position.x() = std::nanf("");
  const std::string msg = error_of([&] { write_dataset(made, dir_ / "nan.json.gz"); });
  EXPECT_NE(msg.find("start_position is not finite"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(dir_ / "nan.json.gz"));
}

}  // namespace
}  // namespace onav::task
