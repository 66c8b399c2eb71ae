#include "server/sim/scene_loader.h"

#include <condition_variable>
#include <string>
#include <system_error>
#include <utility>

#include "common/check.h"
#include "server/sim/hm3d.h"
#include "server/sim/mp3d.h"
#include "server/sim/scene_io.h"

namespace onav::sim {

namespace fs = std::filesystem;

namespace {

// "<dir>/<id>" for a path ending in one of HM3D's suffixes (or any other extension)
std::string hm3d_stem(const fs::path& path) {
  const std::string s = path.string();
  for (const char* suffix : {".basis.glb", ".semantic.glb", ".glb"}) {
    const std::string_view sv(suffix);
    if (s.size() > sv.size() && s.compare(s.size() - sv.size(), sv.size(), sv) == 0) {
      return s.substr(0, s.size() - sv.size());
    }
  }
  return (path.parent_path() / path.stem()).string();
}

// What load_scene looked for, for its error message.
std::string looked_for(const fs::path& path) {
  const std::string mp3d = (path.parent_path() / path.stem()).string();
  const std::string hm3d = hm3d_stem(path);
  return sidecar_path(path).string() + " for an onav scene; " + mp3d + ".house and " + mp3d +
         "_semantic.ply for MP3D; " + hm3d + ".semantic.glb and " + hm3d +
         ".semantic.txt for HM3D-Semantics";
}

// The cache's key: the path with ".", ".." and symbolic links resolved where it exists.
fs::path cache_key(const fs::path& path) {
  std::error_code ec;
  fs::path key = fs::weakly_canonical(path, ec);
  if (ec) key = fs::absolute(path, ec).lexically_normal();
  return key;
}

// Wakes threads that wait for another thread's load of the same scene. One for every cache:
// condition_variable_any may be waited on with different mutexes, and a wake-up for another
// cache's scene only makes a waiter look again.
std::condition_variable_any& load_finished() {
  static std::condition_variable_any cv;
  return cv;
}

}  // namespace

std::shared_ptr<const Scene> load_scene(const fs::path& path, const NavMeshParams& params,
                                        const Log& log) {
  SceneData data;
  if (is_onav_scene(path)) {
    data = read_scene(path);
  } else if (is_mp3d_scene(path)) {
    data = load_mp3d(path);
  } else if (is_hm3d_scene(path)) {
    data = load_hm3d(path);
  } else {
    std::error_code ec;
    const bool exists = fs::exists(path, ec);
    throw Error(path.string() + ": not a scene onav can read (" + (exists ? "" : "no such file; ") +
                "looked for " + looked_for(path) + ")");
  }
  for (const std::string& note : data.notes) log.warning(note);
  return Scene::build(std::move(data), params, path.string());
}

std::shared_ptr<const Scene> SceneCache::get(const fs::path& path) {
  const fs::path key = cache_key(path);
  std::unique_lock lock(mutex_);
  // a null entry is a scene that another thread is loading: wait for it
  for (;;) {
    const auto it = scenes_.find(key);
    if (it == scenes_.end()) break;
    if (it->second.scene) {
      it->second.last_used = ++uses_;
      return it->second.scene;
    }
    load_finished().wait(lock);
  }
  scenes_.emplace(key, Entry{});
  lock.unlock();

  // load without the lock, so that other scenes load (and loaded ones are served) meanwhile
  std::shared_ptr<const Scene> scene;
  try {
    scene = load_scene(path, params_);
  } catch (...) {
    // forget the attempt: waiters then try themselves, and a later call tries again
    lock.lock();
    scenes_.erase(key);
    lock.unlock();
    load_finished().notify_all();
    throw;
  }
  lock.lock();
  scenes_[key] = Entry{scene, ++uses_};
  bytes_ += scene->bytes();
  evict(key);
  lock.unlock();
  load_finished().notify_all();
  return scene;
}

void SceneCache::evict(const fs::path& keep) {
  while (bytes_ > max_bytes_) {
    // the least recently used loaded scene (a linear scan: a cache holds tens of scenes)
    auto oldest = scenes_.end();
    for (auto it = scenes_.begin(); it != scenes_.end(); ++it) {
      if (!it->second.scene || it->first == keep) continue;
      if (oldest == scenes_.end() || it->second.last_used < oldest->second.last_used) oldest = it;
    }
    if (oldest == scenes_.end()) return;
    bytes_ -= oldest->second.scene->bytes();
    scenes_.erase(oldest);
  }
}

size_t SceneCache::size() const {
  std::lock_guard lock(mutex_);
  size_t n = 0;
  for (const auto& [key, entry] : scenes_) n += entry.scene ? 1 : 0;
  return n;
}

size_t SceneCache::bytes() const {
  std::lock_guard lock(mutex_);
  return bytes_;
}

}  // namespace onav::sim
