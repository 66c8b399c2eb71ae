// Matterport3D scenes as habitat used them (spec/CHALLENGE.md, "Scene formats"):
//   <id>.glb            the render mesh (z-up)
//   <id>.house          ASCII 1.1 annotations: levels (L), regions (R), categories (C),
//                       objects (O), ...
//   <id>_semantic.ply   binary little-endian mesh with vertex x,y,z + rgb and a per-face
//                       int object_id
// onav builds the scene from the semantic mesh (its geometry is the render mesh's, with vertex
// colours), one instance per object id, categories from the .house file, rotated to y-up
// ((x, y, z) -> (x, z, -y)).
#pragma once

#include <filesystem>

#include "server/sim/scene.h"

namespace onav::sim {

// `glb` is the scene's .glb path (what an episode's scene_id names); the .house and
// _semantic.ply files beside it are read. Throws onav::Error naming the file and the defect
// for a missing or malformed file.
SceneData load_mp3d(const std::filesystem::path& glb);

// Whether the files of an MP3D scene are beside `glb`.
bool is_mp3d_scene(const std::filesystem::path& glb);

}  // namespace onav::sim
