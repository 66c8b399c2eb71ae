#include "server/sim/scene_io.h"

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/check.h"
#include "common/categories.h"
#include "server/sim/house_generator.h"
#include "server/sim/navmesh.h"
#include "server/sim/scene_loader.h"
#include "server/sim/shading.h"
#include "server/sim/shapes.h"
#include "tests/support/temp_dir.h"

namespace onav::sim {
namespace {

namespace fs = std::filesystem;

// a fresh directory for one test (tests/support/temp_dir.h)
struct TempDir : testing::TempDir {
  TempDir() : testing::TempDir("scene_io") {}
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void spit(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << bytes;
}

Eigen::AlignedBox3f bounds_of(const Mesh& m) {
  Eigen::AlignedBox3f b;
  for (const Eigen::Vector3f& p : m.positions) b.extend(p);
  return b;
}

void add_instance(SceneData* d, InstanceId id, int mpcat40, std::string name, int level, int room,
                  Mesh mesh) {
  Instance inst;
  inst.id = id;
  inst.mpcat40 = mpcat40;
  inst.goal_category = goal_category_of_mpcat40(mpcat40);
  inst.name = std::move(name);
  inst.raw_category = std::string(mpcat40_name(mpcat40)) + " (raw)";
  inst.level = level;
  inst.room = room;
  inst.bounds = bounds_of(mesh);
  d->instances.push_back(std::move(inst));
  d->meshes.push_back(std::move(mesh));
}

// A 6 x 5 m room built by hand: floor, four walls in one mesh (touching boxes of one colour:
// coincident vertices that a vertex-joining writer would merge), a rotated chair, an
// eight-sided plant pot, a table of five boxes, a mesh without normals or colours, one with an
// unused vertex, and one with random unit normals and every colour value.
SceneData make_room() {
  SceneData d;
  d.name = "test-room";
  d.closed_geometry = true;
  Level level;
  level.floor_y = 0.0f;
  level.ceiling_y = 2.5f;
  level.bounds = Eigen::AlignedBox3f(Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(6, 2.5f, 5));
  d.levels.push_back(level);
  d.rooms.push_back(Room{"bedroom", 0, level.bounds});
  d.rooms.push_back(
      Room{"clöset ✓", 0,
           Eigen::AlignedBox3f(Eigen::Vector3f(4, 0, 0), Eigen::Vector3f(6, 2.5f, 1.1f))});

  Mesh floor;
  add_horizontal_quad(0, 0, 6, 5, 0, true, Color3(112, 128, 144), &floor);
  add_instance(&d, 0, mpcat40::kFloor, "floor_0", 0, 0, std::move(floor));

  Mesh walls;
  const Color3 wall(174, 199, 232);
  add_box(Eigen::AlignedBox3f(Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(6, 2.5f, 0.1f)), wall,
          &walls);
  add_box(Eigen::AlignedBox3f(Eigen::Vector3f(0, 0, 4.9f), Eigen::Vector3f(6, 2.5f, 5)), wall,
          &walls);
  add_box(Eigen::AlignedBox3f(Eigen::Vector3f(0, 0, 0.1f), Eigen::Vector3f(0.1f, 2.5f, 4.9f)), wall,
          &walls);
  add_box(Eigen::AlignedBox3f(Eigen::Vector3f(5.9f, 0, 0.1f), Eigen::Vector3f(6, 2.5f, 4.9f)), wall,
          &walls);
  add_instance(&d, 1, mpcat40::kWall, "wall_1", 0, 0, std::move(walls));

  Mesh chair;
  add_box(Eigen::Vector3f(2.0f, 0.45f, 2.5f), Eigen::Vector3f(0.25f, 0.45f, 0.25f), 0.4f,
          Color3(152, 223, 138), &chair);
  add_instance(&d, 7, mpcat40::kChair, "chair_7", 0, 0, std::move(chair));

  Mesh plant;
  add_cylinder(Eigen::Vector3f(4.5f, 0, 3.7f), 0.2f, 0.8f, 8, Color3(140, 162, 82), &plant);
  add_instance(&d, 12, mpcat40::kPlant, "plant_12", 0, 0, std::move(plant));

  Mesh table;
  const Color3 wood(255, 127, 14);
  add_box(Eigen::AlignedBox3f(Eigen::Vector3f(1, 0.7f, 3.5f), Eigen::Vector3f(2, 0.75f, 4.3f)),
          wood, &table);
  for (float x : {1.0f, 1.9f}) {
    for (float z : {3.5f, 4.2f}) {
      add_box(
          Eigen::AlignedBox3f(Eigen::Vector3f(x, 0, z), Eigen::Vector3f(x + 0.1f, 0.7f, z + 0.1f)),
          wood, &table);
    }
  }
  add_instance(&d, 3, mpcat40::kTable, "table_3", 0, 0, std::move(table));

  Mesh bare;  // positions and indices only
  bare.positions = {{3, 1.2f, 0.1f}, {3.6f, 1.2f, 0.1f}, {3.6f, 1.6f, 0.1f}, {3, 1.6f, 0.1f}};
  bare.indices = {0, 1, 2, 0, 2, 3};
  add_instance(&d, 40000, mpcat40::kTvMonitor, "tv_40000", 0, -1, std::move(bare));

  Mesh unused;  // vertex 3 is referenced by no triangle
  unused.positions = {{5, 0.3f, 4}, {5.2f, 0.3f, 4}, {5, 0.3f, 4.2f}, {9, 9, 9}};
  unused.normals = {{0, 1, 0}, {0, 1, 0}, {0, 1, 0}, {1, 0, 0}};
  unused.colors = {Color3(1, 2, 3), Color3(4, 5, 6), Color3(7, 8, 9), Color3(10, 11, 12)};
  unused.indices = {0, 2, 1};
  add_instance(&d, 5, mpcat40::kObjects, "box_5", -1, -1, std::move(unused));
  d.instances.back().bounds = Eigen::AlignedBox3f();  // empty, as generators may leave it

  Mesh noisy;  // every colour value, normals of random directions (not all exactly unit)
  std::mt19937 rng(11);
  std::normal_distribution<float> gauss;
  for (int v = 0; v < 256 * 3; v += 3) {
    noisy.positions.emplace_back(0.5f + gauss(rng) * 0.01f, 1.0f + gauss(rng) * 0.01f, 2.0f);
    noisy.normals.push_back(Eigen::Vector3f(gauss(rng), gauss(rng), gauss(rng)).normalized());
    noisy.colors.emplace_back(static_cast<uint8_t>(v / 3), static_cast<uint8_t>(255 - v / 3),
                              static_cast<uint8_t>((v / 3 * 7) % 256));
  }
  for (uint32_t k = 0; k + 2 < noisy.positions.size(); k += 3) {
    noisy.indices.insert(noisy.indices.end(), {k, k + 1, k + 2});
  }
  add_instance(&d, 9, mpcat40::kMisc, "noise_9", 0, 0, std::move(noisy));
  return d;
}

void expect_box_eq(const Eigen::AlignedBox3f& a, const Eigen::AlignedBox3f& b,
                   const std::string& what) {
  EXPECT_TRUE(a.min() == b.min() && a.max() == b.max()) << what;
}

// Every field, exactly.
void expect_same_data(const SceneData& a, const SceneData& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.closed_geometry, b.closed_geometry);
  ASSERT_EQ(a.instances.size(), b.instances.size());
  ASSERT_EQ(a.meshes.size(), b.meshes.size());
  for (size_t i = 0; i < a.instances.size(); ++i) {
    const Instance &x = a.instances[i], &y = b.instances[i];
    const std::string what = "instance " + std::to_string(x.id);
    EXPECT_EQ(x.id, y.id) << what;
    EXPECT_EQ(x.mpcat40, y.mpcat40) << what;
    EXPECT_EQ(x.goal_category, y.goal_category) << what;
    EXPECT_EQ(x.name, y.name) << what;
    EXPECT_EQ(x.raw_category, y.raw_category) << what;
    EXPECT_EQ(x.level, y.level) << what;
    EXPECT_EQ(x.room, y.room) << what;
    expect_box_eq(x.bounds, y.bounds, what);
    const Mesh &m = a.meshes[i], &n = b.meshes[i];
    ASSERT_EQ(m.positions.size(), n.positions.size()) << what;
    ASSERT_EQ(m.normals.size(), n.normals.size()) << what;
    ASSERT_EQ(m.colors.size(), n.colors.size()) << what;
    ASSERT_EQ(m.indices.size(), n.indices.size()) << what;
    for (size_t v = 0; v < m.positions.size(); ++v) {
      EXPECT_EQ(std::memcmp(m.positions[v].data(), n.positions[v].data(), 12), 0)
          << what << " v" << v;
    }
    for (size_t v = 0; v < m.normals.size(); ++v) {
      EXPECT_EQ(std::memcmp(m.normals[v].data(), n.normals[v].data(), 12), 0)
          << what << " normal " << v << ": " << m.normals[v].transpose() << " vs "
          << n.normals[v].transpose();
    }
    for (size_t v = 0; v < m.colors.size(); ++v) {
      EXPECT_TRUE(m.colors[v] == n.colors[v]) << what << " colour " << v;
    }
    EXPECT_EQ(m.indices, n.indices) << what;
  }
  ASSERT_EQ(a.levels.size(), b.levels.size());
  for (size_t l = 0; l < a.levels.size(); ++l) {
    EXPECT_EQ(a.levels[l].floor_y, b.levels[l].floor_y);
    EXPECT_EQ(a.levels[l].ceiling_y, b.levels[l].ceiling_y);
    expect_box_eq(a.levels[l].bounds, b.levels[l].bounds, "level " + std::to_string(l));
  }
  ASSERT_EQ(a.rooms.size(), b.rooms.size());
  for (size_t r = 0; r < a.rooms.size(); ++r) {
    EXPECT_EQ(a.rooms[r].type, b.rooms[r].type);
    EXPECT_EQ(a.rooms[r].level, b.rooms[r].level);
    expect_box_eq(a.rooms[r].bounds, b.rooms[r].bounds, "room " + std::to_string(r));
  }
}

// The message of the onav::Error that `f` throws ("" when it throws none).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

#define EXPECT_ERROR_MENTIONS(call, a, b)                              \
  do {                                                                 \
    const std::string msg_ = error_of([&] { (void)(call); });          \
    EXPECT_NE(msg_.find(a), std::string::npos) << "message: " << msg_; \
    EXPECT_NE(msg_.find(b), std::string::npos) << "message: " << msg_; \
  } while (0)

TEST(SceneIo, SidecarPathAndDetection) {
  EXPECT_EQ(sidecar_path("a/b.glb"), fs::path("a/b.semantic.json"));
  EXPECT_EQ(sidecar_path("b.glb"), fs::path("b.semantic.json"));
  TempDir dir;
  const fs::path glb = dir.path() / "room.glb";
  EXPECT_FALSE(is_onav_scene(glb));
  write_scene(make_room(), glb);
  EXPECT_TRUE(is_onav_scene(glb));
}

TEST(SceneIo, RoundTripGivesTheDataWritten) {
  TempDir dir;
  const fs::path glb = dir.path() / "room.glb";
  const SceneData written = make_room();
  write_scene(written, glb);
  expect_same_data(written, read_scene(glb));
  // nothing else is left in the directory (the temporary files were renamed)
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir.path())) names.push_back(e.path().filename());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"room.glb", "room.semantic.json"}));
}

