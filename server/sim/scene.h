// The immutable model of one indoor scene (DESIGN.md, "The model of the world"): indexed
// meshes per object instance, the instance table, floor levels, rooms and the navmesh.
// A Scene never changes after Scene::build; share it between threads and environments freely.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "server/sim/navmesh_params.h"

namespace onav::sim {

class NavMesh;

// An object instance's id: the dataset's object id for real scenes (MP3D, HM3D), a running
// index for generated ones. Episode files name goal objects by it (`object_id`).
using InstanceId = uint32_t;
// What an id image holds where no geometry was hit.
inline constexpr InstanceId kNoInstance = std::numeric_limits<InstanceId>::max();

using Color3 = Eigen::Matrix<uint8_t, 3, 1>;  // sRGB, 0..255
// The colour of a mesh without colours (Mesh::colors empty), each channel.
inline constexpr uint8_t kDefaultGrey = 160;

// An indexed triangle mesh in the world frame (y up, metres).
struct Mesh {
  std::vector<Eigen::Vector3f> positions;  // (nvert) world frame, metres
  std::vector<Eigen::Vector3f> normals;    // (nvert) unit vectors, or empty
  std::vector<Color3> colors;              // (nvert) what is seen (drawn unlit), or empty (then grey)
  std::vector<uint32_t> indices;           // (3 * ntri) counter-clockwise seen from outside

  size_t triangle_count() const { return indices.size() / 3; }
};

// An image a render mesh samples: 8-bit sRGB, rows top to bottom (as decoded from the file).
struct Texture {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;                // (height x width x 3)
};

// Geometry that is only seen: a scan's render mesh (MP3D's and HM3D's `<id>.glb`), drawn unlit
// for colour and depth while the instance meshes give the ids. Each vertex takes its colour
// from the texture at its uv (glTF's convention: (0, 0) the image's top left corner), or from
// `colors` without a texture (grey without either).
struct TexturedMesh {
  std::vector<Eigen::Vector3f> positions;  // (nvert) world frame, metres
  std::vector<Eigen::Vector2f> uvs;        // (nvert) with a texture, else empty
  std::vector<Color3> colors;              // (nvert) or empty
  std::vector<uint32_t> indices;           // (3 * ntri)
  int texture = -1;                        // into SceneData::textures, -1 for none
};

// One row of the instance table.
struct Instance {
  InstanceId id = 0;                  // see InstanceId
  int mpcat40 = 0;                    // mpcat40 category (0 void .. 41 unlabeled)
  int goal_category = -1;             // 0..20 when mpcat40 is a goal category, else -1
  std::string name;                   // object name ("0_9_230" in MP3D, "chair_3" generated)
  std::string raw_category;           // the source's own category label ("armchair")
  Eigen::AlignedBox3f bounds;         // world frame, metres; of the instance's mesh
  int level = -1;                     // index into Scene::levels(), -1 when unknown
  int room = -1;                      // index into Scene::rooms(), -1 when unknown
};

// A storey: the height of its floor and of its ceiling (world y, metres).
struct Level {
  float floor_y = 0;
  float ceiling_y = 0;
  Eigen::AlignedBox3f bounds;         // world frame
};

// A room (a region in MP3D's terms).
struct Room {
  std::string type;                   // "bedroom", "bathroom", "kitchen", ...
  int level = 0;                      // index into levels
  Eigen::AlignedBox3f bounds;         // world frame
};

// Everything a loader or the generator produces; Scene::build validates it and adds the
// navmesh. meshes[i] belongs to instances[i].
struct SceneData {
  std::string name;                   // scene id, e.g. "onav-house-0007" or "x8F5xyUWy9e"
  std::vector<Instance> instances;
  std::vector<Mesh> meshes;
  std::vector<Level> levels;
  std::vector<Room> rooms;
  // Closed, consistently wound geometry (generated houses) may be drawn with back faces
  // culled; scans (MP3D, HM3D) have open, mixed-winding surfaces and are drawn double-sided.
  bool closed_geometry = false;
  // A scan's render mesh and its textures (empty for generated houses). When present, colour
  // and depth are drawn from it, unlit, as habitat drew them; ids and categories from the
  // instance meshes; the navmesh and the body are built from it.
  std::vector<TexturedMesh> render_meshes;
  std::vector<Texture> textures;
  // What the loader could not do, one line each (a texture format it cannot decode), for
  // whoever loads the scene to log.
  std::vector<std::string> notes;
};

class Scene {
 public:
  // Validates `data` (ids unique and not kNoInstance, one mesh per instance, indices in
  // range, finite positions, categories in range), fills every instance's bounds from its
  // mesh and builds the navmesh over all of the geometry. `source` names the data in error
  // messages (a file path). Throws onav::Error naming the source and the defect.
  static std::shared_ptr<const Scene> build(SceneData data, const NavMeshParams& params = {},
                                            const std::string& source = "");
  ~Scene();
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  const std::string& name() const { return data_.name; }
  const SceneData& data() const { return data_; }
  std::span<const Instance> instances() const { return data_.instances; }
  const Mesh& mesh(size_t index) const { return data_.meshes[index]; }
  std::span<const Level> levels() const { return data_.levels; }
  std::span<const Room> rooms() const { return data_.rooms; }
  const Eigen::AlignedBox3f& bounds() const { return bounds_; }
  size_t triangle_count() const { return triangle_count_; }

  // The instance with this id, or nullptr.
  const Instance* find(InstanceId id) const;
  // The mpcat40 category of an id; 0 (void) for kNoInstance and unknown ids. O(1).
  int mpcat40_of(InstanceId id) const;
  // The level whose floor is the highest one at or below `y` + 0.5 m; 0 when there are none.
  int level_at(float y) const;

  // The scene's whole geometry as one triangle soup (for physics and the navmesh): the render
  // meshes' where there are any, else the instance meshes'.
  const std::vector<Eigen::Vector3f>& all_positions() const { return all_positions_; }
  const std::vector<uint32_t>& all_indices() const { return all_indices_; }

  const NavMesh& navmesh() const { return *navmesh_; }
  // The memory the scene holds (meshes, tables, the triangle soup, the navmesh), bytes; what
  // the scene cache bounds.
  size_t bytes() const { return bytes_; }
  const NavMeshParams& navmesh_params() const { return navmesh_params_; }

 private:
  Scene() = default;
  size_t count_bytes() const;

  SceneData data_;
  Eigen::AlignedBox3f bounds_;
  size_t triangle_count_ = 0;
  std::vector<int> mpcat40_by_id_;             // dense, for ids < 1 << 20
  std::vector<Eigen::Vector3f> all_positions_;
  std::vector<uint32_t> all_indices_;
  NavMeshParams navmesh_params_;
  std::unique_ptr<const NavMesh> navmesh_;
  size_t bytes_ = 0;
};

}  // namespace onav::sim
