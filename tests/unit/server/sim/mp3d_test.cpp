#include "server/sim/mp3d.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "common/check.h"
#include "common/categories.h"
#include "common/log.h"
#include "server/sim/navmesh.h"
#include "server/sim/renderer.h"
#include "tests/support/textured_glb.h"

namespace onav::sim {
namespace {

namespace fs = std::filesystem;

// the id the loader gives faces of no .house object (mp3d.cpp)
constexpr InstanceId kUnlabeled = 65535;

// A minimal .house in the layout MP3D's writer uses: one level, three regions (a bedroom and
// a kitchen on level 0, one on no level), two categories, objects 3 (floor), 230 (chair), 5
// (no category) and 8 (no faces in the mesh).
constexpr char kHouse[] =
    "ASCII 1.1\n"
    "H  test0001  -  0 0 0 0 0 4 2 3 0 1  0 0 0 0 0  -2 -2 -0.1  2 2 3  0 0 0 0 0\n"
    "L  0  0  -  0 0 1.5  -2 -2 -0.1  2 2 3  0 0 0 0 0\n"
    "R  0 0  0 0  b  -1 0 1.5  -2 -2 -0.1  0 2 3  3  0 0 0 0\n"
    "R  1 0  0 0  k  1 0 1.5  0 -2 -0.1  2 2 3  3  0 0 0 0\n"
    "R  2 -1  0 0  -  5 5 0  4 4 0  6 6 1  1  0 0 0 0\n"
    "P  pano0  0 0  0  0 0 1.5  0 0 0 0 0\n"
    "C  0  2 floor  2 floor  0 0 0 0 0\n"
    "C  1  5 office#chair  3 chair  0 0 0 0 0\n"
    "O  3 0 0  0 0 0  1 0 0  0 1 0  2 2 0.05  0 0 0 0 0 0 0 0\n"
    "O  230 1 1  0.75 1 0.45  1 0 0  0 1 0  0.25 0.05 0.45  0 0 0 0 0 0 0 0\n"
    "O  5 2 -1  5 5 0.5  1 0 0  0 1 0  0.5 0.5 0.5  0 0 0 0 0 0 0 0\n"
    "O  8 1 1  1 1 1  1 0 0  0 1 0  0.1 0.1 0.1  0 0 0 0 0 0 0 0\n"
    "E  0 3 1000000  16  0 0 0  -2 -2 0  2 2 0  0 0 0 0 0\n";

struct PlyVertex {
  float x, y, z;
  uint8_t r, g, b;
};
struct PlyFace {
  std::vector<int32_t> corners;
  int32_t object_id;
};

template <typename T>
void put(std::string* s, T v) {
  s->append(reinterpret_cast<const char*>(&v), sizeof(T));
}

// A binary little-endian _semantic.ply. With `extras`, vertices also carry normals and texture
// coordinates and faces two more ints, which the loader must skip.
std::string ply_bytes(const std::vector<PlyVertex>& vs, const std::vector<PlyFace>& fs,
                      bool extras = false) {
  std::string s = "ply\nformat binary_little_endian 1.0\ncomment written by mp3d_test\n";
  s += "element vertex " + std::to_string(vs.size()) + "\n";
  s += "property float x\nproperty float y\nproperty float z\n";
  if (extras)
    s += "property float nx\nproperty float ny\nproperty float nz\n"
         "property float u\nproperty float v\n";
  s += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  s += "element face " + std::to_string(fs.size()) + "\n";
  s += "property list uchar int vertex_indices\nproperty int object_id\n";
  if (extras) s += "property int category_id\nproperty short segment_id\n";
  s += "end_header\n";
  for (const PlyVertex& v : vs) {
    put(&s, v.x);
    put(&s, v.y);
    put(&s, v.z);
    if (extras) {
      put(&s, 0.0f);
      put(&s, 0.0f);
      put(&s, 1.0f);
      put(&s, 0.25f);
      put(&s, 0.75f);
    }
    put(&s, v.r);
    put(&s, v.g);
    put(&s, v.b);
  }
  for (const PlyFace& f : fs) {
    put(&s, static_cast<uint8_t>(f.corners.size()));
    for (int32_t c : f.corners) put(&s, c);
    put(&s, f.object_id);
    if (extras) {
      put(&s, int32_t{-7});
      put(&s, int16_t{12});
    }
  }
  return s;
}

// z-up: a 4 x 4 m floor quad (object 3), a chair's back (object 230, two triangles), one
// triangle of object 5, one of no object (-1) and one of an object the .house lacks (77)
std::vector<PlyVertex> fixture_vertices() {
  return {{-2, -2, 0, 100, 100, 100}, {2, -2, 0, 100, 100, 100},    {2, 2, 0, 100, 100, 100},
          {-2, 2, 0, 100, 100, 100},  {0.5f, 1, 0, 200, 10, 10},    {1, 1, 0, 200, 10, 10},
          {1, 1, 0.9f, 200, 10, 10},  {0.5f, 1, 0.9f, 200, 10, 10}, {5, 5, 0, 1, 2, 3},
          {5.5f, 5, 0, 1, 2, 3},      {5, 5.5f, 0, 1, 2, 3}};
}
std::vector<PlyFace> fixture_faces() {
  return {{{0, 1, 2, 3}, 3}, {{4, 5, 6}, 230}, {{4, 6, 7}, 230},
          {{8, 9, 10}, 5},   {{8, 10, 9}, -1}, {{9, 10, 8}, 77}};
}

// The render mesh, z-up as the semantic mesh: the 4 x 4 m floor, textured by quadrants (the
// image's top left red, top right green, bottom left blue, bottom right white; u = (x + 2) / 4,
// v = (y + 2) / 4, v down the image, repeating), 2 m longer in x than the semantic mesh's, and
// an untextured 1 m square shelf 1.5 m above it that the semantic mesh lacks.
const Color3 kRed(220, 20, 20), kGreen(20, 200, 20), kBlue(20, 20, 220), kWhite(250, 250, 250);
constexpr int kTexture = 64;

std::string render_glb() {
  std::vector<uint8_t> rgb(3 * kTexture * kTexture);
  for (int r = 0; r < kTexture; ++r) {
    for (int c = 0; c < kTexture; ++c) {
      const Color3 col = r < kTexture / 2 ? (c < kTexture / 2 ? kRed : kGreen) : (c < kTexture / 2 ? kBlue : kWhite);
      std::copy(col.data(), col.data() + 3, &rgb[3 * static_cast<size_t>(r * kTexture + c)]);
    }
  }
  test::GlbPrimitive floor;
  floor.positions = {{-2, -2, 0}, {4, -2, 0}, {4, 2, 0}, {-2, 2, 0}};
  for (const Eigen::Vector3f& p : floor.positions) floor.uvs.emplace_back((p.x() + 2) / 4, (p.y() + 2) / 4);
  floor.indices = {0, 1, 2, 0, 2, 3};
  floor.image = 0;
  test::GlbPrimitive shelf;
  shelf.positions = {{0.2f, 0.2f, 1.5f}, {1.2f, 0.2f, 1.5f}, {1.2f, 1.2f, 1.5f}, {0.2f, 1.2f, 1.5f}};
  shelf.indices = {0, 1, 2, 0, 2, 3};
  return test::textured_glb({floor, shelf}, {test::png_of(kTexture, kTexture, rgb)});
}

void write_file(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << p;
}

class Mp3dTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("onav_mp3d_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    glb_ = dir_ / "test0001.glb";
    house_ = dir_ / "test0001.house";
    ply_ = dir_ / "test0001_semantic.ply";
    write_file(glb_, render_glb());
    write_file(house_, kHouse);
    write_file(ply_, ply_bytes(fixture_vertices(), fixture_faces()));
  }
  void TearDown() override { fs::remove_all(dir_); }