TEST(SceneIo, GlbHoldsOneNamedNodeAndMeshPerInstance) {
  TempDir dir;
  const fs::path glb = dir.path() / "room.glb";
  const SceneData d = make_room();
  write_scene(d, glb);
  const std::string bytes = slurp(glb);
  ASSERT_GE(bytes.size(), 20u);
  EXPECT_EQ(bytes.substr(0, 4), "glTF");
  uint32_t json_len = 0;
  std::memcpy(&json_len, bytes.data() + 12, 4);
  const auto gltf = nlohmann::json::parse(bytes.substr(20, json_len));
  ASSERT_EQ(gltf["meshes"].size(), d.instances.size());
  EXPECT_EQ(gltf["materials"].size(), 1u);
  std::set<std::string> node_names;
  for (const auto& n : gltf["nodes"]) {
    if (n.contains("mesh")) {
      node_names.insert(n["name"].get<std::string>());
      EXPECT_EQ(gltf["meshes"][n["mesh"].get<size_t>()]["name"], n["name"]);
    }
  }
  for (size_t i = 0; i < d.instances.size(); ++i) {
    const std::string name = "instance_" + std::to_string(d.instances[i].id);
    EXPECT_EQ(node_names.count(name), 1u) << name;
  }
  for (const auto& m : gltf["meshes"]) {
    ASSERT_EQ(m["primitives"].size(), 1u);
    EXPECT_EQ(m["primitives"][0]["mode"], 4);
    EXPECT_TRUE(m["primitives"][0]["attributes"].contains("POSITION"));
  }
}

