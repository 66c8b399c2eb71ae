// onav's own scene files: the geometry as glTF 2.0 binary (`<stem>.glb`, written and read
// through assimp) and a semantic sidecar (`<stem>.semantic.json`: the instance table, levels
// and rooms). Generated houses are stored this way, so a generated scene and a real one take
// the same loading path. Format: docs/FORMATS.md.
#pragma once

#include <filesystem>

#include "server/sim/scene.h"

namespace onav::sim {

// Writes `<glb>` and its sidecar. The same data gives byte-identical files.
// Throws onav::Error when a file cannot be written.
void write_scene(const SceneData& data, const std::filesystem::path& glb);

// Reads what write_scene wrote; the result equals the data written (positions, normals,
// colours, indices, instances, levels, rooms). Throws onav::Error naming the file and the
// defect for a missing, truncated or inconsistent file.
SceneData read_scene(const std::filesystem::path& glb);

// The sidecar's path for a scene's .glb ("a/b.glb" -> "a/b.semantic.json").
std::filesystem::path sidecar_path(const std::filesystem::path& glb);

// Whether `glb` has onav's sidecar beside it.
bool is_onav_scene(const std::filesystem::path& glb);

}  // namespace onav::sim
