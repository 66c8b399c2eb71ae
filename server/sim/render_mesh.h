// A scan's render mesh (spec/CHALLENGE.md, "Scene formats"): MP3D's `<id>.glb` and HM3D's
// plain `<id>.glb`, glTF 2.0 with JPEG or PNG textures (embedded, or files beside it), read
// through assimp and decoded with OpenCV. habitat drew these unlit: the colour a pixel shows
// is the texture's.
//  - Every mesh of the file is placed by its node transforms, then by `to_world` (MP3D's files
//    are z-up; HM3D's y-up, as onav).
//  - A mesh takes its material's base-colour texture (glTF's baseColorTexture) and its first
//    texture coordinates; one texture is decoded once however many meshes sample it. A mesh
//    without a texture keeps its vertex colours (COLOR_0), else it is grey.
//  - Points and lines are dropped, polygons triangulated.
#pragma once

#include <filesystem>
#include <vector>

#include <Eigen/Core>

#include "server/sim/scene.h"

namespace onav::sim {

struct RenderMesh {
  std::vector<TexturedMesh> meshes;
  std::vector<Texture> textures;
};

// Throws onav::Error naming the file and the defect: a file assimp cannot read, a texture that
// is missing or that OpenCV cannot decode (naming the texture and its format), a mesh whose
// texture has no texture coordinates.
RenderMesh read_render_mesh(const std::filesystem::path& glb, const Eigen::Matrix3f& to_world);

}  // namespace onav::sim
