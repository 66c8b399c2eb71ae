// Saving and loading PolicyNet checkpoints (layout in agent/policy/checkpoint.h). Includes
// libtorch: only agent/policy .cpp files, the trainer and tests include it.
#pragma once

#include <torch/torch.h>

#include <functional>
#include <map>
#include <string>

#include "agent/policy/checkpoint.h"
#include "agent/policy/policy_net.h"
#include "agent/policy/rednet.h"

namespace onav::policy {

// Every parameter and buffer of a module (recursively) by its full dotted name: the tensors
// themselves, not copies.
std::map<std::string, torch::Tensor> named_tensors(const torch::nn::Module& module);

// A tensor's sizes as "[2, 3, 4]", for messages.
std::string shape_string(c10::IntArrayRef sizes);

// SHA-256 of a module's weights alone: for each parameter and buffer in the order of their
// full dotted names, the name, a NUL, the dtype's name, a NUL, the sizes (int64 little-endian)
// and the raw bytes of the contiguous CPU tensor. Lower-case hex.
std::string weights_sha256(const torch::nn::Module& module);

// More top-level entries of an archive beside the policy's (a trainer's checkpoint: its
// auxiliary modules and its state). Readers of a policy checkpoint ignore them.
using ArchiveExtraWriter = std::function<void(torch::serialize::OutputArchive* archive)>;
using ArchiveExtraReader = std::function<void(torch::serialize::InputArchive* archive)>;

// Writes `net` to `path` (replacing it through a temporary file). `training` is a JSON string;
// `play` is written when recorded.
void save_checkpoint(const std::string& path, const PolicyNet& net, const std::string& training, int64_t frames,
                     const torch::optim::Optimizer* optimizer = nullptr, const ArchiveExtraWriter& extra = {},
                     const PlayRule& play = {});

// Loads a checkpoint into `net`, whose architecture must be the checkpoint's, and into
// `optimizer` when given and stored; then hands the archive to `extra`. Throws onav::Error
// naming what does not match.
CheckpointInfo load_checkpoint(const std::string& path, PolicyNet net, torch::optim::Optimizer* optimizer = nullptr,
                               const ArchiveExtraReader& extra = {});

// Builds a network of the checkpoint's architecture and loads it.
PolicyNet load_policy(const std::string& path, CheckpointInfo* info = nullptr);

// The same for segmenters: `frames` counts the images trained on.
void save_segmenter(const std::string& path, const RedNet& net, const std::string& training, int64_t frames,
                    const torch::optim::Optimizer* optimizer = nullptr);
SegmenterInfo load_segmenter_checkpoint(const std::string& path, RedNet net,
                                        torch::optim::Optimizer* optimizer = nullptr);
RedNet load_segmenter(const std::string& path, SegmenterInfo* info = nullptr);

// The agent's segmenter (rednet.h's GoalSegmenter), loaded in eval mode: what PolicyAgent and
// the trainer's predicted semantics use. Throws onav::Error naming the file when it predicts
// other classes than void + the 21 goal categories.
GoalSegmenter load_goal_segmenter(const std::string& path);

}  // namespace onav::policy
