#include "server/sim/hm3d.h"

#include <assimp/scene.h>
#include <gtest/gtest.h>
#include <unistd.h>
#include <assimp/Exporter.hpp>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "common/check.h"
#include "common/categories.h"
#include "server/sim/navmesh.h"
#include "tests/support/textured_glb.h"

namespace onav::sim {
namespace {

namespace fs = std::filesystem;

// the id the loader gives faces whose colour no annotation names (hm3d.cpp)
constexpr InstanceId kUnlabeled = 65535;

// One mesh of the fixture: triangles of one vertex colour, under a node with a translation.
struct TestMesh {
  std::vector<Eigen::Vector3f> positions;
  std::vector<uint32_t> indices;
  Color3 color;
  Eigen::Vector3f translation = Eigen::Vector3f::Zero();
};

TestMesh quad(Eigen::Vector3f a, Eigen::Vector3f b, Eigen::Vector3f c, Eigen::Vector3f d,
              Color3 color) {
  return {{a, b, c, d}, {0, 1, 2, 0, 2, 3}, color};
}

// Writes `meshes` with assimp's glb2 exporter (vertex colours as COLOR_0), one node each.
void write_glb(const fs::path& path, const std::vector<TestMesh>& meshes) {
  auto scene = std::make_unique<aiScene>();
  scene->mNumMaterials = 1;
  scene->mMaterials = new aiMaterial* [1] { new aiMaterial() };
  const auto n = static_cast<unsigned>(meshes.size());
  scene->mNumMeshes = n;
  scene->mMeshes = new aiMesh*[n];
  scene->mRootNode = new aiNode("root");
  scene->mRootNode->mNumChildren = n;
  scene->mRootNode->mChildren = new aiNode*[n];
  for (unsigned i = 0; i < n; ++i) {
    const TestMesh& t = meshes[i];
    auto* m = new aiMesh();
    m->mMaterialIndex = 0;
    m->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
    m->mNumVertices = static_cast<unsigned>(t.positions.size());
    m->mVertices = new aiVector3D[m->mNumVertices];
    m->mColors[0] = new aiColor4D[m->mNumVertices];
    for (unsigned v = 0; v < m->mNumVertices; ++v) {
      m->mVertices[v] = aiVector3D(t.positions[v].x(), t.positions[v].y(), t.positions[v].z());
      m->mColors[0][v] =
          aiColor4D(t.color.x() / 255.0f, t.color.y() / 255.0f, t.color.z() / 255.0f, 1.0f);
    }
    m->mNumFaces = static_cast<unsigned>(t.indices.size() / 3);
    m->mFaces = new aiFace[m->mNumFaces];
    for (unsigned f = 0; f < m->mNumFaces; ++f) {
      m->mFaces[f].mNumIndices = 3;
      m->mFaces[f].mIndices =
          new unsigned[3]{t.indices[3 * f], t.indices[3 * f + 1], t.indices[3 * f + 2]};
    }
    scene->mMeshes[i] = m;
    auto* node = new aiNode("mesh" + std::to_string(i));
    node->mParent = scene->mRootNode;
    node->mNumMeshes = 1;
    node->mMeshes = new unsigned[1]{i};
    aiMatrix4x4::Translation(aiVector3D(t.translation.x(), t.translation.y(), t.translation.z()),
                             node->mTransformation);
    scene->mRootNode->mChildren[i] = node;
  }
  Assimp::Exporter exporter;
  ASSERT_EQ(exporter.Export(scene.get(), "glb2", path.string()), AI_SUCCESS)
      << exporter.GetErrorString();
}

template <typename T>
void put(std::string* s, T v) {
  s->append(reinterpret_cast<const char*>(&v), sizeof(T));
}

// A hand-made glb with one triangle whose COLOR_0 is normalised unsigned bytes (VEC4), the
// encoding scanned datasets often use instead of floats.
std::string glb_with_byte_colors(Color3 color) {
  std::string bin;
  for (float f : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 0.f, 1.f}) put(&bin, f);  // 36 bytes
  for (uint16_t i : {0, 1, 2, 0}) put(&bin, i);                                // 8 bytes
  for (int v = 0; v < 3; ++v) {
    for (uint8_t c : {color.x(), color.y(), color.z(), uint8_t{255}}) put(&bin, c);  // 12 bytes
  }
  std::string json =
      R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],)"
      R"("meshes":[{"primitives":[{"attributes":{"POSITION":0,"COLOR_0":2},"indices":1}]}],)"
      R"("buffers":[{"byteLength":56}],"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},)"
      R"({"buffer":0,"byteOffset":36,"byteLength":6},{"buffer":0,"byteOffset":44,"byteLength":12}],)"
      R"("accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",)"
      R"("min":[0,0,0],"max":[1,0,1]},{"bufferView":1,"componentType":5123,"count":3,)"
      R"("type":"SCALAR"},{"bufferView":2,"componentType":5121,"normalized":true,"count":3,)"
      R"("type":"VEC4"}]})";
  while (json.size() % 4) json += ' ';
  std::string glb;
  put(&glb, uint32_t{0x46546C67});
  put(&glb, uint32_t{2});
  put(&glb, static_cast<uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
  put(&glb, static_cast<uint32_t>(json.size()));
  put(&glb, uint32_t{0x4E4F534A});
  glb += json;
  put(&glb, static_cast<uint32_t>(bin.size()));
  put(&glb, uint32_t{0x004E4942});
  glb += bin;
  return glb;
}

