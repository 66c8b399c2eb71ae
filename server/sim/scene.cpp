#include "server/sim/scene.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "common/check.h"
#include "common/categories.h"
#include "server/sim/navmesh.h"

namespace onav::sim {

namespace {

// ids below this get an O(1) category lookup; MP3D ids are <= 65535, HM3D's a few thousand
constexpr InstanceId kDenseIdLimit = 1u << 20;

std::string where(const std::string& source, const std::string& scene) {
  return source.empty() ? "scene " + scene : source;
}

// the checks every indexed mesh passes: whole triangles, per-vertex colours when any, indices
// in range, finite positions
void validate_geometry(const std::string& what, const std::vector<Eigen::Vector3f>& positions,
                       const std::vector<uint32_t>& indices, const std::vector<Color3>& colors) {
  if (indices.size() % 3 != 0) {
    throw Error(what + ": " + std::to_string(indices.size()) + " indices, not a multiple of 3");
  }
  const size_t n = positions.size();
  if (!colors.empty() && colors.size() != n) {
    throw Error(what + ": " + std::to_string(colors.size()) + " colours for " + std::to_string(n) +
                " vertices");
  }
  for (size_t k = 0; k < indices.size(); ++k) {
    if (indices[k] >= n) {
      throw Error(what + ": mesh has " + std::to_string(n) + " vertices but index " +
                  std::to_string(indices[k]) + " (at " + std::to_string(k) + ")");
    }
  }
  for (size_t v = 0; v < n; ++v) {
    if (!positions[v].allFinite()) throw Error(what + ": vertex " + std::to_string(v) + " is not finite");
  }
}

void validate(const SceneData& data, const std::string& source) {
  const std::string at = where(source, data.name);
  if (data.instances.size() != data.meshes.size()) {
    throw Error(at + ": " + std::to_string(data.instances.size()) + " instances but " +
                std::to_string(data.meshes.size()) + " meshes");
  }
  std::unordered_set<InstanceId> seen;
  for (size_t i = 0; i < data.instances.size(); ++i) {
    const Instance& inst = data.instances[i];
    const Mesh& mesh = data.meshes[i];
    const std::string what = at + ": instance " + std::to_string(inst.id) +
                             (inst.name.empty() ? "" : " (" + inst.name + ")");
    if (inst.id == kNoInstance) throw Error(what + " uses the reserved id kNoInstance");
    if (!seen.insert(inst.id).second) throw Error(what + " appears twice");
    if (inst.mpcat40 < 0 || inst.mpcat40 >= kNumMpcat40) {
      throw Error(what + " has mpcat40 category " + std::to_string(inst.mpcat40) +
                  ", outside 0.." + std::to_string(kNumMpcat40 - 1));
    }
    if (inst.level >= static_cast<int>(data.levels.size())) {
      throw Error(what + " is on level " + std::to_string(inst.level) + " but the scene has " +
                  std::to_string(data.levels.size()));
    }
    if (inst.room >= static_cast<int>(data.rooms.size())) {
      throw Error(what + " is in room " + std::to_string(inst.room) + " but the scene has " +
                  std::to_string(data.rooms.size()));
    }
    const size_t n = mesh.positions.size();
    if (!mesh.normals.empty() && mesh.normals.size() != n) {
      throw Error(what + ": " + std::to_string(mesh.normals.size()) + " normals for " +
                  std::to_string(n) + " vertices");
    }
    validate_geometry(what, mesh.positions, mesh.indices, mesh.colors);
  }
  for (size_t t = 0; t < data.textures.size(); ++t) {
    const Texture& tex = data.textures[t];
    if (tex.width <= 0 || tex.height <= 0 ||
        tex.rgb.size() != 3 * static_cast<size_t>(tex.width) * static_cast<size_t>(tex.height)) {
      throw Error(at + ": texture " + std::to_string(t) + " is " + std::to_string(tex.width) +
                  "x" + std::to_string(tex.height) + " but holds " + std::to_string(tex.rgb.size()) +
                  " bytes of RGB");
    }
  }
  for (size_t r = 0; r < data.render_meshes.size(); ++r) {
    const TexturedMesh& mesh = data.render_meshes[r];
    const std::string what = at + ": render mesh " + std::to_string(r);
    const size_t n = mesh.positions.size();
    if (mesh.texture < -1 || mesh.texture >= static_cast<int>(data.textures.size())) {
      throw Error(what + " names texture " + std::to_string(mesh.texture) + " but the scene has " +
                  std::to_string(data.textures.size()));
    }
    if (mesh.texture >= 0 && mesh.uvs.size() != n) {
      throw Error(what + ": " + std::to_string(mesh.uvs.size()) + " texture coordinates for " +
                  std::to_string(n) + " vertices");
    }
    validate_geometry(what, mesh.positions, mesh.indices, mesh.colors);
  }
  for (size_t r = 0; r < data.rooms.size(); ++r) {
    if (data.rooms[r].level < 0 || data.rooms[r].level >= static_cast<int>(data.levels.size())) {
      throw Error(at + ": room " + std::to_string(r) + " is on level " +
                  std::to_string(data.rooms[r].level) + " but the scene has " +
                  std::to_string(data.levels.size()));
    }
  }
}

}  // namespace

std::shared_ptr<const Scene> Scene::build(SceneData data, const NavMeshParams& params,
                                          const std::string& source) {
  validate(data, source);
  std::shared_ptr<Scene> scene(new Scene());
  scene->navmesh_params_ = params;

  // bounds of every instance and of the scene; the triangle soup for physics and navmesh:
  // the render meshes' where there are any (habitat built its navmesh from the render mesh)
  auto add_to_soup = [&](const std::vector<Eigen::Vector3f>& positions,
                         const std::vector<uint32_t>& indices) {
    const auto base = static_cast<uint32_t>(scene->all_positions_.size());
    scene->all_positions_.insert(scene->all_positions_.end(), positions.begin(), positions.end());
    for (uint32_t idx : indices) scene->all_indices_.push_back(base + idx);
  };
  for (size_t i = 0; i < data.meshes.size(); ++i) {
    const Mesh& m = data.meshes[i];
    Eigen::AlignedBox3f box;
    for (const Eigen::Vector3f& p : m.positions) box.extend(p);
    data.instances[i].bounds = box;
    if (!box.isEmpty()) scene->bounds_.extend(box);
    if (data.render_meshes.empty()) add_to_soup(m.positions, m.indices);
    scene->triangle_count_ += m.triangle_count();
  }
  for (const TexturedMesh& m : data.render_meshes) {
    for (const Eigen::Vector3f& p : m.positions) scene->bounds_.extend(p);
    add_to_soup(m.positions, m.indices);
  }

  // goal categories follow from mpcat40; dense id -> category table
  InstanceId max_dense = 0;
  for (Instance& inst : data.instances) {
    inst.goal_category = goal_category_of_mpcat40(inst.mpcat40);
    if (inst.id < kDenseIdLimit) max_dense = std::max(max_dense, inst.id + 1);
  }
  scene->mpcat40_by_id_.assign(max_dense, mpcat40::kVoid);
  for (const Instance& inst : data.instances) {
    if (inst.id < kDenseIdLimit) scene->mpcat40_by_id_[inst.id] = inst.mpcat40;
  }

  if (scene->all_indices_.empty()) {
    throw Error(where(source, data.name) + ": the scene has no triangles");
  }
  scene->navmesh_ = NavMesh::build(scene->all_positions_, scene->all_indices_, params);
  scene->data_ = std::move(data);
  scene->bytes_ = scene->count_bytes();
  return scene;
}

Scene::~Scene() = default;

size_t Scene::count_bytes() const {
  auto bytes_of = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
  size_t n = sizeof(Scene) + navmesh_->bytes() + bytes_of(data_.name);
  for (const Mesh& m : data_.meshes) {
    n += sizeof(Mesh) + bytes_of(m.positions) + bytes_of(m.normals) + bytes_of(m.colors) +
         bytes_of(m.indices);
  }
  for (const Instance& inst : data_.instances) {
    n += sizeof(Instance) + bytes_of(inst.name) + bytes_of(inst.raw_category);
  }
  for (const TexturedMesh& m : data_.render_meshes) {
    n += sizeof(TexturedMesh) + bytes_of(m.positions) + bytes_of(m.uvs) + bytes_of(m.colors) +
         bytes_of(m.indices);
  }
  for (const Texture& t : data_.textures) n += sizeof(Texture) + bytes_of(t.rgb);
  for (const Room& r : data_.rooms) n += sizeof(Room) + bytes_of(r.type);
  n += bytes_of(data_.levels) + bytes_of(mpcat40_by_id_) + bytes_of(all_positions_) +
       bytes_of(all_indices_);
  return n;
}

const Instance* Scene::find(InstanceId id) const {
  for (const Instance& inst : data_.instances) {
    if (inst.id == id) return &inst;
  }
  return nullptr;
}

int Scene::mpcat40_of(InstanceId id) const {
  if (id < mpcat40_by_id_.size()) return mpcat40_by_id_[id];
  if (id == kNoInstance) return mpcat40::kVoid;
  const Instance* inst = find(id);
  return inst ? inst->mpcat40 : mpcat40::kVoid;
}

int Scene::level_at(float y) const {
  int best = 0;
  float best_floor = -std::numeric_limits<float>::infinity();
  for (size_t l = 0; l < data_.levels.size(); ++l) {
    const float f = data_.levels[l].floor_y;
    if (f <= y + 0.5f && f > best_floor) {
      best_floor = f;
      best = static_cast<int>(l);
    }
  }
  return best;
}

}  // namespace onav::sim
