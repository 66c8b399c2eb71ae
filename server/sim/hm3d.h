// HM3D-Semantics scenes (spec/CHALLENGE.md, "Scene formats"):
//   <id>.basis.glb      render mesh (Basis-compressed textures)
//   <id>.semantic.glb   the same geometry with vertex colours, one colour per object
//   <id>.semantic.txt   a header line, then `id,HEXRGB,"category",region` per object
// onav builds the scene from the semantic mesh, one instance per object colour, categories
// mapped by name to mpcat40, rotated to y-up like MP3D.
#pragma once

#include <filesystem>

#include "server/sim/scene.h"

namespace onav::sim {

// `path` is the scene's .basis.glb, .glb or .semantic.glb; the .semantic.glb and
// .semantic.txt beside it are read. Throws onav::Error naming the file and the defect.
SceneData load_hm3d(const std::filesystem::path& path);

// Whether the files of an HM3D-Semantics scene are beside `path`.
bool is_hm3d_scene(const std::filesystem::path& path);

}  // namespace onav::sim
