// Matterport3D scenes as habitat used them (spec/CHALLENGE.md, "Scene formats"):
//   <id>.glb            the render mesh (z-up)
//   <id>.house          ASCII 1.1 annotations: levels (L), regions (R), categories (C),
//                       objects (O), ...
//   <id>_semantic.ply   binary little-endian mesh with vertex x,y,z + rgb and a per-face
//                       int object_id
// onav builds the instances from the semantic mesh (the render mesh's geometry with vertex
// colours), one instance per object id, categories from the .house file, rotated to y-up
// ((x, y, z) -> (x, z, -y)).
//  - The .glb is the render mesh (render_mesh.h: its textures, unlit, give colour and depth;
//    its geometry the navmesh), z-up too and rotated the same way; the semantic mesh gives
//    the instances, their ids and categories.
//  - An instance per object id that owns faces (objects without faces have none), its id the
//    object index, its mpcat40 category the one its C record names (unlabeled when it has
//    none), raw_category that record's name ('#' read as a space), its name habitat's
//    "<level>_<region>_<object>" ("0_9_230"; "_<region>_<object>" off any level,
//    "_<object>" in no region), level and room from its region.
//  - Faces of object id -1 or of an id the .house does not list form one instance with id
//    65535 (what habitat's 16-bit id images showed for -1), mpcat40 unlabeled, named
//    "unlabeled"; .house object indices must therefore be below 65535.
//  - Levels from L records (floor_y and ceiling_y the bottom and top of the box), rooms from
//    the R records on a level (type from the region label, 'a' bathroom, 'b' bedroom, ...).
//  - The ply header is parsed generically (extra vertex and face properties are skipped);
//    faces with more than 3 corners are fanned into triangles; normals are kept when present.
#pragma once

#include <filesystem>

#include "server/sim/scene.h"

namespace onav::sim {

// `glb` is the scene's .glb path (what an episode's scene_id names); the .house and
// _semantic.ply files beside it are read. Throws onav::Error naming the file and the defect
// (with the .house line, or the ply face or record) for a missing or malformed file.
SceneData load_mp3d(const std::filesystem::path& glb);

// Whether the files of an MP3D scene are beside `glb`.
bool is_mp3d_scene(const std::filesystem::path& glb);

}  // namespace onav::sim
