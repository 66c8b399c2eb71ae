// SceneCache's bound: least recently used scenes are evicted beyond its bytes, so cycling many
// scenes through it keeps resident memory flat. (Loading by kind and the cache's sharing are
// covered in scene_io_test.cpp.)
#include "server/sim/scene_loader.h"

#include <malloc.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "server/sim/house_generator.h"
#include "server/sim/scene_io.h"
#include "tests/support/temp_dir.h"

namespace onav::sim {
namespace {

namespace fs = std::filesystem;

// a fresh directory for one test (tests/support/temp_dir.h)
struct TempDir : testing::TempDir {
  TempDir() : testing::TempDir("scene_loader") {}
};

// the process's resident memory (/proc/self/statm), bytes, after glibc has returned its free
// heap to the system (else freed memory a test allocated earlier hides what is live)
size_t resident_bytes() {
  ::malloc_trim(0);
  std::ifstream statm("/proc/self/statm");
  size_t pages = 0, resident = 0;
  statm >> pages >> resident;
  return resident * static_cast<size_t>(::sysconf(_SC_PAGESIZE));
}

// generated houses seeds 0 .. count - 1, written under `dir`
std::vector<fs::path> write_houses(const fs::path& dir, int count) {
  std::vector<fs::path> paths;
  for (int seed = 0; seed < count; ++seed) {
    const fs::path glb = dir / (house_name(static_cast<uint64_t>(seed)) + ".glb");
    write_scene(generate_house(static_cast<uint64_t>(seed)), glb);
    paths.push_back(glb);
  }
  return paths;
}

TEST(SceneCache, EvictsTheLeastRecentlyUsedBeyondItsBytes) {
  TempDir dir;
  const std::vector<fs::path> paths = write_houses(dir.path(), 3);
  std::vector<size_t> bytes;
  for (const fs::path& p : paths) bytes.push_back(load_scene(p)->bytes());
  ASSERT_GT(bytes[0], 0u);

  // room for the first two scenes, not three
  SceneCache cache({}, bytes[0] + bytes[1]);
  std::weak_ptr<const Scene> a = cache.get(paths[0]);
  std::weak_ptr<const Scene> b = cache.get(paths[1]);
  EXPECT_EQ(cache.size(), 2u);
  EXPECT_EQ(cache.bytes(), bytes[0] + bytes[1]);
  EXPECT_FALSE(a.expired());
  EXPECT_EQ(cache.get(paths[0]).get(), a.lock().get()) << "a hit is not a reload";
  // a was used after b: the third scene evicts b
  std::weak_ptr<const Scene> c = cache.get(paths[2]);
  EXPECT_EQ(cache.size(), 2u);
  EXPECT_LE(cache.bytes(), cache.max_bytes());
  EXPECT_TRUE(b.expired()) << "the least recently used scene is evicted and freed";
  EXPECT_FALSE(a.expired());
  EXPECT_FALSE(c.expired());

  // a scene a caller holds outlives its eviction; asked for again, it loads again
  const std::shared_ptr<const Scene> held = cache.get(paths[0]);
  cache.get(paths[1]);
  cache.get(paths[2]);
  EXPECT_TRUE(a.expired() || a.lock() == held);
  EXPECT_EQ(held->name(), house_name(0));
  EXPECT_NE(cache.get(paths[0]).get(), nullptr);

  // a bound smaller than one scene still keeps the scene asked for last
  SceneCache tiny({}, 1);
  std::weak_ptr<const Scene> only = tiny.get(paths[0]);
  EXPECT_FALSE(only.expired());
  tiny.get(paths[1]);
  EXPECT_EQ(tiny.size(), 1u);
  EXPECT_TRUE(only.expired());
}

TEST(SceneCache, TwentyScenesThroughACacheOfFourKeepResidentMemoryFlat) {
  TempDir dir;
  constexpr int kScenes = 20, kHeld = 4;
  const std::vector<fs::path> paths = write_houses(dir.path(), kScenes);

  // the bound: the bytes of the first four scenes
  size_t bound = 0;
  for (int i = 0; i < kHeld; ++i) bound += load_scene(paths[static_cast<size_t>(i)])->bytes();
  const size_t per_scene = bound / kHeld;

  // five cycles of four scenes, nothing held but by the cache
  SceneCache cache({}, bound);
  size_t after_first = 0, most_held = 0;
  for (int cycle = 0; cycle < kScenes / kHeld; ++cycle) {
    for (int i = 0; i < kHeld; ++i) {
      cache.get(paths[static_cast<size_t>(cycle * kHeld + i)]);
      most_held = std::max(most_held, cache.size());
      EXPECT_LE(cache.bytes(), bound + per_scene * 2) << "scene " << cycle * kHeld + i;
    }
    if (cycle == 0) after_first = resident_bytes();
  }
  const size_t after_last = resident_bytes();
  std::printf("scene bytes %zu per scene, bound %zu; resident after the first cycle %.1f MB, "
              "after the last %.1f MB; at most %zu scenes held\n",
              per_scene, bound, after_first / 1e6, after_last / 1e6, most_held);
  EXPECT_LE(most_held, static_cast<size_t>(2 * kHeld));
  // without eviction the last cycle would hold 16 more scenes than the first
  EXPECT_LE(after_last, after_first + per_scene) << "resident memory grew";
}

}  // namespace
}  // namespace onav::sim