  // load_mp3d must throw an Error whose message names `file` and contains `needle`
  void expect_refused(const std::string& file, const std::string& needle) {
    try {
      load_mp3d(glb_);
      ADD_FAILURE() << "accepted a scene that should be refused (" << needle << ")";
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(file), std::string::npos) << what;
      EXPECT_NE(what.find(needle), std::string::npos) << what;
    }
  }

  void write_house_line(const std::string& from, const std::string& to) {
    std::string text = kHouse;
    const size_t at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    write_file(house_, text);
  }

  fs::path dir_, glb_, house_, ply_;
};

const Instance* find(const SceneData& d, InstanceId id) {
  for (const Instance& inst : d.instances) {
    if (inst.id == id) return &inst;
  }
  return nullptr;
}

const Mesh& mesh_of(const SceneData& d, InstanceId id) {
  for (size_t i = 0; i < d.instances.size(); ++i) {
    if (d.instances[i].id == id) return d.meshes[i];
  }
  ONAV_CHECK(false);
  return d.meshes.front();
}

TEST_F(Mp3dTest, FindsTheScene) {
  EXPECT_TRUE(is_mp3d_scene(glb_));
  EXPECT_FALSE(is_mp3d_scene(dir_ / "other.glb"));
  fs::remove(ply_);
  EXPECT_FALSE(is_mp3d_scene(glb_));
}

