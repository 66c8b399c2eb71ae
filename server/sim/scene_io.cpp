#include "server/sim/scene_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <nlohmann/json.hpp>

#include "common/check.h"
#include "common/file.h"
#include "common/hash.h"
#include "common/categories.h"
#include "server/sim/shading.h"

namespace onav::sim {

namespace fs = std::filesystem;

namespace {

static_assert(std::endian::native == std::endian::little, "glb buffers are little-endian");

// 2: the vertex colours are what is seen (a generated house's hold its lighting, baked:
// server/sim/shading.h); 1: they were albedo, lit by the renderer, and are baked on reading
constexpr int kFormatVersion = 2;
constexpr int kAlbedoFormatVersion = 1;
constexpr std::string_view kFormatName = "onav-scene";

// the sidecar's JSON: keys sorted (std::map), floats held as float32 so that they are written
// as the shortest decimal that reads back as the same float (and read back with strtof)
using Json = nlohmann::basic_json<std::map, std::vector, std::string, bool, std::int64_t,
                                  std::uint64_t, float>;

std::string errno_text(int err) { return std::error_code(err, std::generic_category()).message(); }

std::string mesh_name(InstanceId id) { return "instance_" + std::to_string(id); }

// ---------------------------------------------------------------------------------------------
// files

std::string read_file(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw Error(path.string() + ": cannot read (" + errno_text(errno) + ")");
  std::string bytes;
  struct stat st {};
  if (::fstat(fd, &st) == 0 && S_ISDIR(st.st_mode)) {
    ::close(fd);
    throw Error(path.string() + ": cannot read (is a directory)");
  }
  if (st.st_size > 0) bytes.reserve(static_cast<size_t>(st.st_size));
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    if (n == 0) break;
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      throw Error(path.string() + ": cannot read (" + errno_text(err) + ")");
    }
    bytes.append(buf, static_cast<size_t>(n));
  }
  ::close(fd);
  return bytes;
}

// ---------------------------------------------------------------------------------------------
// the glb container (glTF 2.0 spec, "Binary glTF Layout"): a 12-byte header, a JSON chunk and
// an optional BIN chunk

constexpr uint32_t kGlbMagic = 0x46546C67;   // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;  // "JSON"
constexpr uint32_t kChunkBin = 0x004E4942;   // "BIN\0"

