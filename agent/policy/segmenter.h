// The RedNet-style RGB-D segmenter's configuration (spec/METHOD.md, "Segmentation at
// evaluation"). No libtorch type: the network is agent/policy/rednet.h.
#pragma once

#include <cstdint>
#include <string>

namespace onav::policy {

struct SegmenterOptions {
  int backbone_depth = 50;  // 18, 34 (basic blocks) or 50 (bottlenecks), for both encoders
  int num_classes = 22;     // class 0 = void, 1 + c = goal category c (0..20)
};

// Throws onav::Error naming the field when the options describe no valid segmenter.
void validate(const SegmenterOptions& options);

// The options as a JSON object (a segmenter checkpoint's "segmenter") and back; parsing throws
// onav::Error naming `source` and the field.
std::string to_json(const SegmenterOptions& options);
SegmenterOptions segmenter_options_from_json(const std::string& json, const std::string& source);

// Trainable parameters of the segmenter the options describe.
int64_t count_parameters(const SegmenterOptions& options);

}  // namespace onav::policy