void write_file(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << p;
}

constexpr char kAnnotations[] =
    "HM3D Semantic Annotations\n"
    "1,102030,\"floor\",0\n"
    "2,AA0000,\"chair\",0\n"
    "3,0000cc,\"tv\",1\n"
    "4,FFFFFF,\"towel\",1\n"
    "5,00BB00,\"chair\",1\n"
    "6,C0FFEE,\"Kitchen_Cabinet\",1\n";

// y-up: a 4 x 4 m floor, two chairs (the second under a node moved 1 m along x), a tv, a
// kitchen cabinet, and a triangle of a colour no annotation names; the towel has no faces
std::vector<TestMesh> fixture() {
  using V = Eigen::Vector3f;
  std::vector<TestMesh> m;
  m.push_back(quad(V(-2, 0, -2), V(-2, 0, 2), V(2, 0, 2), V(2, 0, -2), Color3(0x10, 0x20, 0x30)));
  m.push_back(quad(V(0.5f, 0, 1), V(1, 0, 1), V(1, 0.9f, 1), V(0.5f, 0.9f, 1), Color3(0xAA, 0, 0)));
  m.push_back(quad(V(0.5f, 0, 0.5f), V(1, 0, 0.5f), V(1, 0.9f, 0.5f), V(0.5f, 0.9f, 0.5f),
                   Color3(0, 0xBB, 0)));
  m.back().translation = V(1, 0, 0);
  m.push_back(quad(V(-1.5f, 1, -1.9f), V(-0.5f, 1, -1.9f), V(-0.5f, 1.6f, -1.9f),
                   V(-1.5f, 1.6f, -1.9f), Color3(0, 0, 0xCC)));
  m.push_back(quad(V(1.5f, 0, -1.9f), V(1.9f, 0, -1.9f), V(1.9f, 0.8f, -1.9f), V(1.5f, 0.8f, -1.9f),
                   Color3(0xC0, 0xFF, 0xEE)));
  m.push_back(
      {{V(-1, 2.5f, -1), V(1, 2.5f, -1), V(0, 2.5f, 1)}, {0, 1, 2}, Color3(0x12, 0x34, 0x56)});
  return m;
}