// Format 1 (before generated houses baked their lighting) held albedo, which the renderer lit: a
// scene written then reads back baked, the colours a house of this onav holds; format 2 as written
TEST(SceneIo, AFormatOneSceneHeldAlbedoAndReadsBackBaked) {
  TempDir dir;
  const fs::path glb = dir.path() / "room.glb";
  const SceneData room = make_room();
  write_scene(room, glb);
  SceneData baked = room;
  bake_shading(&baked);
  const auto colours = [](const SceneData& d) {
    std::vector<Color3> all;
    for (const Mesh& m : d.meshes) all.insert(all.end(), m.colors.begin(), m.colors.end());
    return all;
  };
  ASSERT_NE(colours(baked), colours(room));
  EXPECT_EQ(colours(read_scene(glb)), colours(room));

  nlohmann::json j = nlohmann::json::parse(slurp(sidecar_path(glb)));
  j["format_version"] = 1;
  spit(sidecar_path(glb), j.dump());
  const SceneData old = read_scene(glb);
  EXPECT_EQ(colours(old), colours(baked));
  EXPECT_EQ(old.meshes.size(), room.meshes.size());
}

TEST(SceneIo, SidecarHoldsTheTable) {
  TempDir dir;
  const fs::path glb = dir.path() / "room.glb";
  write_scene(make_room(), glb);
  const auto j = nlohmann::json::parse(slurp(sidecar_path(glb)));
  EXPECT_EQ(j["format"], "onav-scene");
  EXPECT_EQ(j["format_version"], 2);
  EXPECT_EQ(j["name"], "test-room");
  EXPECT_EQ(j["closed_geometry"], true);
  ASSERT_EQ(j["instances"].size(), 8u);
  const auto& chair = j["instances"][2];
  EXPECT_EQ(chair["id"], 7);
  EXPECT_EQ(chair["mpcat40"], 3);
  EXPECT_EQ(chair["mpcat40_name"], "chair");
  EXPECT_EQ(chair["goal_category"], 0);
  EXPECT_EQ(chair["goal_category_name"], "chair");
  EXPECT_EQ(chair["mesh"], "instance_7");
  EXPECT_EQ(chair["vertices"], 24);
  EXPECT_EQ(chair["triangles"], 12);
  EXPECT_TRUE(j["instances"][6]["bounds"].is_null());  // an empty box
  EXPECT_EQ(j["instances"][6]["level"], -1);
  // floats as the shortest decimal of the float: 2.5 and 0.1f, not 0.10000000149011612
  const std::string text = slurp(sidecar_path(glb));
  EXPECT_NE(text.find(" 0.1\n"), std::string::npos);
  EXPECT_EQ(text.find("0.1000000"), std::string::npos);
  EXPECT_EQ(j["levels"][0]["ceiling_y"], 2.5);
  EXPECT_EQ(j["rooms"][1]["type"], "clöset ✓");
}

