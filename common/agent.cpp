#include "common/agent.h"

namespace onav {

uint64_t episode_seed(uint64_t seed, const EpisodeInfo& episode) {
  // challenge mode names no scene or episode: the handle is the episode's only name
  const std::string name =
      episode.handle.empty() ? episode.scene_id + "/" + episode.episode_id : episode.handle;
  uint64_t h = 0xcbf29ce484222325ull;
  for (const unsigned char c : name) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return seed ^ h;
}

}  // namespace onav
