// The paper's policy network, as configuration (spec/METHOD.md, "Network"). This header names
// no libtorch type: the network itself (PolicyNet) lives in agent/policy/policy_net.h, which
// only policy .cpp files and tests include.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace onav::policy {

// The six auxiliary tasks that each own one belief, in the order of the hidden state's
// second axis. Names are the checkpoint's ("belief_<name>").
inline const std::vector<std::string>& all_beliefs() {
  static const std::vector<std::string> kNames = {"cpca_short", "cpca_long", "pbl", "gid", "adp", "coverage"};
  return kNames;
}

// The architecture. Defaults are the paper's 6-action policy; the ablations are the flags.
struct PolicyOptions {
  int num_actions = 6;           // 4 or 6
  bool tethered = false;         // two actor-critic heads (0 acts, 1 the sparse-reward head)
  bool auxiliary_beliefs = true; // false: one GRU of single_belief_size, no attention
  std::vector<std::string> beliefs = all_beliefs();  // a non-empty subset of all_beliefs(),
                                                     // in that order
  bool sge = true;               // the SGE scalar in the step embedding
  bool goal_mask = false;        // beyond the paper: a 9th visual channel, each pre-pool window's
                                 // fraction of goal-category pixels (where the goal is, not only
                                 // how much of it: the paper's network must learn which of 42
                                 // embedded classes the goal id names)
  int belief_size = 196;         // each belief's GRU hidden size (and the visual embedding's)
  int single_belief_size = 512;  // the GRU's hidden size without auxiliary beliefs
  int height = 240, width = 320; // frame size the network is built for (pixels)
  double dropout = 0.1;          // GRU input and fused-belief dropout while training
  double depth_scale = 0.1;      // the normalised depth [0, 1] enters the network times this
                                 // (the release's clamp to [0, 10] and / 10: 0.1); part of the
                                 // function the weights compute, so stored with them

  // Beliefs in the hidden state: beliefs.size(), or 1 without auxiliary beliefs.
  int num_beliefs() const { return auxiliary_beliefs ? static_cast<int>(beliefs.size()) : 1; }
  // Hidden size of each belief: belief_size, or single_belief_size without auxiliary beliefs.
  int hidden_size() const { return auxiliary_beliefs ? belief_size : single_belief_size; }
  // Channels of the CNN's input: depth, rgb, the semantic embedding's 4 (+ the goal mask).
  int visual_channels() const { return 8 + (goal_mask ? 1 : 0); }
  // Width of the per-step embedding: vision + goal 32 + gps 3 + compass 1 (+ SGE 1).
  int step_embedding_size() const { return belief_size + 32 + 3 + 1 + (sge ? 1 : 0); }
};

// Throws onav::Error naming the field when the options describe no valid network.
void validate(const PolicyOptions& options);

// The options as a JSON object (the checkpoint's "policy" configuration) and back; parsing
// throws onav::Error naming `source` and the field.
std::string to_json(const PolicyOptions& options);
PolicyOptions policy_options_from_json(const std::string& json, const std::string& source);

// One line per field that differs ("num_actions: 4 vs 6"), `a` first; empty when equal.
std::vector<std::string> differences(const PolicyOptions& a, const PolicyOptions& b);

// Trainable parameters of the network the options describe (auxiliary heads excluded).
int64_t count_parameters(const PolicyOptions& options);

// A human-readable description: the options, each top-level module with its parameter count,
// and the total.
std::string describe(const PolicyOptions& options);

}  // namespace onav::policy