TEST(SceneIo, SameDataGivesByteIdenticalFiles) {
  TempDir dir;
  const SceneData d = make_room();
  const fs::path a = dir.path() / "a.glb";
  write_scene(d, a);
  const std::string glb1 = slurp(a), json1 = slurp(sidecar_path(a));
  // again over the same files, and under another name in another directory
  write_scene(d, a);
  fs::create_directories(dir.path() / "sub");
  const fs::path b = dir.path() / "sub" / "b.glb";
  write_scene(make_room(), b);
  EXPECT_TRUE(slurp(a) == glb1);
  EXPECT_TRUE(slurp(sidecar_path(a)) == json1);
  EXPECT_TRUE(slurp(b) == glb1);
  EXPECT_TRUE(slurp(sidecar_path(b)) == json1);
}

TEST(SceneIo, WriteRefusesBadDataAndUnwritablePaths) {
  TempDir dir;
  const fs::path missing_dir = dir.path() / "no" / "such" / "dir" / "x.glb";
  EXPECT_ERROR_MENTIONS(write_scene(make_room(), missing_dir), missing_dir.string(),
                        "cannot write");

  SceneData twice = make_room();
  twice.instances[1].id = twice.instances[0].id;
  const fs::path glb = dir.path() / "x.glb";
  EXPECT_ERROR_MENTIONS(write_scene(twice, glb), glb.string(), "twice");

  SceneData bad_index = make_room();
  bad_index.meshes[2].indices[0] = 1000;
  EXPECT_ERROR_MENTIONS(write_scene(bad_index, glb), glb.string(), "index 1000");

  SceneData empty_mesh = make_room();
  empty_mesh.meshes[2] = Mesh();
  EXPECT_ERROR_MENTIONS(write_scene(empty_mesh, glb), glb.string(), "no triangles");

  SceneData infinite = make_room();
  infinite.levels[0].floor_y = std::numeric_limits<float>::infinity();
  EXPECT_ERROR_MENTIONS(write_scene(infinite, glb), "x.semantic.json", "not finite");

  SceneData bad_utf8 = make_room();
  bad_utf8.instances[0].name = "\xff\xfe";
  EXPECT_ERROR_MENTIONS(write_scene(bad_utf8, glb), "x.semantic.json", "UTF-8");
  EXPECT_FALSE(fs::exists(glb));  // nothing was written by the refused calls
}