TEST_F(Mp3dTest, OneInstancePerObjectWithFaces) {
  const SceneData d = load_mp3d(glb_);
  EXPECT_EQ(d.name, "test0001");
  EXPECT_FALSE(d.closed_geometry);
  ASSERT_EQ(d.instances.size(), 4u);
  ASSERT_EQ(d.meshes.size(), 4u);
  // in id order; object 8 has no faces and no instance; -1 and 77 share the unlabeled one
  EXPECT_EQ(d.instances[0].id, 3u);
  EXPECT_EQ(d.instances[1].id, 5u);
  EXPECT_EQ(d.instances[2].id, 230u);
  EXPECT_EQ(d.instances[3].id, kUnlabeled);
  EXPECT_EQ(find(d, 8), nullptr);

  const Instance& floor = *find(d, 3);
  EXPECT_EQ(floor.mpcat40, mpcat40::kFloor);
  EXPECT_EQ(floor.goal_category, -1);
  EXPECT_EQ(floor.raw_category, "floor");
  EXPECT_EQ(floor.name, "0_0_3");
  EXPECT_EQ(floor.level, 0);
  EXPECT_EQ(floor.room, 0);

  const Instance& chair = *find(d, 230);
  EXPECT_EQ(chair.mpcat40, mpcat40::kChair);
  EXPECT_EQ(chair.goal_category, *goal_category_from_name("chair"));
  EXPECT_EQ(chair.raw_category, "office chair");  // '#' stands for a space
  EXPECT_EQ(chair.name, "0_1_230");               // habitat's "<level>_<region>_<object>"
  EXPECT_EQ(chair.level, 0);
  EXPECT_EQ(chair.room, 1);

  // an object of no category in a region of no level
  const Instance& five = *find(d, 5);
  EXPECT_EQ(five.mpcat40, mpcat40::kUnlabeled);
  EXPECT_EQ(five.goal_category, -1);
  EXPECT_EQ(five.name, "_2_5");
  EXPECT_EQ(five.level, -1);
  EXPECT_EQ(five.room, -1);

  const Instance& rest = *find(d, kUnlabeled);
  EXPECT_EQ(rest.mpcat40, mpcat40::kUnlabeled);
  EXPECT_EQ(rest.goal_category, -1);
  EXPECT_EQ(rest.name, "unlabeled");
  EXPECT_EQ(mesh_of(d, kUnlabeled).triangle_count(), 2u);
}

