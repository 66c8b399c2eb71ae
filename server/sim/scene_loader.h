// Loading any scene a user brings, by what lies beside the path: onav's own (a .semantic.json
// sidecar), MP3D (.house + _semantic.ply) or HM3D-Semantics (.semantic.glb + .semantic.txt);
// and a cache, since loading (and the navmesh build) is the only expensive part of a scene.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <mutex>

#include "common/log.h"
#include "server/sim/navmesh_params.h"
#include "server/sim/scene.h"

namespace onav::sim {

// Loads and builds the scene at `path`; logs the loader's notes (SceneData::notes) as
// warnings. Throws onav::Error naming the file and the problem, including "not a scene onav
// can read" with what was looked for.
std::shared_ptr<const Scene> load_scene(const std::filesystem::path& path,
                                        const NavMeshParams& params = {},
                                        const Log& log = Log::standard());

// Scenes by canonical path; thread-safe. The cache keeps the scenes used last within
// `max_bytes` (of Scene::bytes) and evicts the least recently used beyond it, so a split of
// hundreds of scenes holds a bounded few; the scene asked for last always stays, even alone
// over the bound. An evicted scene lives on while a caller holds it, and loads again when it
// is asked for again.
class SceneCache {
 public:
  static constexpr size_t kDefaultMaxBytes = size_t{2} << 30;

  explicit SceneCache(NavMeshParams params = {}, size_t max_bytes = kDefaultMaxBytes)
      : params_(params), max_bytes_(max_bytes) {}
  // The scene at `path`, loaded (load_scene) on a miss; throws what load_scene throws. Threads
  // asking for one scene at once share one load.
  std::shared_ptr<const Scene> get(const std::filesystem::path& path);
  size_t size() const;        // scenes held
  size_t bytes() const;       // their Scene::bytes(), summed
  size_t max_bytes() const { return max_bytes_; }

 private:
  struct Entry {
    std::shared_ptr<const Scene> scene;  // null while a thread loads it
    uint64_t last_used = 0;              // the cache's use counter at the last get
  };
  // drops least recently used scenes other than `keep` while over max_bytes_; mutex_ held
  void evict(const std::filesystem::path& keep);

  NavMeshParams params_;
  size_t max_bytes_;
  mutable std::mutex mutex_;
  uint64_t uses_ = 0;
  size_t bytes_ = 0;
  std::map<std::filesystem::path, Entry> scenes_;
};

}  // namespace onav::sim