uint32_t load_u32(const char* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

struct GlbChunks {
  std::string_view json;
  size_t bin_offset = 0;  // into the file's bytes
  size_t bin_size = 0;
};

// Checks the container and finds its chunks; `problem` says what is wrong when it returns false.
bool split_glb(std::string_view bytes, GlbChunks* out, std::string* problem) {
  if (bytes.size() < 12) {
    *problem = "truncated: " + std::to_string(bytes.size()) + " bytes, less than a glb header";
    return false;
  }
  if (load_u32(bytes.data()) != kGlbMagic) {
    *problem = "not a binary glTF file (no glTF magic)";
    return false;
  }
  if (load_u32(bytes.data() + 4) != 2) {
    *problem = "binary glTF version " + std::to_string(load_u32(bytes.data() + 4)) + ", not 2";
    return false;
  }
  const uint32_t length = load_u32(bytes.data() + 8);
  if (length > bytes.size()) {
    *problem = "truncated: " + std::to_string(bytes.size()) + " bytes of the " +
               std::to_string(length) + " its header declares";
    return false;
  }
  size_t at = 12;
  bool have_json = false;
  while (at + 8 <= length) {
    const uint32_t size = load_u32(bytes.data() + at);
    const uint32_t type = load_u32(bytes.data() + at + 4);
    if (size > length - at - 8) {
      *problem = "truncated: a chunk at byte " + std::to_string(at) + " runs past the end";
      return false;
    }
    if (type == kChunkJson && !have_json) {
      out->json = bytes.substr(at + 8, size);
      have_json = true;
    } else if (type == kChunkBin && out->bin_size == 0) {
      out->bin_offset = at + 8;
      out->bin_size = size;
    }
    at += 8 + size;
  }
  if (!have_json) {
    *problem = "no JSON chunk";
    return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// writing

void check_writable(const SceneData& data, const fs::path& glb) {
  const std::string at = glb.string();
  if (data.instances.size() != data.meshes.size()) {
    throw Error(at + ": cannot write " + std::to_string(data.instances.size()) +
                " instances with " + std::to_string(data.meshes.size()) + " meshes");
  }
  if (!data.render_meshes.empty()) {
    throw Error(at + ": cannot write scene " + data.name + ": onav's scene files hold no textured "
                "render mesh (load the scan from its own files instead)");
  }
  std::unordered_set<InstanceId> ids;
  for (size_t i = 0; i < data.instances.size(); ++i) {
    const Instance& inst = data.instances[i];
    const Mesh& mesh = data.meshes[i];
    const std::string what = at + ": cannot write instance " + std::to_string(inst.id);
    if (!ids.insert(inst.id).second) throw Error(what + ": its id appears twice");
    const size_t n = mesh.positions.size();
    if (n == 0 || mesh.indices.empty()) throw Error(what + ": its mesh has no triangles");
    if (mesh.indices.size() % 3 != 0) {
      throw Error(what + ": " + std::to_string(mesh.indices.size()) +
                  " indices, not a multiple of 3");
    }
    if (!mesh.normals.empty() && mesh.normals.size() != n) {
      throw Error(what + ": " + std::to_string(mesh.normals.size()) + " normals for " +
                  std::to_string(n) + " vertices");
    }
    if (!mesh.colors.empty() && mesh.colors.size() != n) {
      throw Error(what + ": " + std::to_string(mesh.colors.size()) + " colours for " +
                  std::to_string(n) + " vertices");
    }
    for (uint32_t idx : mesh.indices) {
      if (idx >= n) {
        throw Error(what + ": index " + std::to_string(idx) + " but " + std::to_string(n) +
                    " vertices");
      }
    }
    for (size_t v = 0; v < n; ++v) {
      if (!mesh.positions[v].allFinite() ||
          (!mesh.normals.empty() && !mesh.normals[v].allFinite())) {
        throw Error(what + ": vertex " + std::to_string(v) + " is not finite");
      }
    }
  }
}

aiMesh* to_ai_mesh(const Mesh& mesh, InstanceId id) {
  auto out = std::make_unique<aiMesh>();
  out->mName = aiString(mesh_name(id));
  out->mMaterialIndex = 0;
  out->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  const auto n = static_cast<unsigned>(mesh.positions.size());
  out->mNumVertices = n;
  out->mVertices = new aiVector3D[n];
  for (unsigned v = 0; v < n; ++v) {
    const Eigen::Vector3f& p = mesh.positions[v];
    out->mVertices[v] = aiVector3D(p.x(), p.y(), p.z());
  }
  if (!mesh.normals.empty()) {
    out->mNormals = new aiVector3D[n];
    for (unsigned v = 0; v < n; ++v) {
      const Eigen::Vector3f& q = mesh.normals[v];
      out->mNormals[v] = aiVector3D(q.x(), q.y(), q.z());
    }
  }
  if (!mesh.colors.empty()) {
    out->mColors[0] = new aiColor4D[n];
    for (unsigned v = 0; v < n; ++v) {
      const Color3& c = mesh.colors[v];
      out->mColors[0][v] = aiColor4D(c.x() / 255.0f, c.y() / 255.0f, c.z() / 255.0f, 1.0f);
    }
  }
  const auto nf = static_cast<unsigned>(mesh.indices.size() / 3);
  out->mNumFaces = nf;
  out->mFaces = new aiFace[nf];
  for (unsigned f = 0; f < nf; ++f) {
    out->mFaces[f].mNumIndices = 3;
    out->mFaces[f].mIndices = new unsigned[3];
    for (unsigned k = 0; k < 3; ++k) out->mFaces[f].mIndices[k] = mesh.indices[3 * f + k];
  }
  return out.release();
}

// The post-processing steps assimp's glb2 exporter forces on every scene it writes.
constexpr unsigned kEnforcedByGlbExporter =
    aiProcess_JoinIdenticalVertices | aiProcess_Triangulate | aiProcess_SortByPType;

// An empty scene that assimp's exporter takes as already joined, triangulated and sorted.
// Its glb2 exporter forces JoinIdenticalVertices, which merges coincident vertices (those of
// two touching boxes of one colour) and drops unused ones; it skips steps that were applied to
// a scene at import, so the scene is made by an import with those steps and then emptied.
// Its mFlags are cleared so that the exporter does not expand it to one vertex per corner.
std::unique_ptr<aiScene> make_export_scene(Assimp::Importer* importer) {
  static constexpr char kSeed[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  if (!importer->ReadFileFromMemory(kSeed, sizeof(kSeed) - 1, kEnforcedByGlbExporter, "obj")) {
    throw Error(std::string("assimp cannot build an export scene: ") + importer->GetErrorString());
  }
  std::unique_ptr<aiScene> scene(importer->GetOrphanedScene());
  for (unsigned i = 0; i < scene->mNumMeshes; ++i) delete scene->mMeshes[i];
  delete[] scene->mMeshes;
  scene->mMeshes = nullptr;
  scene->mNumMeshes = 0;
  for (unsigned i = 0; i < scene->mNumMaterials; ++i) delete scene->mMaterials[i];
  delete[] scene->mMaterials;
  scene->mMaterials = nullptr;
  scene->mNumMaterials = 0;
  delete scene->mRootNode;
  scene->mRootNode = nullptr;
  delete scene->mMetaData;
  scene->mMetaData = nullptr;
  scene->mFlags = 0;
  return scene;
}

// The glb's bytes for `data`, from assimp's glb2 exporter.
std::string export_glb(const SceneData& data, const fs::path& glb) {
  Assimp::Importer importer;
  std::unique_ptr<aiScene> scene = make_export_scene(&importer);

  // one default material
  scene->mNumMaterials = 1;
  scene->mMaterials = new aiMaterial*[1];
  scene->mMaterials[0] = new aiMaterial();
  const aiString material_name("default");
  scene->mMaterials[0]->AddProperty(&material_name, AI_MATKEY_NAME);

  // one mesh and one node per instance, under a root node
  const auto n = static_cast<unsigned>(data.instances.size());
  scene->mRootNode = new aiNode("scene");
  scene->mNumMeshes = n;
  scene->mMeshes = new aiMesh*[n];
  for (unsigned i = 0; i < n; ++i) scene->mMeshes[i] = nullptr;
  if (n > 0) {
    scene->mRootNode->mNumChildren = n;
    scene->mRootNode->mChildren = new aiNode*[n];
  }
  for (unsigned i = 0; i < n; ++i) {
    const InstanceId id = data.instances[i].id;
    scene->mMeshes[i] = to_ai_mesh(data.meshes[i], id);
    auto* node = new aiNode(mesh_name(id));
    node->mParent = scene->mRootNode;
    node->mNumMeshes = 1;
    node->mMeshes = new unsigned[1]{i};
    scene->mRootNode->mChildren[i] = node;
  }

  Assimp::Exporter exporter;
  const aiExportDataBlob* blob = exporter.ExportToBlob(scene.get(), "glb2");
  if (blob == nullptr) {
    throw Error(glb.string() + ": assimp cannot write it: " + exporter.GetErrorString());
  }
  if (blob->next != nullptr) {
    throw Error(glb.string() + ": assimp's glb writer produced more than one file");
  }
  return std::string(static_cast<const char*>(blob->data), blob->size);
}

// A view of an accessor's data inside the glb's BIN chunk, after checking that it is tightly
// packed and of the expected component type, element type and count.
std::span<char> accessor_bytes(const nlohmann::json& gltf, const nlohmann::json& accessor_index,
                               int component_type, std::string_view type, size_t count,
                               size_t element_size, const GlbChunks& chunks, std::string* glb) {
  const auto& accessor = gltf.at("accessors").at(accessor_index.get<size_t>());
  if (accessor.at("componentType").get<int>() != component_type ||
      accessor.at("type").get<std::string>() != type ||
      accessor.at("count").get<size_t>() != count) {
    return {};
  }
  const auto& view = gltf.at("bufferViews").at(accessor.at("bufferView").get<size_t>());
  if (view.value("byteStride", size_t{0}) != 0 &&
      view.value("byteStride", size_t{0}) != element_size) {
    return {};
  }
  const size_t offset =
      view.value("byteOffset", size_t{0}) + accessor.value("byteOffset", size_t{0});
  const size_t length = count * element_size;
  if (offset + length > chunks.bin_size) return {};
  return {glb->data() + chunks.bin_offset + offset, length};
}

// assimp's glb2 exporter normalises every normal again (x * (1 / |n|) in float), which moves
// unit normals by an ulp; the normals are written back with their exact bits. The positions
// and indices are checked to be the ones given, so that the file reads back as written.
void restore_exact_data(const SceneData& data, const fs::path& glb_path, std::string* glb) {
  auto unexpected = [&](const std::string& what) {
    throw Error(glb_path.string() + ": assimp's glb writer produced an unexpected file (" + what +
                "); refusing to write a scene that would not read back as written");
  };
  GlbChunks chunks;
  std::string problem;
  if (!split_glb(*glb, &chunks, &problem)) unexpected(problem);
  nlohmann::json gltf;
  try {
    gltf = nlohmann::json::parse(chunks.json);
  } catch (const nlohmann::json::exception& e) {
    unexpected(std::string("its JSON chunk: ") + e.what());
  }
  std::unordered_map<std::string, size_t> by_name;
  for (size_t i = 0; i < data.instances.size(); ++i) by_name[mesh_name(data.instances[i].id)] = i;
  try {
    const auto& meshes = gltf.value("meshes", nlohmann::json::array());
    if (meshes.size() != data.instances.size()) {
      unexpected(std::to_string(meshes.size()) + " meshes for " +
                 std::to_string(data.instances.size()) + " instances");
    }
    for (const auto& m : meshes) {
      const std::string name = m.value("name", "");
      const auto it = by_name.find(name);
      if (it == by_name.end()) unexpected("a mesh named '" + name + "'");
      const Mesh& mesh = data.meshes[it->second];
      if (m.at("primitives").size() != 1) unexpected("mesh " + name + " has several primitives");
      const auto& prim = m.at("primitives").at(0);
      const auto& attributes = prim.at("attributes");
      const size_t n = mesh.positions.size();

      std::span<char> pos =
          accessor_bytes(gltf, attributes.at("POSITION"), 5126, "VEC3", n, 12, chunks, glb);
      if (pos.empty() || std::memcmp(pos.data(), mesh.positions.data(), pos.size()) != 0) {
        unexpected("mesh " + name + " has other positions");
      }
      std::span<char> idx = accessor_bytes(gltf, prim.at("indices"), 5125, "SCALAR",
                                           mesh.indices.size(), 4, chunks, glb);
      if (idx.empty() || std::memcmp(idx.data(), mesh.indices.data(), idx.size()) != 0) {
        unexpected("mesh " + name + " has other indices");
      }
      if (!mesh.normals.empty()) {
        std::span<char> nrm =
            accessor_bytes(gltf, attributes.at("NORMAL"), 5126, "VEC3", n, 12, chunks, glb);
        if (nrm.empty()) unexpected("mesh " + name + " has other normals");
        std::memcpy(nrm.data(), mesh.normals.data(), nrm.size());
      }
      if (!mesh.colors.empty() && !attributes.contains("COLOR_0")) {
        unexpected("mesh " + name + " has no colours");
      }
    }
  } catch (const nlohmann::json::exception& e) {
    unexpected(e.what());
  }
}

// JSON has no infinities or NaNs (nlohmann writes them as null)
void check_finite(const SceneData& data, const fs::path& sidecar) {
  auto finite = [](const Eigen::AlignedBox3f& b) {
    return b.min().allFinite() && b.max().allFinite();
  };
  const std::string what = sidecar.string() + ": cannot write ";
  for (const Instance& inst : data.instances) {
    if (!finite(inst.bounds)) {
      throw Error(what + "instance " + std::to_string(inst.id) + ": its bounds are not finite");
    }
  }
  for (size_t l = 0; l < data.levels.size(); ++l) {
    const Level& level = data.levels[l];
    if (!std::isfinite(level.floor_y) || !std::isfinite(level.ceiling_y) || !finite(level.bounds)) {
      throw Error(what + "level " + std::to_string(l) + ": its heights or bounds are not finite");
    }
  }
  for (size_t r = 0; r < data.rooms.size(); ++r) {
    if (!finite(data.rooms[r].bounds)) {
      throw Error(what + "room " + std::to_string(r) + ": its bounds are not finite");
    }
  }
}

// a box as {"min": [x, y, z], "max": [x, y, z]}; null for Eigen's empty box (what a box is
// before anything extends it)
Json box_json(const Eigen::AlignedBox3f& box) {
  const Eigen::AlignedBox3f empty;
  if (box.min() == empty.min() && box.max() == empty.max()) return Json(nullptr);
  return Json{{"min", {box.min().x(), box.min().y(), box.min().z()}},
              {"max", {box.max().x(), box.max().y(), box.max().z()}}};
}

std::string sidecar_json(const SceneData& data, const std::string& glb_bytes,
                         const fs::path& sidecar) {
  Json root;
  root["format"] = kFormatName;
  root["format_version"] = kFormatVersion;
  root["name"] = data.name;
  root["closed_geometry"] = data.closed_geometry;
  root["glb_bytes"] = glb_bytes.size();
  // FNV-1a 64 of the glb ties the sidecar to the glb written with it
  root["glb_fnv1a64"] = hex64(fnv1a64(glb_bytes));
  Json instances = Json::array();
  for (size_t i = 0; i < data.instances.size(); ++i) {
    const Instance& inst = data.instances[i];
    const Mesh& mesh = data.meshes[i];
    instances.push_back(
        Json{{"id", inst.id},
             {"mesh", mesh_name(inst.id)},
             {"mpcat40", inst.mpcat40},
             {"mpcat40_name", std::string(mpcat40_name(inst.mpcat40))},
             {"goal_category", inst.goal_category},
             {"goal_category_name", std::string(goal_category_name(inst.goal_category))},
             {"name", inst.name},
             {"raw_category", inst.raw_category},
             {"level", inst.level},
             {"room", inst.room},
             {"bounds", box_json(inst.bounds)},
             {"vertices", mesh.positions.size()},
             {"triangles", mesh.triangle_count()}});
  }
  root["instances"] = std::move(instances);
  Json levels = Json::array();
  for (const Level& level : data.levels) {
    levels.push_back(Json{{"floor_y", level.floor_y},
                          {"ceiling_y", level.ceiling_y},
                          {"bounds", box_json(level.bounds)}});
  }
  root["levels"] = std::move(levels);
  Json rooms = Json::array();
  for (const Room& room : data.rooms) {
    rooms.push_back(
        Json{{"type", room.type}, {"level", room.level}, {"bounds", box_json(room.bounds)}});
  }
  root["rooms"] = std::move(rooms);

  std::string text;
  try {
    text = root.dump(1);
  } catch (const nlohmann::json::exception& e) {
    throw Error(sidecar.string() + ": cannot write: " + e.what());  // invalid UTF-8
  }
  return text + "\n";
}

// ---------------------------------------------------------------------------------------------
// reading the sidecar: every field checked, errors naming the file and the field

class SidecarReader {
 public:
  explicit SidecarReader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& at, const std::string& what) const {
    throw Error(file_ + ": " + at + " " + what);
  }

  const Json& field(const Json& obj, const std::string& at, const char* key) const {
    if (!obj.is_object()) fail(at, "is not an object");
    const auto it = obj.find(key);
    if (it == obj.end()) fail(at.empty() ? key : at + "." + key, "is missing");
    return *it;
  }
  static std::string join(const std::string& at, const char* key) {
    return at.empty() ? key : at + "." + key;
  }

  int64_t integer(const Json& obj, const std::string& at, const char* key, int64_t lo,
                  int64_t hi) const {
    const Json& v = field(obj, at, key);
    int64_t x = 0;
    if (v.is_number_unsigned()) {
      const auto u = v.get<uint64_t>();
      if (u > static_cast<uint64_t>(hi)) fail(join(at, key), "is out of range");
      x = static_cast<int64_t>(u);
    } else if (v.is_number_integer()) {
      x = v.get<int64_t>();
    } else {
      fail(join(at, key), "is not an integer");
    }
    if (x < lo || x > hi) fail(join(at, key), "is " + std::to_string(x) + ", out of range");
    return x;
  }
  float number(const Json& v, const std::string& at) const {
    if (v.is_number_float()) return v.get<float>();
    if (v.is_number_integer()) return static_cast<float>(v.get<int64_t>());
    fail(at, "is not a number");
  }
  float number(const Json& obj, const std::string& at, const char* key) const {
    return number(field(obj, at, key), join(at, key));
  }
  std::string string(const Json& obj, const std::string& at, const char* key) const {
    const Json& v = field(obj, at, key);
    if (!v.is_string()) fail(join(at, key), "is not a string");
    return v.get<std::string>();
  }
  bool boolean(const Json& obj, const std::string& at, const char* key) const {
    const Json& v = field(obj, at, key);
    if (!v.is_boolean()) fail(join(at, key), "is not true or false");
    return v.get<bool>();
  }
  const Json& array(const Json& obj, const std::string& at, const char* key) const {
    const Json& v = field(obj, at, key);
    if (!v.is_array()) fail(join(at, key), "is not an array");
    return v;
  }
  Eigen::Vector3f vec3(const Json& obj, const std::string& at, const char* key) const {
    const Json& v = field(obj, at, key);
    if (!v.is_array() || v.size() != 3) fail(join(at, key), "is not an array of 3 numbers");
    const std::string here = join(at, key);
    return {number(v[0], here + "[0]"), number(v[1], here + "[1]"), number(v[2], here + "[2]")};
  }
  Eigen::AlignedBox3f box(const Json& obj, const std::string& at, const char* key) const {
    const Json& v = field(obj, at, key);
    const std::string here = join(at, key);
    Eigen::AlignedBox3f b;  // empty
    if (v.is_null()) return b;
    b.min() = vec3(v, here, "min");
    b.max() = vec3(v, here, "max");
    return b;
  }

 private:
  std::string file_;
};

struct Sidecar {
  SceneData data;  // everything but the meshes
  std::vector<size_t> vertices, triangles;
  uint64_t glb_bytes = 0;
  std::string glb_fnv1a64;
  bool albedo = false;  // format 1: colours to bake
};

Sidecar parse_sidecar(const std::string& text, const fs::path& path) {
  const std::string file = path.string();
  Json root;
  try {
    root = Json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(file + ": not JSON (" + e.what() + ")");
  }
  const SidecarReader r(file);
  if (!root.is_object()) throw Error(file + ": not an onav scene sidecar (not a JSON object)");
  if (r.string(root, "", "format") != kFormatName) {
    throw Error(file + ": not an onav scene sidecar (format is not \"onav-scene\")");
  }
  const int64_t version = r.integer(root, "", "format_version", INT32_MIN, INT32_MAX);
  if (version != kFormatVersion && version != kAlbedoFormatVersion) {
    throw Error(file + ": format_version " + std::to_string(version) + ", but this onav reads " +
                std::to_string(kAlbedoFormatVersion) + " and " + std::to_string(kFormatVersion));
  }

  Sidecar out;
  out.albedo = version == kAlbedoFormatVersion;
  SceneData& d = out.data;
  d.name = r.string(root, "", "name");
  d.closed_geometry = r.boolean(root, "", "closed_geometry");
  out.glb_bytes = static_cast<uint64_t>(r.integer(root, "", "glb_bytes", 0, INT64_MAX));
  out.glb_fnv1a64 = r.string(root, "", "glb_fnv1a64");

  const Json& instances = r.array(root, "", "instances");
  for (size_t i = 0; i < instances.size(); ++i) {
    const Json& o = instances[i];
    const std::string at = "instances[" + std::to_string(i) + "]";
    Instance inst;
    inst.id = static_cast<InstanceId>(r.integer(o, at, "id", 0, UINT32_MAX));
    if (r.string(o, at, "mesh") != mesh_name(inst.id)) {
      r.fail(at + ".mesh", "is not \"" + mesh_name(inst.id) + "\"");
    }
    inst.mpcat40 = static_cast<int>(r.integer(o, at, "mpcat40", INT32_MIN, INT32_MAX));
    if (r.string(o, at, "mpcat40_name") != mpcat40_name(inst.mpcat40)) {
      r.fail(at + ".mpcat40_name",
             "does not name mpcat40 category " + std::to_string(inst.mpcat40));
    }
    inst.goal_category = static_cast<int>(r.integer(o, at, "goal_category", INT32_MIN, INT32_MAX));
    if (r.string(o, at, "goal_category_name") != goal_category_name(inst.goal_category)) {
      r.fail(at + ".goal_category_name",
             "does not name goal category " + std::to_string(inst.goal_category));
    }
    inst.name = r.string(o, at, "name");
    inst.raw_category = r.string(o, at, "raw_category");
    inst.level = static_cast<int>(r.integer(o, at, "level", INT32_MIN, INT32_MAX));
    inst.room = static_cast<int>(r.integer(o, at, "room", INT32_MIN, INT32_MAX));
    inst.bounds = r.box(o, at, "bounds");
    out.vertices.push_back(static_cast<size_t>(r.integer(o, at, "vertices", 0, INT64_MAX)));
    out.triangles.push_back(static_cast<size_t>(r.integer(o, at, "triangles", 0, INT64_MAX)));
    d.instances.push_back(std::move(inst));
  }
  const Json& levels = r.array(root, "", "levels");
  for (size_t i = 0; i < levels.size(); ++i) {
    const std::string at = "levels[" + std::to_string(i) + "]";
    Level level;
    level.floor_y = r.number(levels[i], at, "floor_y");
    level.ceiling_y = r.number(levels[i], at, "ceiling_y");
    level.bounds = r.box(levels[i], at, "bounds");
    d.levels.push_back(level);
  }
  const Json& rooms = r.array(root, "", "rooms");
  for (size_t i = 0; i < rooms.size(); ++i) {
    const std::string at = "rooms[" + std::to_string(i) + "]";
    Room room;
    room.type = r.string(rooms[i], at, "type");
    room.level = static_cast<int>(r.integer(rooms[i], at, "level", INT32_MIN, INT32_MAX));
    room.bounds = r.box(rooms[i], at, "bounds");
    d.rooms.push_back(std::move(room));
  }
  return out;
}

// An instance's mesh from assimp's import of the glb.
Mesh from_ai_mesh(const aiMesh& m, const std::string& glb) {
  const std::string what = glb + ": mesh " + m.mName.C_Str();
  Mesh mesh;
  const unsigned n = m.mNumVertices;
  if (m.mVertices == nullptr || n == 0) throw Error(what + " has no vertices");
  mesh.positions.resize(n);
  for (unsigned v = 0; v < n; ++v) {
    mesh.positions[v] = Eigen::Vector3f(m.mVertices[v].x, m.mVertices[v].y, m.mVertices[v].z);
  }
  if (m.mNormals != nullptr) {
    mesh.normals.resize(n);
    for (unsigned v = 0; v < n; ++v) {
      mesh.normals[v] = Eigen::Vector3f(m.mNormals[v].x, m.mNormals[v].y, m.mNormals[v].z);
    }
  }
  if (m.mColors[0] != nullptr) {
    // glTF colours come back as floats in 0..1 (c / 255 as written): round back to 0..255
    mesh.colors.resize(n);
    for (unsigned v = 0; v < n; ++v) {
      const aiColor4D& c = m.mColors[0][v];
      uint8_t rgb[3];
      const float channels[3] = {c.r, c.g, c.b};
      for (int k = 0; k < 3; ++k) {
        const float x = channels[k] * 255.0f;
        if (!(x >= -0.5f && x < 255.5f)) {
          throw Error(what + ": vertex " + std::to_string(v) + " has a colour outside 0..1");
        }
        rgb[k] = static_cast<uint8_t>(std::lround(x));
      }
      mesh.colors[v] = Color3(rgb[0], rgb[1], rgb[2]);
    }
  }
  mesh.indices.reserve(3 * static_cast<size_t>(m.mNumFaces));
  for (unsigned f = 0; f < m.mNumFaces; ++f) {
    const aiFace& face = m.mFaces[f];
    if (face.mNumIndices != 3) {
      throw Error(what + ": face " + std::to_string(f) + " has " +
                  std::to_string(face.mNumIndices) + " corners, not 3");
    }
    for (unsigned k = 0; k < 3; ++k) {
      if (face.mIndices[k] >= n) {
        throw Error(what + ": face " + std::to_string(f) + " uses vertex " +
                    std::to_string(face.mIndices[k]) + " of " + std::to_string(n));
      }
      mesh.indices.push_back(face.mIndices[k]);
    }
  }
  return mesh;
}

}  // namespace

fs::path sidecar_path(const fs::path& glb) {
  fs::path p = glb;
  p.replace_extension(".semantic.json");
  return p;
}

bool is_onav_scene(const fs::path& glb) {
  std::error_code ec;
  return fs::is_regular_file(sidecar_path(glb), ec);
}

void write_scene(const SceneData& data, const fs::path& glb) {
  const fs::path sidecar = sidecar_path(glb);
  check_writable(data, glb);
  check_finite(data, sidecar);
  std::string glb_bytes = export_glb(data, glb);
  restore_exact_data(data, glb, &glb_bytes);
  const std::string json = sidecar_json(data, glb_bytes, sidecar);
  // the glb first: a crash between the renames leaves a pair whose checksum disagrees, which
  // read_scene refuses, never a scene made of two different writes
  write_file_atomically(glb, glb_bytes);
  write_file_atomically(sidecar, json);
}

SceneData read_scene(const fs::path& glb) {
  const fs::path sidecar = sidecar_path(glb);
  const std::string glb_name = glb.string();
  const std::string glb_bytes = read_file(glb);
  Sidecar table = parse_sidecar(read_file(sidecar), sidecar);

  // the container first (for a precise message on truncation), then the pair's checksum
  GlbChunks chunks;
  std::string problem;
  if (!split_glb(glb_bytes, &chunks, &problem)) throw Error(glb_name + ": " + problem);
  if (glb_bytes.size() != table.glb_bytes || hex64(fnv1a64(glb_bytes)) != table.glb_fnv1a64) {
    throw Error(glb_name + ": does not belong to " + sidecar.string() + " (" +
                std::to_string(glb_bytes.size()) + " bytes with checksum " +
                hex64(fnv1a64(glb_bytes)) + ", the sidecar records " +
                std::to_string(table.glb_bytes) + " bytes with checksum " + table.glb_fnv1a64 +
                "): it was changed or comes from another write");
  }

  // geometry through assimp, no post-processing: vertices stay as they were written
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFileFromMemory(glb_bytes.data(), glb_bytes.size(), 0, "glb");
  if (scene == nullptr) {
    throw Error(glb_name + ": assimp cannot read it: " + importer.GetErrorString());
  }
  std::unordered_map<std::string, const aiMesh*> meshes;
  for (unsigned i = 0; i < scene->mNumMeshes; ++i) {
    const aiMesh* m = scene->mMeshes[i];
    if (!meshes.emplace(m->mName.C_Str(), m).second) {
      throw Error(glb_name + ": two meshes are named '" + m->mName.C_Str() + "'");
    }
  }

  // meshes matched to the table by name, both ways
  SceneData data = std::move(table.data);
  std::unordered_set<std::string> used;
  for (size_t i = 0; i < data.instances.size(); ++i) {
    const Instance& inst = data.instances[i];
    const std::string name = mesh_name(inst.id);
    const auto it = meshes.find(name);
    if (it == meshes.end()) {
      throw Error(glb_name + ": no mesh '" + name + "' for instance " + std::to_string(inst.id) +
                  " of " + sidecar.string());
    }
    if (!used.insert(name).second) {
      throw Error(sidecar.string() + ": instance " + std::to_string(inst.id) + " appears twice");
    }
    Mesh mesh = from_ai_mesh(*it->second, glb_name);
    if (mesh.positions.size() != table.vertices[i] || mesh.triangle_count() != table.triangles[i]) {
      throw Error(glb_name + ": mesh '" + name + "' has " + std::to_string(mesh.positions.size()) +
                  " vertices and " + std::to_string(mesh.triangle_count()) + " triangles, " +
                  sidecar.string() + " says " + std::to_string(table.vertices[i]) + " and " +
                  std::to_string(table.triangles[i]));
    }
    data.meshes.push_back(std::move(mesh));
  }
  for (unsigned i = 0; i < scene->mNumMeshes; ++i) {
    const std::string name = scene->mMeshes[i]->mName.C_Str();
    if (used.count(name) == 0) {
      throw Error(glb_name + ": mesh '" + name + "' has no instance in " + sidecar.string());
    }
  }
  if (table.albedo) bake_shading(&data);  // as a generated house of this onav holds them
  return data;
}

}  // namespace onav::sim