TEST_F(Mp3dTest, RotatesToYUp) {
  const SceneData d = load_mp3d(glb_);
  // the quad face became two triangles over its own four vertices
  const Mesh& floor = mesh_of(d, 3);
  EXPECT_EQ(floor.triangle_count(), 2u);
  EXPECT_EQ(floor.positions.size(), 4u);
  // (x, y, z) -> (x, z, -y): the chair's top corner (1, 1, 0.9) is at (1, 0.9, -1)
  const Mesh& chair = mesh_of(d, 230);
  ASSERT_EQ(chair.positions.size(), 4u);
  EXPECT_EQ(chair.triangle_count(), 2u);
  bool found = false;
  for (const Eigen::Vector3f& p : chair.positions) {
    found = found || p.isApprox(Eigen::Vector3f(1, 0.9f, -1));
  }
  EXPECT_TRUE(found);
  const Instance& c = *find(d, 230);
  EXPECT_TRUE(c.bounds.min().isApprox(Eigen::Vector3f(0.5f, 0, -1))) << c.bounds.min().transpose();
  EXPECT_TRUE(c.bounds.max().isApprox(Eigen::Vector3f(1, 0.9f, -1))) << c.bounds.max().transpose();
  const Instance& f = *find(d, 3);
  EXPECT_TRUE(f.bounds.min().isApprox(Eigen::Vector3f(-2, 0, -2)));
  EXPECT_TRUE(f.bounds.max().isApprox(Eigen::Vector3f(2, 0, 2)));
  // vertex colours come from the ply
  ASSERT_EQ(chair.colors.size(), chair.positions.size());
  for (const Color3& col : chair.colors) EXPECT_EQ(col, Color3(200, 10, 10));
  EXPECT_TRUE(chair.normals.empty());
}

TEST_F(Mp3dTest, TheRenderMeshIsTheGlbWithItsTexture) {
  const SceneData d = load_mp3d(glb_);
  ASSERT_EQ(d.render_meshes.size(), 2u);
  ASSERT_EQ(d.textures.size(), 1u);
  EXPECT_EQ(d.textures[0].width, kTexture);
  EXPECT_EQ(d.textures[0].height, kTexture);
  // decoded rows top first: the first pixel is the top left quadrant's, the last the bottom right's
  EXPECT_EQ(Color3(d.textures[0].rgb[0], d.textures[0].rgb[1], d.textures[0].rgb[2]), kRed);
  const size_t last = d.textures[0].rgb.size() - 3;
  EXPECT_EQ(Color3(d.textures[0].rgb[last], d.textures[0].rgb[last + 1], d.textures[0].rgb[last + 2]), kWhite);
  // rotated to y-up like the semantic mesh, with glTF's texture coordinates
  const TexturedMesh* floor = nullptr;
  for (const TexturedMesh& m : d.render_meshes) floor = m.texture == 0 ? &m : floor;
  ASSERT_NE(floor, nullptr);
  ASSERT_EQ(floor->positions.size(), 4u);
  ASSERT_EQ(floor->uvs.size(), 4u);
  EXPECT_EQ(floor->indices.size(), 6u);
  for (size_t v = 0; v < 4; ++v) {
    const Eigen::Vector3f& p = floor->positions[v];
    EXPECT_FLOAT_EQ(p.y(), 0);
    EXPECT_NEAR(floor->uvs[v].x(), (p.x() + 2) / 4, 1e-6f);
    EXPECT_NEAR(floor->uvs[v].y(), (-p.z() + 2) / 4, 1e-6f);
  }
}