class Hm3dTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("onav_hm3d_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    basis_ = dir_ / "TEEsavR23oF.basis.glb";
    glb_ = dir_ / "TEEsavR23oF.semantic.glb";
    txt_ = dir_ / "TEEsavR23oF.semantic.txt";
    // the Basis release's render mesh must exist but is not read
    write_file(basis_, "");
    write_glb(glb_, fixture());
    write_file(txt_, kAnnotations);
  }
  void TearDown() override { fs::remove_all(dir_); }

  void expect_refused(const std::string& file, const std::string& needle,
                      const fs::path& path = {}) {
    try {
      load_hm3d(path.empty() ? basis_ : path);
      ADD_FAILURE() << "accepted a scene that should be refused (" << needle << ")";
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(file), std::string::npos) << what;
      EXPECT_NE(what.find(needle), std::string::npos) << what;
    }
  }

  void write_annotation_line(const std::string& from, const std::string& to) {
    std::string text = kAnnotations;
    const size_t at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    write_file(txt_, text);
  }

  fs::path dir_, basis_, glb_, txt_;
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

TEST_F(Hm3dTest, FindsTheScene) {
  EXPECT_TRUE(is_hm3d_scene(basis_));
  EXPECT_TRUE(is_hm3d_scene(glb_));
  EXPECT_TRUE(is_hm3d_scene(dir_ / "TEEsavR23oF.glb"));
  EXPECT_FALSE(is_hm3d_scene(dir_ / "other.basis.glb"));
  EXPECT_FALSE(is_hm3d_scene(dir_ / "TEEsavR23oF.semantic.txt"));
  fs::remove(txt_);
  EXPECT_FALSE(is_hm3d_scene(basis_));
}

