#include "common/agent.h"

namespace onav {

uint64_t episode_seed(uint64_t seed, const EpisodeInfo& episode) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (const unsigned char c : episode.scene_id + "/" + episode.episode_id) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return seed ^ h;
}

}  // namespace onav
