#include "common/agent.h"

#include "common/hash.h"

namespace onav {

uint64_t episode_seed(uint64_t seed, const EpisodeInfo& episode) {
  // challenge mode names no scene or episode: the handle is the episode's only name
  if (!episode.handle.empty()) return seed ^ fnv1a64(episode.handle);
  return seed ^ fnv1a64(episode.scene_id + "/" + episode.episode_id);
}

}  // namespace onav
