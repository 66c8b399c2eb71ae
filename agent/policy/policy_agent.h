// The paper's agent as onav-agent plays it (spec/METHOD.md, "Observation preprocessing" and
// "Segmentation at evaluation"): a policy checkpoint, and semantics from the server's ground
// truth (gt mode) or from a RedNet segmenter checkpoint (any mode).
//
// Each step: the frame is resized to the network's size (240x320 for the challenge's 480x640:
// nearest for rgb and semantics, area for depth); the semantic frame is the server's mpcat40
// ids or the segmenter's prediction on the full frame (class 1 + c is goal category c's mpcat40
// id, 0 is void), nearest-resized; SGE is the fraction of its pixels that are the goal's
// mpcat40 category; 2-D gps [forward, right] becomes the 3-D reading [right, 0, -forward]
// (height zeroed); then one step of the network with the chosen head, sampled (the release's
// choice) or greedy. The beliefs are zeroed at each episode's first step, and the sampler is
// reseeded from episode_seed(seed, episode), so an episode replays exactly.
//
// No libtorch type here: onav-agent includes this header without compiling torch.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "agent/agent.h"
#include "agent/policy/checkpoint.h"

namespace onav::policy {

// Which actor-critic head acts: the acting head (0), the tethered one (1), or the tethered one
// when the checkpoint has it (auto).
enum class Head { kAuto, kAct, kTether };
// "auto", "act" or "tether"; anything else throws onav::Error naming the choices.
Head head_from_name(const std::string& name);

// Where the semantic frame comes from.
enum class Semantics {
  kAuto,         // the server's when the session sends them, else refused (name a segmenter)
  kGroundTruth,  // the server's (gt mode); refused when the session sends none
  kSegmenter,    // PolicyAgentOptions::segmenter's prediction
};

struct PolicyAgentOptions {
  std::string checkpoint;  // a policy checkpoint (agent/policy/checkpoint.h)
  std::string segmenter;   // a segmenter checkpoint; required by and only with kSegmenter
  Semantics semantics = Semantics::kAuto;
  Head head = Head::kAuto;
  bool greedy = false;  // argmax instead of sampling
  uint64_t seed = 0;    // the sampler's seed (per episode: episode_seed)
  // Beyond the paper: when > 0, STOP is taken whenever its probability is at least this, and
  // otherwise never: the action is sampled from the other actions (renormalised). A sampled
  // STOP of low probability ends an episode that the policy would have gone on with; 0: the
  // paper's sampling. Not with greedy; in [0, 1]. Below 0: the checkpoint's recorded rule
  // (checkpoint.h, PlayRule), the paper's sampling when it records none (or with greedy).
  double stop_threshold = 0;
};

class PolicyAgent : public agent::Agent {
 public:
  // Loads the checkpoint and the segmenter. Throws onav::Error naming the file and what is
  // wrong, or the option that does not fit (--head tether without a tethered head).
  explicit PolicyAgent(const PolicyAgentOptions& options);
  ~PolicyAgent() override;

  std::string name() const override { return "policy"; }
  // Refuses a session the network cannot play (its action count, or no semantics to take),
  // naming the mismatch.
  void begin(const client::SessionInfo& session) override;
  // Zeroes the beliefs and reseeds the sampler; refuses a first frame of another size than
  // the session's.
  void reset(const client::SessionInfo& session, const client::EpisodeInfo& episode,
             const client::Observation& first) override;
  Action act(const client::Observation& observation) override;

  // What was loaded and how it plays: one line ("checkpoint X (6 actions, tethered), head 1,
  // semantics from segmenter Y (ResNet-50), sampled, seed 0").
  std::string describe() const;
  const CheckpointInfo& checkpoint() const;
  int head() const;  // the head that acts: 0 or 1

  // The last step's: the acting head's distribution over actions, the SGE fed to the network,
  // and the semantic frame it saw (mpcat40 ids at the network's size, read back on demand).
  const std::vector<float>& last_probabilities() const;
  float last_sge() const;
  const std::vector<int32_t>& last_semantic() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---- the preprocessing, on plain buffers (exact and tested on its own) ---------------------

// Nearest-neighbour resize of a row-major (height x width x channels) image: destination pixel
// (y, x) takes source pixel (floor(y * h / H), floor(x * w / W)), as OpenCV's INTER_NEAREST.
template <typename T>
std::vector<T> resize_nearest(const std::vector<T>& src, int width, int height, int channels, int out_width,
                              int out_height);

// Area resize of a single-channel image: each destination pixel is the mean of the source
// over its footprint, partial pixels weighted by their overlap (OpenCV's INTER_AREA when
// shrinking).
std::vector<float> resize_area(const std::vector<float>& src, int width, int height, int out_width, int out_height);

// The area resize between two fixed sizes, its footprint tables built once: apply() allocates
// nothing. src: (height x width), dst: (out_height x out_width).
class AreaResize {
 public:
  AreaResize() = default;
  AreaResize(int width, int height, int out_width, int out_height);
  void apply(const float* src, float* dst) const;
  bool fits(int width, int height, int out_width, int out_height) const {
    return width == width_ && height == height_ && out_width == out_width_ && out_height == out_height_;
  }

 private:
  struct Weight {
    int pixel;
    float weight;
  };
  int width_ = 0, height_ = 0, out_width_ = 0, out_height_ = 0;
  std::vector<Weight> x_weights_, y_weights_;      // every destination column's / row's footprint
  std::vector<int> x_begin_, y_begin_;             // (out + 1) offsets into the weights
};

// The 3-D gps the network takes: 2-D [forward, right] -> [right, 0, -forward]; 3-D as is.
std::array<float, 3> network_gps(const client::Observation& observation);

// The fraction of pixels whose mpcat40 id is goal category `goal`'s.
float semantic_goal_fraction(const std::vector<int32_t>& mpcat40, int64_t goal);

}  // namespace onav::policy
