// Test helpers of the evaluation service's tests (tests/integration and
// tests/unit/server/service): a small generated val split, made once per test binary and
// kept beside it (ctest runs every TEST of a binary as its own process), and a unique DDS
// domain per test process.
#pragma once

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "common/log.h"
#include "server/sim/renderer.h"
#include "server/task/episode_generator.h"

namespace onav::testing {

namespace fs = std::filesystem;

// The split: 1 generated house, `episodes` val episodes, view points on a coarse grid.
struct TestSplit {
  fs::path root;  // the split's folder
  fs::path split() const { return root / "objectnav" / "val" / "val.json.gz"; }
  fs::path scenes() const { return root / "scenes"; }
};

// A split sized for tests: `train` and `val` generated houses (no test ones) of `episodes`
// episodes each, view points on a 0.25 m grid checked at 64x48 (the defaults' 0.1 m at 160x120
// cost minutes).
inline task::SplitOptions small_split_options(int train, int val, int episodes, uint64_t seed) {
  task::SplitOptions options;
  options.train_scenes = train;
  options.val_scenes = val;
  options.test_scenes = 0;
  options.episodes_per_scene = episodes;
  options.seed = seed;
  options.view_points.grid = 0.25f;
  options.view_points.render_width = 64;
  options.view_points.render_height = 48;
  return options;
}

// Generates the split under `cache_dir` unless it is there already and newer than this test
// binary (so that a rebuilt binary regenerates it); concurrent test processes wait on a lock
// while one of them generates.
inline TestSplit cached_split(const fs::path& cache_dir, int episodes = 20, uint64_t seed = 5) {
  fs::create_directories(cache_dir);
  const fs::path root = cache_dir / ("split-" + std::to_string(episodes) + "-" + std::to_string(seed));
  const fs::path stamp = root / "complete";
  const int lock = ::open((cache_dir / ".lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock >= 0) ::flock(lock, LOCK_EX);
  std::error_code ec;
  const auto binary_time = fs::last_write_time("/proc/self/exe", ec);
  const bool fresh = fs::exists(stamp) && !ec && fs::last_write_time(stamp) > binary_time;
  if (!fresh) {
    const fs::path tmp = cache_dir / ("tmp-" + std::to_string(::getpid()));
    fs::remove_all(tmp);
    sim::Renderer renderer({}, Log::silent());
    task::generate_split(tmp, small_split_options(0, 1, episodes, seed), &renderer);
    fs::remove_all(root);
    fs::rename(tmp, root);
    ::close(::open(stamp.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644));
  }
  if (lock >= 0) ::close(lock);  // unlocks
  return TestSplit{root};
}

// A DDS domain of this test process's own (tests of one binary run as separate processes).
inline uint32_t test_domain() { return 10 + static_cast<uint32_t>(::getpid()) % 200; }

// Points CYCLONEDDS_URI at the repository's loopback configuration unless it is set.
inline void use_repo_dds_config(const std::string& xml) {
  const char* uri = std::getenv("CYCLONEDDS_URI");
  if (uri == nullptr || *uri == '\0') ::setenv("CYCLONEDDS_URI", ("file://" + xml).c_str(), 1);
}

}  // namespace onav::testing