class Malformed : public ::testing::Test {
 protected:
  void SetUp() override {
    glb_ = dir_.path() / "room.glb";
    sidecar_ = sidecar_path(glb_);
    write_scene(make_room(), glb_);
  }
  nlohmann::json sidecar() const { return nlohmann::json::parse(slurp(sidecar_)); }
  void set_sidecar(const nlohmann::json& j) const { spit(sidecar_, j.dump(1)); }

  TempDir dir_;
  fs::path glb_, sidecar_;
};

TEST_F(Malformed, MissingGlb) {
  fs::remove(glb_);
  EXPECT_ERROR_MENTIONS(read_scene(glb_), glb_.string(), "No such file");
}

TEST_F(Malformed, MissingSidecar) {
  fs::remove(sidecar_);
  EXPECT_ERROR_MENTIONS(read_scene(glb_), sidecar_.string(), "No such file");
}

TEST_F(Malformed, TruncatedGlb) {
  const std::string bytes = slurp(glb_);
  spit(glb_, bytes.substr(0, bytes.size() / 2));
  EXPECT_ERROR_MENTIONS(read_scene(glb_), glb_.string(), "truncated");
  spit(glb_, bytes.substr(0, 7));
  EXPECT_ERROR_MENTIONS(read_scene(glb_), glb_.string(), "truncated");
}

