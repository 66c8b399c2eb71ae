// HM3D-Semantics scenes (spec/CHALLENGE.md, "Scene formats"):
//   <id>.basis.glb      render mesh (Basis-compressed textures)
//   <id>.semantic.glb   the same geometry with vertex colours, one colour per object
//   <id>.semantic.txt   a header line, then `id,HEXRGB,"category",region` per object
// onav builds the scene from the semantic mesh, one instance per object colour, categories
// mapped by name to mpcat40.
//  - Frame: HM3D's glTF files are y-up (habitat's HM3D stages use up [0, 1, 0], front
//    [0, 0, -1]), so the node transforms are applied and nothing is rotated.
//  - A triangle's colour is the one two of its corners share, else its first corner's (COLOR_0,
//    floats or normalised integers). An instance per annotated colour that owns triangles:
//    id the line's id, name habitat's "<category>_<k>" (k counts that category's lines),
//    raw_category the quoted name, mpcat40 from a table of HM3D names (then the name's last
//    word, else misc). Triangles of a colour no line names form one instance with id 65535,
//    mpcat40 unlabeled, named "unlabeled"; annotation ids must be below 65535.
//  - HM3D annotates no storeys: one level spans the scene; a room (no type) per region id.
//  - The annotation colours are no albedo: the instance meshes carry no colours. Colour and
//    depth come from the plain release's `<id>.glb` beside it when there is one (its JPEG
//    textures, unlit: render_mesh.h), which then also gives the navmesh. A scene with only
//    its .basis.glb (Basis textures, which Debian's libraries cannot decode) renders from the
//    semantic mesh, grey with baked lighting (shading.h), and says so in SceneData::notes.
//    Annotations baked into textures are ignored (habitat-sim too read the vertex colours
//    unless use_semantic_textures was set).
#pragma once

#include <filesystem>

#include "server/sim/scene.h"

namespace onav::sim {

// `path` is the scene's .basis.glb, .glb or .semantic.glb; the .semantic.glb and
// .semantic.txt beside it are read. Throws onav::Error naming the file and the defect (and
// the line of the .semantic.txt), including a .semantic.glb that assimp cannot read or whose
// meshes have no vertex colours.
SceneData load_hm3d(const std::filesystem::path& path);

// Whether the files of an HM3D-Semantics scene are beside `path`.
bool is_hm3d_scene(const std::filesystem::path& path);

}  // namespace onav::sim