TEST_F(Hm3dTest, OneInstancePerAnnotatedColour) {
  const SceneData d = load_hm3d(basis_);
  EXPECT_EQ(d.name, "TEEsavR23oF");
  EXPECT_FALSE(d.closed_geometry);
  ASSERT_EQ(d.instances.size(), 6u);
  ASSERT_EQ(d.meshes.size(), 6u);
  // in id order, the towel (no faces) left out, the unannotated colour last
  const std::vector<InstanceId> ids = {1, 2, 3, 5, 6, kUnlabeled};
  for (size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(d.instances[i].id, ids[i]) << i;

  struct Expected {
    InstanceId id;
    int mpcat40;
    const char* goal;  // nullptr: not a goal
    const char* name;
    const char* raw;
    int room;
  };
  const Expected expected[] = {
      {1, mpcat40::kFloor, nullptr, "floor_0", "floor", 0},
      {2, mpcat40::kChair, "chair", "chair_0", "chair", 0},
      {3, mpcat40::kTvMonitor, "tv_monitor", "tv_0", "tv", 1},
      {5, mpcat40::kChair, "chair", "chair_1", "chair", 1},
      {6, mpcat40::kCabinet, "cabinet", "Kitchen_Cabinet_0", "Kitchen_Cabinet", 1},
      {kUnlabeled, mpcat40::kUnlabeled, nullptr, "unlabeled", "", -1}};
  for (const Expected& e : expected) {
    const Instance* inst = find(d, e.id);
    ASSERT_NE(inst, nullptr) << e.id;
    EXPECT_EQ(inst->mpcat40, e.mpcat40) << e.id;
    EXPECT_EQ(inst->goal_category, e.goal ? *goal_category_from_name(e.goal) : -1) << e.id;
    EXPECT_EQ(inst->name, e.name);
    EXPECT_EQ(inst->raw_category, e.raw);
    EXPECT_EQ(inst->room, e.room) << e.id;
    EXPECT_EQ(inst->level, 0) << e.id;
    EXPECT_EQ(mesh_of(d, e.id).triangle_count(), e.id == kUnlabeled ? 1u : 2u) << e.id;
  }
}

TEST_F(Hm3dTest, KeepsTheYUpFrameAndAppliesNodeTransforms) {
  const SceneData d = load_hm3d(glb_);
  // HM3D's glTF is y-up already: the floor stays at y = 0
  const Instance& floor = *find(d, 1);
  EXPECT_TRUE(floor.bounds.min().isApprox(Eigen::Vector3f(-2, 0, -2)))
      << floor.bounds.min().transpose();
  EXPECT_TRUE(floor.bounds.max().isApprox(Eigen::Vector3f(2, 0, 2)))
      << floor.bounds.max().transpose();
  // the second chair's node moves it 1 m along x: its corner (1, 0.9, 0.5) is at (2, 0.9, 0.5)
  const Mesh& chair = mesh_of(d, 5);
  bool found = false;
  for (const Eigen::Vector3f& p : chair.positions) {
    found = found || p.isApprox(Eigen::Vector3f(2, 0.9f, 0.5f));
  }
  EXPECT_TRUE(found);
  const Instance& c = *find(d, 5);
  EXPECT_TRUE(c.bounds.min().isApprox(Eigen::Vector3f(1.5f, 0, 0.5f)))
      << c.bounds.min().transpose();
  EXPECT_TRUE(c.bounds.max().isApprox(Eigen::Vector3f(2, 0.9f, 0.5f)))
      << c.bounds.max().transpose();
  // the annotation colours are no albedo: with only the Basis release the meshes are grey, lit
  // by the bake (server/sim/shading.h): not the flat grey of a mesh without colours
  ASSERT_EQ(chair.colors.size(), chair.positions.size());
  for (const Color3& col : chair.colors) {
    EXPECT_TRUE(col[0] == col[1] && col[1] == col[2]) << col.cast<int>().transpose();
    EXPECT_NE(col[0], kDefaultGrey);
  }
}

TEST_F(Hm3dTest, OneLevelAndARoomPerRegion) {
  const SceneData d = load_hm3d(basis_);
  ASSERT_EQ(d.levels.size(), 1u);
  EXPECT_FLOAT_EQ(d.levels[0].floor_y, 0.0f);
  EXPECT_FLOAT_EQ(d.levels[0].ceiling_y, 2.5f);
  ASSERT_EQ(d.rooms.size(), 2u);
  EXPECT_EQ(d.rooms[0].level, 0);
  EXPECT_EQ(d.rooms[0].type, "");
  // region 0 holds the floor and the first chair
  EXPECT_TRUE(d.rooms[0].bounds.min().isApprox(Eigen::Vector3f(-2, 0, -2)));
  EXPECT_TRUE(d.rooms[0].bounds.max().isApprox(Eigen::Vector3f(2, 0.9f, 2)));
}

TEST_F(Hm3dTest, ReadsByteColours) {
  write_file(glb_, glb_with_byte_colors(Color3(0xAA, 0, 0)));
  const SceneData d = load_hm3d(basis_);
  ASSERT_EQ(d.instances.size(), 1u);
  EXPECT_EQ(d.instances[0].id, 2u);
  EXPECT_EQ(d.instances[0].mpcat40, mpcat40::kChair);
}

TEST_F(Hm3dTest, SceneBuildAcceptsIt) {
  const auto scene = Scene::build(load_hm3d(basis_), {}, basis_.string());
  EXPECT_EQ(scene->instances().size(), 6u);
  EXPECT_EQ(scene->triangle_count(), 11u);
  EXPECT_EQ(scene->mpcat40_of(3), mpcat40::kTvMonitor);
  EXPECT_EQ(scene->mpcat40_of(kUnlabeled), mpcat40::kUnlabeled);
  EXPECT_GT(scene->navmesh().polygon_count(), 0);
}

TEST_F(Hm3dTest, RefusesMissingFiles) {
  fs::remove(basis_);
  expect_refused("TEEsavR23oF.basis.glb", "no such file");
  SetUp();
  fs::remove(txt_);
  expect_refused("TEEsavR23oF.semantic.txt", "no such file");
  SetUp();
  fs::remove(glb_);
  expect_refused("TEEsavR23oF.semantic.glb", "no such file");
  expect_refused("TEEsavR23oF.obj", "not an HM3D scene path", dir_ / "TEEsavR23oF.obj");
}

TEST_F(Hm3dTest, RefusesBadAnnotations) {
  write_annotation_line("HM3D Semantic Annotations", "HM3D Annotations");
  expect_refused("TEEsavR23oF.semantic.txt", "line 1: expected the header");
  write_annotation_line("3,0000cc,", "3,00G0cc,");
  expect_refused("TEEsavR23oF.semantic.txt", "line 4: colour '00G0cc' is not 6 hex digits");
  write_annotation_line("3,0000cc,", "3,0000c,");
  expect_refused("TEEsavR23oF.semantic.txt", "line 4: colour '0000c'");
  write_annotation_line("\"tv\",1", "\"tv\"");
  expect_refused("TEEsavR23oF.semantic.txt", "line 4: 3 fields, expected 4");
  write_annotation_line("\"tv\",1", "\"tv\",1,7");
  expect_refused("TEEsavR23oF.semantic.txt", "line 4: 5 fields, expected 4");
  write_annotation_line("\"tv\",1", "\"tv,1");
  expect_refused("TEEsavR23oF.semantic.txt", "line 4: unbalanced quotes");
  write_annotation_line("3,0000cc,", "x3,0000cc,");
  expect_refused("TEEsavR23oF.semantic.txt", "line 4: id 'x3' is not an integer");
  write_annotation_line("\"tv\",1", "\"tv\",one");
  expect_refused("TEEsavR23oF.semantic.txt", "line 4: region 'one' is not an integer");
  write_annotation_line("3,0000cc,", "2,0000cc,");
  expect_refused("TEEsavR23oF.semantic.txt", "line 4: id 2 was already given on line 3");
  write_annotation_line("3,0000cc,", "3,AA0000,");
  expect_refused("TEEsavR23oF.semantic.txt", "line 4: colour AA0000 was already given on line 3");
  write_annotation_line("3,0000cc,", "65535,0000cc,");
  expect_refused("TEEsavR23oF.semantic.txt", "line 4: id 65535 is outside 0..65534");
}

TEST_F(Hm3dTest, WithOnlyTheBasisReleaseItRendersTheSemanticMeshAndSaysSo) {
  const SceneData d = load_hm3d(basis_);
  EXPECT_TRUE(d.render_meshes.empty());
  ASSERT_EQ(d.notes.size(), 1u);
  EXPECT_NE(d.notes[0].find("TEEsavR23oF.basis.glb"), std::string::npos) << d.notes[0];
  EXPECT_NE(d.notes[0].find("Basis-compressed textures cannot be decoded"), std::string::npos) << d.notes[0];
}

TEST_F(Hm3dTest, ThePlainReleasesGlbIsTheRenderMeshInItsOwnFrame) {
  // a y-up floor with a 2 x 2 texture, beside the semantic files
  test::GlbPrimitive floor;
  floor.positions = {{-2, 0, -2}, {-2, 0, 2}, {2, 0, 2}, {2, 0, -2}};
  floor.uvs = {{0, 0}, {0, 1}, {1, 1}, {1, 0}};
  floor.indices = {0, 1, 2, 0, 2, 3};
  floor.image = 0;
  const std::vector<uint8_t> rgb = {255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255};
  write_file(dir_ / "TEEsavR23oF.glb", test::textured_glb({floor}, {test::png_of(2, 2, rgb)}));
  for (const fs::path& path : {basis_, dir_ / "TEEsavR23oF.glb"}) {
    const SceneData d = load_hm3d(path);
    EXPECT_TRUE(d.notes.empty());
    ASSERT_EQ(d.render_meshes.size(), 1u);
    ASSERT_EQ(d.textures.size(), 1u);
    EXPECT_EQ(d.textures[0].rgb, rgb);
    EXPECT_EQ(d.render_meshes[0].positions, floor.positions);  // not rotated
    EXPECT_EQ(d.render_meshes[0].uvs, floor.uvs);
    // the instances are still the semantic mesh's
    EXPECT_NE(find(d, 2), nullptr);
  }
}

TEST_F(Hm3dTest, RefusesAGlbAssimpCannotRead) {
  write_file(glb_, "glTF this is not a binary glTF file");
  expect_refused("TEEsavR23oF.semantic.glb", "assimp cannot read it");
  std::string bytes = glb_with_byte_colors(Color3(1, 2, 3));
  write_file(glb_, bytes.substr(0, bytes.size() - 20));  // cut inside the binary chunk
  expect_refused("TEEsavR23oF.semantic.glb", "assimp cannot read it");
}

}  // namespace
}  // namespace onav::sim