// Colour and depth come from the textured render mesh, unlit; ids from the semantic mesh over
// a z-buffer of its own: seen from 2.5 m above, each floor quadrant shows its texture colour
// exactly (not the semantic mesh's grey, not shaded), the shelf shows at 1 m depth in grey and
// the ids under it are the floor's, which the semantic mesh has there.
TEST_F(Mp3dTest, ColourAndDepthShowTheRenderMeshAndIdsTheSemanticMesh) {
  const auto scene = Scene::build(load_mp3d(glb_), {}, glb_.string());
  Renderer renderer({}, Log::silent());
  CameraSpec cam;
  cam.width = cam.height = 64;
  cam.hfov = std::numbers::pi_v<float> / 2;
  // looking straight down: image right is +x, image up is -z
  Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();
  pose.translate(Eigen::Vector3f(0, 2.5f, 0));
  pose.rotate(Eigen::AngleAxisf(-std::numbers::pi_v<float> / 2, Eigen::Vector3f::UnitX()));
  Frame f;
  renderer.render(*scene, pose, cam, kRgb | kDepth | kInstanceIds, &f);
  // the pixel that sees world (x, z) at `depth` below the camera (the floor's by default)
  auto at = [&](float x, float z, float depth = 2.5f) {
    const int col = static_cast<int>(std::floor(32 + x / depth * 32));
    const int row = static_cast<int>(std::floor(32 + z / depth * 32));
    return static_cast<size_t>(row * 64 + col);
  };
  auto rgb = [&](size_t i) { return Color3(f.rgb[3 * i], f.rgb[3 * i + 1], f.rgb[3 * i + 2]); };
  // the texture's top rows lie at y = -2 in MP3D's frame, z = +2 here
  EXPECT_EQ(rgb(at(-1, 1)), kRed);
  EXPECT_EQ(rgb(at(1, 1)), kGreen);
  EXPECT_EQ(rgb(at(-1, -1)), kBlue);
  EXPECT_EQ(rgb(at(1.5f, -0.3f)), kWhite);  // beside the shelf's image
  for (const size_t i : {at(-1, 1), at(1, 1), at(-1, -1), at(1.5f, -0.3f)}) {
    EXPECT_NEAR(f.depth[i], 2.5f, 1e-3f);
    EXPECT_EQ(f.ids[i], 3u);
  }
  const size_t shelf = at(0.7f, -0.7f, 1.0f);
  EXPECT_EQ(rgb(shelf), Color3(160, 160, 160));
  EXPECT_NEAR(f.depth[shelf], 1.0f, 1e-3f);
  EXPECT_EQ(f.ids[shelf], 3u);
  // beyond the floor: nothing
  EXPECT_EQ(f.ids[0], kNoInstance);
  EXPECT_EQ(f.depth[0], 0.0f);
  // categories take the semantic pass too; depth alone skips it and matches
  Frame c;
  renderer.render(*scene, pose, cam, kDepth | kCategories, &c);
  EXPECT_EQ(c.categories[at(-1, 1)], mpcat40::kFloor);
  EXPECT_EQ(c.depth, f.depth);
  Frame d;
  renderer.render(*scene, pose, cam, kDepth, &d);
  EXPECT_EQ(d.depth, f.depth);
}

TEST_F(Mp3dTest, TheNavmeshIsBuiltFromTheRenderMesh) {
  // the floor beyond x = 2 is the render mesh's alone: the navmesh has it
  const auto scene = Scene::build(load_mp3d(glb_), {}, glb_.string());
  NavQuery query(scene->navmesh());
  EXPECT_TRUE(query.snap({3, 0, 0}, 0.1f, 0.1f).has_value());
  EXPECT_TRUE(query.snap({-1, 0, 1}, 0.1f, 0.1f).has_value());
  EXPECT_FALSE(query.snap({5, 0, 0}, 0.1f, 0.1f).has_value());
}

TEST_F(Mp3dTest, RefusesARenderMeshItCannotRead) {
  write_file(glb_, "not a glb");
  expect_refused("test0001.glb", "assimp cannot read it");
  // a texture OpenCV cannot decode
  test::GlbPrimitive floor;
  floor.positions = {{-2, -2, 0}, {2, -2, 0}, {2, 2, 0}};
  floor.uvs = {{0, 0}, {1, 0}, {1, 1}};
  floor.indices = {0, 1, 2};
  floor.image = 0;
  write_file(glb_, test::textured_glb({floor}, {std::string("\x89PNG\r\n\x1a\n broken")}));
  expect_refused("test0001.glb", "cannot be decoded by OpenCV");
}