TEST_F(Malformed, GlbThatIsNotGltf) {
  spit(glb_, std::string(64, 'x'));
  EXPECT_ERROR_MENTIONS(read_scene(glb_), glb_.string(), "not a binary glTF");
}

TEST_F(Malformed, GlbFromAnotherWrite) {
  SceneData other = make_room();
  other.meshes[2].positions[0].x() += 0.5f;
  const fs::path other_glb = dir_.path() / "other.glb";
  write_scene(other, other_glb);
  fs::copy_file(other_glb, glb_, fs::copy_options::overwrite_existing);
  EXPECT_ERROR_MENTIONS(read_scene(glb_), glb_.string(), "does not belong to");
}

TEST_F(Malformed, SidecarThatIsNotJson) {
  spit(sidecar_, "{\"format\": \"onav-scene\", ");
  EXPECT_ERROR_MENTIONS(read_scene(glb_), sidecar_.string(), "not JSON");
  spit(sidecar_, "");
  EXPECT_ERROR_MENTIONS(read_scene(glb_), sidecar_.string(), "not JSON");
}

TEST_F(Malformed, WrongFormatVersion) {
  nlohmann::json j = sidecar();
  j["format_version"] = 3;
  set_sidecar(j);
  EXPECT_ERROR_MENTIONS(read_scene(glb_), sidecar_.string() + ": format_version 3", "reads 1 and 2");
}

TEST_F(Malformed, MissingOrMistypedField) {
  nlohmann::json j = sidecar();
  j["instances"][3].erase("level");
  set_sidecar(j);
  EXPECT_ERROR_MENTIONS(read_scene(glb_), sidecar_.string(), "instances[3].level is missing");
  j = sidecar();
  j["instances"][3]["level"] = "zero";
  set_sidecar(j);
  EXPECT_ERROR_MENTIONS(read_scene(glb_), sidecar_.string(), "not an integer");
}

TEST_F(Malformed, InstanceWithoutMesh) {
  nlohmann::json j = sidecar();
  nlohmann::json extra = j["instances"][2];
  extra["id"] = 999;
  extra["mesh"] = "instance_999";
  j["instances"].push_back(extra);
  set_sidecar(j);
  EXPECT_ERROR_MENTIONS(read_scene(glb_), glb_.string(), "no mesh 'instance_999'");
}

TEST_F(Malformed, MeshWithoutInstance) {
  nlohmann::json j = sidecar();
  j["instances"].erase(2);  // the chair, id 7
  set_sidecar(j);
  EXPECT_ERROR_MENTIONS(read_scene(glb_), glb_.string(), "mesh 'instance_7' has no instance");
}

TEST_F(Malformed, SidecarCountsDisagreeWithTheGlb) {
  nlohmann::json j = sidecar();
  j["instances"][2]["vertices"] = 23;
  set_sidecar(j);
  EXPECT_ERROR_MENTIONS(read_scene(glb_), glb_.string(), "instance_7");
}

TEST(SceneLoader, DispatchesOnWhatLiesBeside) {
  TempDir dir;
  const fs::path glb = dir.path() / "room.glb";
  write_scene(make_room(), glb);
  const auto scene = load_scene(glb);
  EXPECT_EQ(scene->name(), "test-room");
  EXPECT_EQ(scene->instances().size(), 8u);
  EXPECT_GT(scene->navmesh().polygon_count(), 0);

  // MP3D's and HM3D's files beside a path send it to their loaders (which refuse these)
  const fs::path mp3d = dir.path() / "abc.glb";
  spit(mp3d, "not a mesh");
  spit(dir.path() / "abc.house", "not a house file");
  spit(dir.path() / "abc_semantic.ply", "not a ply file");
  std::string msg = error_of([&] { load_scene(mp3d); });
  EXPECT_FALSE(msg.empty());
  EXPECT_EQ(msg.find("not a scene onav can read"), std::string::npos) << msg;

  const fs::path hm3d = dir.path() / "xyz.basis.glb";
  spit(hm3d, "not a mesh");
  spit(dir.path() / "xyz.semantic.glb", "not a mesh");
  spit(dir.path() / "xyz.semantic.txt", "not a table");
  msg = error_of([&] { load_scene(hm3d); });
  EXPECT_FALSE(msg.empty());
  EXPECT_EQ(msg.find("not a scene onav can read"), std::string::npos) << msg;
}

