// The RedNet-style RGB-D segmenter's configuration (spec/METHOD.md, "Segmentation at
// evaluation"). No libtorch type: the network is agent/policy/rednet.h.
#pragma once

#include <cstdint>
#include <string>

namespace onav::policy {

struct SegmenterOptions {
  int backbone_depth = 50;  // 18, 34 (basic blocks) or 50 (bottlenecks), for both encoders
  int num_classes = 22;     // class 0 = void, 1 + c = goal category c (0..20)
  // the encoders' first width (ResNet's 64); every layer's channels scale with it. 16..64, a
  // multiple of 8: 32 has a quarter of the parameters and of the work of 64
  int base_channels = 64;
  // the frame size the network segments (pixels); frames of another size are resized to it
  // (area down, bilinear up) and the prediction resized back (nearest): segment_frames in
  // rednet.h. The default is the challenge's 480x640.
  int input_height = 480, input_width = 640;
};

// Throws onav::Error naming the field when the options describe no valid segmenter.
void validate(const SegmenterOptions& options);

// The options as a JSON object (a segmenter checkpoint's "segmenter") and back; parsing throws
// onav::Error naming `source` and the field. base_channels, input_height and input_width may be
// absent (checkpoints written before them): 64, 480 and 640, what those networks were.
std::string to_json(const SegmenterOptions& options);
SegmenterOptions segmenter_options_from_json(const std::string& json, const std::string& source);

// Trainable parameters of the segmenter the options describe.
int64_t count_parameters(const SegmenterOptions& options);

}  // namespace onav::policy