TEST_F(Mp3dTest, LevelsAndRoomsFromTheHouse) {
  const SceneData d = load_mp3d(glb_);
  ASSERT_EQ(d.levels.size(), 1u);
  EXPECT_FLOAT_EQ(d.levels[0].floor_y, -0.1f);
  EXPECT_FLOAT_EQ(d.levels[0].ceiling_y, 3.0f);
  EXPECT_TRUE(d.levels[0].bounds.min().isApprox(Eigen::Vector3f(-2, -0.1f, -2)));
  EXPECT_TRUE(d.levels[0].bounds.max().isApprox(Eigen::Vector3f(2, 3, 2)));
  // the region of no level is no room
  ASSERT_EQ(d.rooms.size(), 2u);
  EXPECT_EQ(d.rooms[0].type, "bedroom");  // 'b'; 'a' is a bathroom
  EXPECT_EQ(d.rooms[1].type, "kitchen");
  EXPECT_EQ(d.rooms[1].level, 0);
  // region 1's box x 0..2, y -2..2, z -0.1..3 rotated
  EXPECT_TRUE(d.rooms[1].bounds.min().isApprox(Eigen::Vector3f(0, -0.1f, -2)));
  EXPECT_TRUE(d.rooms[1].bounds.max().isApprox(Eigen::Vector3f(2, 3, 2)));
}

TEST_F(Mp3dTest, SkipsPropertiesItDoesNotUse) {
  write_file(ply_, ply_bytes(fixture_vertices(), fixture_faces(), /*extras=*/true));
  const SceneData d = load_mp3d(glb_);
  ASSERT_EQ(d.instances.size(), 4u);
  const Mesh& chair = mesh_of(d, 230);
  for (const Color3& col : chair.colors) EXPECT_EQ(col, Color3(200, 10, 10));
  // the file's normals (0, 0, 1) are rotated to y-up too
  ASSERT_EQ(chair.normals.size(), chair.positions.size());
  EXPECT_TRUE(chair.normals[0].isApprox(Eigen::Vector3f(0, 1, 0)));
  bool found = false;
  for (const Eigen::Vector3f& p : chair.positions) {
    found = found || p.isApprox(Eigen::Vector3f(1, 0.9f, -1));
  }
  EXPECT_TRUE(found);
}

TEST_F(Mp3dTest, SceneBuildAcceptsIt) {
  const auto scene = Scene::build(load_mp3d(glb_), {}, glb_.string());
  EXPECT_EQ(scene->instances().size(), 4u);
  EXPECT_EQ(scene->triangle_count(), 7u);
  EXPECT_EQ(scene->mpcat40_of(230), mpcat40::kChair);
  EXPECT_EQ(scene->mpcat40_of(kUnlabeled), mpcat40::kUnlabeled);
  EXPECT_EQ(scene->level_at(0.0f), 0);
  EXPECT_GT(scene->navmesh().polygon_count(), 0);
}

TEST_F(Mp3dTest, RefusesMissingFiles) {
  fs::remove(glb_);
  expect_refused("test0001.glb", "no such file");
  SetUp();
  fs::remove(house_);
  expect_refused("test0001.house", "no such file");
  SetUp();
  fs::remove(ply_);
  expect_refused("test0001_semantic.ply", "no such file");
}

TEST_F(Mp3dTest, RefusesABadPly) {
  const std::string good = ply_bytes(fixture_vertices(), fixture_faces());
  // fewer bytes than the header promises: in the fixed-size vertices, then inside the faces
  const size_t header = good.find("end_header\n") + 11;
  write_file(ply_, good.substr(0, header + 20));
  expect_refused("test0001_semantic.ply", "truncated");
  write_file(ply_, good.substr(0, good.size() - 3));
  expect_refused("test0001_semantic.ply", "truncated: face record 5");
  // a corner beyond the vertices
  std::vector<PlyFace> faces = fixture_faces();
  faces[2].corners[1] = 99;
  write_file(ply_, ply_bytes(fixture_vertices(), faces));
  expect_refused("test0001_semantic.ply", "face 2 has vertex index 99 but the file has 11");
  faces = fixture_faces();
  faces[0].corners[0] = -4;
  write_file(ply_, ply_bytes(fixture_vertices(), faces));
  expect_refused("test0001_semantic.ply", "vertex index -4");
  // headers
  auto with_header = [&](const std::string& from, const std::string& to) {
    std::string bytes = good;
    bytes.replace(bytes.find(from), from.size(), to);
    write_file(ply_, bytes);
  };
  with_header("ply\n", "plx\n");
  expect_refused("test0001_semantic.ply", "bad PLY header");
  with_header("binary_little_endian", "binary_big_endian");
  expect_refused("test0001_semantic.ply",
                 "line 2: format 'binary_big_endian 1.0' is not supported");
  with_header("property float y", "property flaot y");
  expect_refused("test0001_semantic.ply", "line 6: unknown type 'flaot'");
  with_header("end_header\n", "end_headr\n");
  expect_refused("test0001_semantic.ply", "unknown keyword 'end_headr'");
  with_header("property int object_id\n", "");
  expect_refused("test0001_semantic.ply", "no property 'object_id'");
  with_header("element vertex 11", "element vertex 1000000000000");
  expect_refused("test0001_semantic.ply", "truncated");
  // no end_header at all
  write_file(ply_, "ply\nformat binary_little_endian 1.0\nelement vertex 3\n");
  expect_refused("test0001_semantic.ply", "no end_header");
}

