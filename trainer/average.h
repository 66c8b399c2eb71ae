// Averaging the weights of several policy checkpoints (beyond the paper): the mean of a run's
// checkpoints along its last stretch (Polyak averaging, "stochastic weight averaging") is a
// policy of its own, often steadier than any one of them when the weights wander around a
// plateau from update to update. No libtorch in this header.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace onav::trainer {

struct AveragedCheckpoint {
  size_t checkpoints = 0;      // how many were averaged
  int64_t frames = 0;          // the newest's frames, which the average carries
  std::string weights_sha256;  // of the average
};

// Writes to `out` an export (the policy alone, no optimiser or auxiliary modules) whose every
// floating-point parameter and buffer is the mean of `checkpoints`' (integer buffers are the
// newest's), with the configuration and frames of the newest (the most frames) and, under the
// archive's "averaged_from" key, a JSON list of what was averaged (path, frames, weights_sha256;
// docs/FORMATS.md). Trainer checkpoints and exports mix. Throws onav::Error naming the file and
// the problem: fewer than two checkpoints, a segmenter checkpoint, a tensor that one of them
// lacks or holds in another shape than the first.
AveragedCheckpoint average_checkpoints(const std::vector<std::string>& checkpoints, const std::string& out);

}  // namespace onav::trainer
