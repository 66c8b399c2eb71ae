// Checkpoints: one libtorch archive per checkpoint (`*.ckpt`). A policy checkpoint holds
//   format_version  int     kCheckpointFormatVersion when written
//   policy          string  the architecture (PolicyOptions as JSON)
//   training        string  the training configuration as JSON ("{}" when none)
//   frames          int     environment frames trained on
//   weights         nested  the network's parameters and buffers under its module names
//   optimizer       nested  optional: the optimiser's state
//   play            string  optional: the rule it is played by (PlayRule as JSON)
// A segmenter checkpoint holds format_version, `segmenter` (SegmenterOptions as JSON) in place
// of `policy`, training, frames (images trained on), weights and an optional optimizer; which
// of `policy` and `segmenter` an archive holds says what it is.
// This header names no libtorch type; agent/policy/checkpoint_net.h saves and loads networks.
// Every failure to read is an onav::Error naming the file and what does not match.
#pragma once

#include <cstdint>
#include <string>

#include "agent/policy/policy.h"
#include "agent/policy/segmenter.h"

namespace onav::policy {

inline constexpr int64_t kCheckpointFormatVersion = 1;

// What any checkpoint holds besides its architecture and its tensors.
struct ArchiveInfo {
  int64_t format_version = 0;
  std::string training = "{}";  // the training configuration (JSON)
  int64_t frames = 0;           // environment frames (a policy) or images (a segmenter) trained on
  bool has_optimizer = false;   // whether an optimiser state is stored
  int64_t parameters = 0;       // trainable parameters of the architecture
  std::string weights_sha256;   // lower-case hex SHA-256 of the weights alone (see checkpoint_net.h)
};

// The action rule a policy checkpoint is played by unless a player is told otherwise
// (onav-agent play, onav-train eval): recorded by onav-train export --stop-threshold, for the
// threshold chosen on train episodes before val was played.
struct PlayRule {
  double stop_threshold = 0;  // STOP iff its probability is at least this; 0: none (sampled)
  std::string chosen;         // how it was chosen, in words (describe prints it)
  bool recorded() const { return stop_threshold > 0; }
};

// What a policy checkpoint holds, besides the tensors.
struct CheckpointInfo : ArchiveInfo {
  PolicyOptions policy;  // the architecture
  PlayRule play;         // none when the archive has no `play`
};

// Reads a checkpoint, loads its weights into a network of its own architecture (so every
// tensor is checked) and returns what it holds.
CheckpointInfo read_checkpoint_info(const std::string& path);

// Writes a freshly initialised network (weights drawn from `seed`), 0 frames, no optimiser.
CheckpointInfo write_initial_checkpoint(const std::string& path, const PolicyOptions& options, uint64_t seed);

// The description onav-agent --describe --checkpoint prints.
std::string describe(const CheckpointInfo& info);

// What a segmenter checkpoint holds, besides the tensors.
struct SegmenterInfo : ArchiveInfo {
  SegmenterOptions segmenter;  // the architecture
};

// Reads a segmenter checkpoint and loads it into a RedNet of its own architecture.
SegmenterInfo read_segmenter_info(const std::string& path);

// Writes a freshly initialised segmenter (weights drawn from `seed`), 0 frames.
SegmenterInfo write_initial_segmenter(const std::string& path, const SegmenterOptions& options, uint64_t seed);

// The description onav-agent --describe --segmenter prints.
std::string describe(const SegmenterInfo& info);

// Whether the onav checkpoint at `path` holds a segmenter (true) or a policy (false). Throws
// onav::Error naming the file when it is neither.
bool is_segmenter_checkpoint(const std::string& path);

}  // namespace onav::policy