TEST_F(Mp3dTest, NeverReadsPastTheEnd) {
  // every prefix of the file, and the file with single bytes changed: a scene or an Error
  const std::string good = ply_bytes(fixture_vertices(), fixture_faces(), /*extras=*/true);
  auto load_or_refuse = [&](const std::string& bytes) {
    write_file(ply_, bytes);
    try {
      load_mp3d(glb_);
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("test0001"), std::string::npos) << e.what();
    }
  };
  for (size_t n = 0; n < good.size(); ++n) load_or_refuse(good.substr(0, n));
  uint32_t state = 12345;
  for (int k = 0; k < 300; ++k) {
    state = state * 1664525u + 1013904223u;
    std::string bytes = good;
    bytes[(state >> 8) % bytes.size()] = static_cast<char>(state >> 24);
    load_or_refuse(bytes);
  }
}

TEST_F(Mp3dTest, RefusesABadHouse) {
  write_house_line("ASCII 1.1", "ASCII 1.0");
  expect_refused("test0001.house", "line 1: expected the header 'ASCII 1.1'");
  // an O record with one field too few
  write_house_line("O  230 1 1  0.75 1 0.45", "O  230 1 1  0.75 1");
  expect_refused("test0001.house", "line 11: O record has 23 fields, expected 24");
  write_house_line("L  0  0  -  0 0 1.5  -2 -2 -0.1  2 2 3  0 0 0 0 0",
                   "L  0  0  -  0 0 1.5  -2 -2 -0.1  2 2 3  0 0 0 0 0 0");
  expect_refused("test0001.house", "line 3: L record has 19 fields, expected 18");
  // not numbers
  write_house_line("O  230 1 1", "O  2x0 1 1");
  expect_refused("test0001.house", "line 11: O record field 1 '2x0' is not an integer");
  write_house_line("R  1 0  0 0  k  1 0 1.5  0 -2", "R  1 0  0 0  k  1 0 1.5  zero -2");
  expect_refused("test0001.house", "line 5: R record field 9 'zero' is not a finite number");
  // references to records that do not exist
  write_house_line("O  230 1 1", "O  230 1 9");
  expect_refused("test0001.house", "object 230 has category 9 but the file has 2 categories");
  write_house_line("O  230 1 1", "O  230 7 1");
  expect_refused("test0001.house", "object 230 is in region 7");
  write_house_line("C  1  5 office#chair  3 chair", "C  1  5 office#chair  43 chair");
  expect_refused("test0001.house", "line 9: mpcat40 index 43 is outside 0..41");
  write_house_line("O  5 2 -1", "O  230 2 -1");
  expect_refused("test0001.house", "object 230 appears twice");
  write_house_line("O  5 2 -1", "O  65535 2 -1");
  expect_refused("test0001.house", "object index 65535 is outside 0..65534");
  write_house_line("R  1 0  0 0  k", "R  1 0  0 0  q");
  expect_refused("test0001.house", "unknown region label 'q'");
  write_house_line("E  0 3", "X  0 3");
  expect_refused("test0001.house", "line 14: unknown record type 'X'");
}

}  // namespace
}  // namespace onav::sim
