// Loading any scene a user brings, by what lies beside the path: onav's own (a .semantic.json
// sidecar), MP3D (.house + _semantic.ply) or HM3D-Semantics (.semantic.glb + .semantic.txt);
// and a cache, since loading (and the navmesh build) is the only expensive part of a scene.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <mutex>

#include "server/sim/navmesh_params.h"
#include "server/sim/scene.h"

namespace onav::sim {

// Loads and builds the scene at `path`. Throws onav::Error naming the file and the problem,
// including "not a scene onav can read" with what was looked for.
std::shared_ptr<const Scene> load_scene(const std::filesystem::path& path,
                                        const NavMeshParams& params = {});

// Scenes by canonical path; thread-safe; a scene stays loaded while the cache lives.
class SceneCache {
 public:
  explicit SceneCache(NavMeshParams params = {}) : params_(params) {}
  std::shared_ptr<const Scene> get(const std::filesystem::path& path);
  size_t size() const;

 private:
  NavMeshParams params_;
  mutable std::mutex mutex_;
  std::map<std::filesystem::path, std::shared_ptr<const Scene>> scenes_;
};

}  // namespace onav::sim