TEST(SceneLoader, UnknownFileSaysWhatItLookedFor) {
  TempDir dir;
  const fs::path lone = dir.path() / "lone.glb";
  spit(lone, "whatever");
  const std::string msg = error_of([&] { load_scene(lone); });
  EXPECT_NE(msg.find(lone.string() + ": not a scene onav can read"), std::string::npos) << msg;
  EXPECT_NE(msg.find("lone.semantic.json"), std::string::npos) << msg;
  EXPECT_NE(msg.find("lone.house"), std::string::npos) << msg;
  EXPECT_NE(msg.find("lone_semantic.ply"), std::string::npos) << msg;
  EXPECT_NE(msg.find("lone.semantic.txt"), std::string::npos) << msg;
  EXPECT_ERROR_MENTIONS(load_scene(dir.path() / "nothing.glb"), "nothing.glb", "no such file");
}

TEST(SceneCache, SamePathGivesTheSameSceneLoadedOnce) {
  TempDir dir;
  const fs::path glb = dir.path() / "room.glb";
  write_scene(make_room(), glb);
  SceneCache cache;
  EXPECT_EQ(cache.size(), 0u);
  const auto a = cache.get(glb);
  const auto b = cache.get(dir.path() / "." / "room.glb");
  const auto c = cache.get(dir.path() / "sub" / ".." / "room.glb");
  EXPECT_EQ(a.get(), b.get());
  EXPECT_EQ(a.get(), c.get());
  EXPECT_EQ(cache.size(), 1u);

  // a failed load is not kept, and names the file
  EXPECT_ERROR_MENTIONS(cache.get(dir.path() / "missing.glb"), "missing.glb", "not a scene");
  EXPECT_EQ(cache.size(), 1u);

  // another scene is another entry
  const fs::path other = dir.path() / "other.glb";
  SceneData d = make_room();
  d.name = "other-room";
  write_scene(d, other);
  const auto o = cache.get(other);
  EXPECT_NE(o.get(), a.get());
  EXPECT_EQ(o->name(), "other-room");
  EXPECT_EQ(cache.size(), 2u);
}

TEST(SceneCache, ThreadsAskingAtOnceShareOneLoad) {
  TempDir dir;
  const fs::path glb = dir.path() / "room.glb";
  const fs::path other = dir.path() / "other.glb";
  write_scene(make_room(), glb);
  write_scene(make_room(), other);
  SceneCache cache;
  constexpr int kThreads = 8;
  std::vector<std::shared_ptr<const Scene>> got(kThreads);
  std::vector<std::thread> threads;
  for (size_t t = 0; t < kThreads; ++t) {
    // even threads ask for the room under two spellings, odd ones for the other scene
    const fs::path path = t % 2 ? other : t % 4 ? dir.path() / "." / "room.glb" : glb;
    threads.emplace_back([&cache, &got, t, path] { got[t] = cache.get(path); });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(cache.size(), 2u);
  for (size_t t = 0; t < kThreads; ++t) EXPECT_EQ(got[t].get(), got[t % 2].get()) << t;
  EXPECT_NE(got[0].get(), got[1].get());
}

TEST(SceneIo, GeneratedHouseRoundTrips) {
  TempDir dir;
  for (uint64_t seed : {1u, 2u, 3u}) {
    const SceneData house = generate_house(seed);
    const fs::path glb = dir.path() / (house_name(seed) + ".glb");
    write_scene(house, glb);
    expect_same_data(house, read_scene(glb));
    const auto scene = load_scene(glb);
    EXPECT_EQ(scene->name(), house.name);
    EXPECT_EQ(scene->instances().size(), house.instances.size());
  }
}

}  // namespace
}  // namespace onav::sim
