#include "agent/policy/policy_agent.h"

#include <torch/torch.h>

#include <algorithm>
#include <cstdio>
#include <cmath>

#include "agent/policy/checkpoint_net.h"
#include "common/categories.h"
#include "common/check.h"

namespace onav::policy {

namespace {

std::string size_text(int width, int height) { return std::to_string(width) + "x" + std::to_string(height); }

// one source interval's overlap with each source pixel: (pixel, weight) pairs, weights summing
// to 1, for destination pixel i of n over a source of size m
std::vector<std::pair<int, float>> footprint(int i, int n, int m) {
  const double scale = static_cast<double>(m) / n;
  const double a = i * scale, b = (i + 1) * scale;
  std::vector<std::pair<int, float>> w;
  for (int s = static_cast<int>(std::floor(a)); s < std::min(m, static_cast<int>(std::ceil(b))); ++s) {
    const double overlap = std::min<double>(b, s + 1) - std::max<double>(a, s);
    if (overlap > 1e-12) w.emplace_back(s, static_cast<float>(overlap / scale));
  }
  return w;
}

}  // namespace

template <typename T>
std::vector<T> resize_nearest(const std::vector<T>& src, int width, int height, int channels, int out_width,
                              int out_height) {
  ONAV_CHECK(src.size() == static_cast<size_t>(width) * height * channels);
  std::vector<T> out(static_cast<size_t>(out_width) * out_height * channels);
  std::vector<int> xs(static_cast<size_t>(out_width));
  for (int x = 0; x < out_width; ++x) xs[static_cast<size_t>(x)] = static_cast<int>(static_cast<int64_t>(x) * width / out_width);
  for (int y = 0; y < out_height; ++y) {
    const int sy = static_cast<int>(static_cast<int64_t>(y) * height / out_height);
    const T* row = src.data() + static_cast<size_t>(sy) * width * channels;
    T* dst = out.data() + static_cast<size_t>(y) * out_width * channels;
    for (int x = 0; x < out_width; ++x) {
      const T* p = row + static_cast<size_t>(xs[static_cast<size_t>(x)]) * channels;
      for (int c = 0; c < channels; ++c) *dst++ = p[c];
    }
  }
  return out;
}

template std::vector<uint8_t> resize_nearest(const std::vector<uint8_t>&, int, int, int, int, int);
template std::vector<int32_t> resize_nearest(const std::vector<int32_t>&, int, int, int, int, int);
template std::vector<float> resize_nearest(const std::vector<float>&, int, int, int, int, int);

AreaResize::AreaResize(int width, int height, int out_width, int out_height)
    : width_(width), height_(height), out_width_(out_width), out_height_(out_height) {
  auto table = [](int n, int m, std::vector<Weight>* weights, std::vector<int>* begin) {
    begin->push_back(0);
    for (int i = 0; i < n; ++i) {
      for (const auto& [pixel, w] : footprint(i, n, m)) weights->push_back({pixel, w});
      begin->push_back(static_cast<int>(weights->size()));
    }
  };
  table(out_width, width, &x_weights_, &x_begin_);
  table(out_height, height, &y_weights_, &y_begin_);
}

void AreaResize::apply(const float* src, float* dst) const {
  for (int y = 0; y < out_height_; ++y) {
    for (int x = 0; x < out_width_; ++x) {
      double sum = 0;
      for (int j = y_begin_[static_cast<size_t>(y)]; j < y_begin_[static_cast<size_t>(y) + 1]; ++j) {
        const Weight& wy = y_weights_[static_cast<size_t>(j)];
        const float* row = src + static_cast<size_t>(wy.pixel) * static_cast<size_t>(width_);
        for (int i = x_begin_[static_cast<size_t>(x)]; i < x_begin_[static_cast<size_t>(x) + 1]; ++i) {
          const Weight& wx = x_weights_[static_cast<size_t>(i)];
          sum += static_cast<double>(wy.weight) * wx.weight * row[wx.pixel];
        }
      }
      dst[static_cast<size_t>(y) * static_cast<size_t>(out_width_) + static_cast<size_t>(x)] = static_cast<float>(sum);
    }
  }
}

std::vector<float> resize_area(const std::vector<float>& src, int width, int height, int out_width, int out_height) {
  ONAV_CHECK(src.size() == static_cast<size_t>(width) * height);
  std::vector<float> out(static_cast<size_t>(out_width) * out_height);
  AreaResize(width, height, out_width, out_height).apply(src.data(), out.data());
  return out;
}

std::array<float, 3> network_gps(const client::Observation& o) {
  if (o.gps_size == 3) return o.gps;
  return {o.gps[1], 0.0f, -o.gps[0]};
}

float semantic_goal_fraction(const std::vector<int32_t>& mpcat40, int64_t goal) {
  if (mpcat40.empty()) return 0;
  const int target = goal_category_mpcat40(static_cast<int>(goal));
  const size_t n = static_cast<size_t>(std::count(mpcat40.begin(), mpcat40.end(), target));
  return static_cast<float>(static_cast<double>(n) / static_cast<double>(mpcat40.size()));
}

Head head_from_name(const std::string& name) {
  if (name == "auto") return Head::kAuto;
  if (name == "act") return Head::kAct;
  if (name == "tether") return Head::kTether;
  throw Error("--head: \"" + name + "\" is not a head (act, tether, auto)");
}

// ---- the agent ---------------------------------------------------------------------------

struct PolicyAgent::Impl {
  PolicyAgentOptions options;
  CheckpointInfo info;
  PolicyNet net{nullptr};
  int head = 0;
  GoalSegmenter segmenter;  // challenge mode: the semantics' source

  // the session, as reset() saw it
  client::SessionInfo session;
  bool begun = false;
  bool rule_from_checkpoint = false;  // the stop threshold is the checkpoint's recorded PlayRule
  bool use_segmenter = false;

  // the episode
  torch::Tensor hidden, masks;
  at::Generator generator = at::detail::createCPUGenerator(0);

  // the last step
  std::vector<float> probabilities;
  float sge = 0;
  mutable std::vector<int32_t> semantic;  // read back from semantic_input by last_semantic()

  // the network's input at its size, allocated at the first step of a frame size; the tables
  // of the resize from that frame size
  int frame_width = 0, frame_height = 0;
  std::vector<int> nearest_x, nearest_y;  // destination column / row -> source column / row
  AreaResize area;
  torch::Tensor rgb_input, depth_input, semantic_input;  // (1, h, w, 3) u8, (1, h, w, 1) f32, (1, h, w) u8
  torch::Tensor goal_input, gps_input, compass_input, sge_input;
  torch::Tensor ones;  // (1, 1): the masks after the first step

  // sizes the buffers and tables for frames of width x height
  void prepare(int width, int height) {
    const int w = info.policy.width, h = info.policy.height;
    frame_width = width;
    frame_height = height;
    nearest_x.resize(static_cast<size_t>(w));
    nearest_y.resize(static_cast<size_t>(h));
    for (int x = 0; x < w; ++x) nearest_x[static_cast<size_t>(x)] = static_cast<int>(static_cast<int64_t>(x) * width / w);
    for (int y = 0; y < h; ++y) nearest_y[static_cast<size_t>(y)] = static_cast<int>(static_cast<int64_t>(y) * height / h);
    area = AreaResize(width, height, w, h);
    rgb_input = torch::empty({1, h, w, 3}, torch::kUInt8);
    depth_input = torch::empty({1, h, w, 1}, torch::kFloat32);
    semantic_input = torch::empty({1, h, w}, torch::kUInt8);
    goal_input = torch::zeros({1}, torch::kInt64);
    gps_input = torch::zeros({1, 3}, torch::kFloat32);
    compass_input = torch::zeros({1, 1}, torch::kFloat32);
    sge_input = torch::zeros({1, 1}, torch::kFloat32);
    ones = torch::ones({1, 1});
    probabilities.resize(static_cast<size_t>(info.policy.num_actions));
  }

  // the semantic frame (mpcat40 ids, frame size) into semantic_input at the network's size,
  // nearest; returns the count of the goal category's pixels there
  int64_t fill_semantic(const int32_t* ids, int goal_mpcat40) {
    const int w = info.policy.width, h = info.policy.height;
    const bool same = frame_width == w && frame_height == h;
    uint8_t* dst = semantic_input.data_ptr<uint8_t>();
    int64_t goal_pixels = 0;
    for (int y = 0; y < h; ++y) {
      const int32_t* row = ids + static_cast<size_t>(same ? y : nearest_y[static_cast<size_t>(y)]) * frame_width;
      for (int x = 0; x < w; ++x) {
        const int32_t id = row[same ? x : nearest_x[static_cast<size_t>(x)]];
        if (id < 0 || id >= kNumMpcat40)
          throw Error("observation: semantic id " + std::to_string(id) + " is not an mpcat40 id (0.." +
                      std::to_string(kNumMpcat40 - 1) + ")");
        goal_pixels += id == goal_mpcat40;
        *dst++ = static_cast<uint8_t>(id);
      }
    }
    return goal_pixels;
  }

  // the segmenter's semantics at the network's size (segment_goal: the frame resized to the
  // segmenter's input, the classes back by nearest) into semantic_input; returns SGE
  float segment(const client::Observation& o) {
    const int64_t h = o.height, w = o.width;
    const torch::Tensor rgb = torch::from_blob(const_cast<uint8_t*>(o.rgb.data()), {1, h, w, 3}, torch::kUInt8);
    const torch::Tensor depth = torch::from_blob(const_cast<float*>(o.depth.data()), {1, h, w, 1}, torch::kFloat32);
    goal_input.data_ptr<int64_t>()[0] = o.objectgoal;
    const GoalSegmentation g = segment_goal(segmenter, rgb, depth, goal_input, info.policy.height, info.policy.width);
    semantic_input.copy_(g.mpcat40);
    return g.sge.item<float>();
  }
};

PolicyAgent::PolicyAgent(const PolicyAgentOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.options = options;
  if (options.checkpoint.empty()) throw Error("--checkpoint: no policy checkpoint named");
  if (!(options.stop_threshold <= 1))
    throw Error("--stop-threshold: must be in [0, 1] (0: the paper's sampling), got " +
                std::to_string(options.stop_threshold));
  if (options.stop_threshold > 0 && options.greedy)
    throw Error("--stop-threshold: a rule for sampled actions; with --greedy STOP is taken when it is the argmax");
  m.net = load_policy(options.checkpoint, &m.info);
  m.net->eval();
  // no rule given: the checkpoint's own (none with greedy, which takes the argmax)
  m.rule_from_checkpoint = options.stop_threshold < 0 && !options.greedy && m.info.play.recorded();
  if (options.stop_threshold < 0) m.options.stop_threshold = m.rule_from_checkpoint ? m.info.play.stop_threshold : 0;

  switch (options.head) {
    case Head::kAuto: m.head = m.info.policy.tethered ? 1 : 0; break;
    case Head::kAct: m.head = 0; break;
    case Head::kTether:
      if (!m.info.policy.tethered)
        throw Error("--head tether: " + options.checkpoint + " has one actor-critic head (it is not tethered)");
      m.head = 1;
      break;
  }

  if (options.semantics == Semantics::kSegmenter) {
    if (options.segmenter.empty()) throw Error("--segmenter: no segmenter checkpoint named");
    m.segmenter = load_goal_segmenter(options.segmenter);
  } else if (!options.segmenter.empty()) {
    throw Error("segmenter " + options.segmenter + " is named but the semantics are not to come from it");
  }
  m.hidden = m.net->initial_hidden(1);
  m.masks = torch::zeros({1, 1});
}

PolicyAgent::~PolicyAgent() = default;

void PolicyAgent::begin(const client::SessionInfo& session) {
  Impl& m = *impl_;
  const PolicyOptions& p = m.info.policy;
  if (p.num_actions != session.num_actions)
    throw Error(m.options.checkpoint + ": the policy has " + std::to_string(p.num_actions) +
                " actions but the server's session uses " + std::to_string(session.num_actions));
  switch (m.options.semantics) {
    case Semantics::kSegmenter: m.use_segmenter = true; break;
    case Semantics::kGroundTruth:
      if (!session.semantics)
        throw Error("--gt-semantics: the server's session sends no semantics (challenge mode); use --segmenter FILE");
      m.use_segmenter = false;
      break;
    case Semantics::kAuto:
      if (!session.semantics)
        throw Error("the server's session sends no semantics (challenge mode): the policy needs --segmenter FILE");
      m.use_segmenter = false;
      break;
  }
  m.session = session;
  m.begun = true;
}

void PolicyAgent::reset(const client::SessionInfo& session, const client::EpisodeInfo& episode,
                        const client::Observation& first) {
  Impl& m = *impl_;
  if (!m.begun || session.session != m.session.session) begin(session);
  if (first.width != session.width || first.height != session.height)
    throw Error("the first observation is " + size_text(first.width, first.height) + " but the session said " +
                size_text(session.width, session.height));

  // the beliefs start from zero (the mask), the sampler from the episode's seed
  m.hidden = m.net->initial_hidden(1);
  m.masks = torch::zeros({1, 1});
  m.generator.set_current_seed(agent::episode_seed(m.options.seed, episode));
}

Action PolicyAgent::act(const client::Observation& o) {
  Impl& m = *impl_;
  const PolicyOptions& p = m.info.policy;
  const size_t pixels = static_cast<size_t>(o.width) * static_cast<size_t>(o.height);
  if (o.width <= 0 || o.height <= 0 || o.rgb.size() != 3 * pixels || o.depth.size() != pixels)
    throw Error("observation: " + size_text(o.width, o.height) + " with " + std::to_string(o.rgb.size()) +
                " rgb bytes and " + std::to_string(o.depth.size()) + " depth values");
  if (o.objectgoal < 0 || o.objectgoal >= kNumGoalCategories)
    throw Error("observation: objectgoal " + std::to_string(o.objectgoal) + " is not a goal category (0..20)");
  const int w = p.width, h = p.height;
  if (o.width != m.frame_width || o.height != m.frame_height) m.prepare(o.width, o.height);
  const bool same = o.width == w && o.height == h;

  // the frame at the network's size: a frame of that size is read where it lies
  torch::NoGradGuard no_grad;
  PolicyInput in;
  if (same) {
    in.rgb = torch::from_blob(const_cast<uint8_t*>(o.rgb.data()), {1, h, w, 3}, torch::kUInt8);
    in.depth = torch::from_blob(const_cast<float*>(o.depth.data()), {1, h, w, 1}, torch::kFloat32);
  } else {
    uint8_t* dst = m.rgb_input.data_ptr<uint8_t>();
    for (int y = 0; y < h; ++y) {
      const uint8_t* row = o.rgb.data() + static_cast<size_t>(m.nearest_y[static_cast<size_t>(y)]) * o.width * 3;
      for (int x = 0; x < w; ++x) {
        const uint8_t* px = row + static_cast<size_t>(m.nearest_x[static_cast<size_t>(x)]) * 3;
        *dst++ = px[0], *dst++ = px[1], *dst++ = px[2];
      }
    }
    m.area.apply(o.depth.data(), m.depth_input.data_ptr<float>());
    in.rgb = m.rgb_input;
    in.depth = m.depth_input;
  }

  // the semantic frame at the network's size: the segmenter's, or the server's nearest-resized;
  // SGE counted on it
  if (m.use_segmenter) {
    m.sge = m.segment(o);
  } else {
    if (o.semantic.size() != pixels)
      throw Error("observation: the session promised semantics but the frame carries " +
                  std::to_string(o.semantic.size()) + " of " + std::to_string(pixels) + " pixels");
    const int64_t goal_pixels = m.fill_semantic(o.semantic.data(), goal_category_mpcat40(static_cast<int>(o.objectgoal)));
    m.sge = static_cast<float>(static_cast<double>(goal_pixels) / (static_cast<double>(w) * h));
  }

  // the network's input: the semantic input as uint8 mpcat40 ids (the network's embedding
  // index), 2-D gps as [right, 0, -forward]
  in.semantic = m.semantic_input;
  m.goal_input.data_ptr<int64_t>()[0] = o.objectgoal;
  const std::array<float, 3> gps = network_gps(o);
  std::copy(gps.begin(), gps.end(), m.gps_input.data_ptr<float>());
  m.compass_input.data_ptr<float>()[0] = o.compass;
  m.sge_input.data_ptr<float>()[0] = m.sge;
  in.goal = m.goal_input;
  in.gps = m.gps_input;
  in.compass = m.compass_input;
  in.sge = m.sge_input;

  const bool threshold = m.options.stop_threshold > 0;
  const ActResult r = m.net->act(in, m.hidden, m.masks, m.options.greedy || threshold, m.head, m.generator);
  m.hidden = r.hidden;
  m.masks = m.ones;
  const torch::Tensor probs = r.probabilities.reshape({-1}).contiguous();
  std::copy(probs.data_ptr<float>(), probs.data_ptr<float>() + probs.numel(), m.probabilities.begin());
  if (!threshold) return static_cast<Action>(r.actions.item<int64_t>());
  // STOP when it is likely enough, else a sample of the others
  const auto stop = static_cast<size_t>(Action::kStop);
  if (m.probabilities[stop] >= m.options.stop_threshold) return Action::kStop;
  torch::Tensor others = probs.clone();
  others[static_cast<int64_t>(stop)] = 0;
  if (others.sum().item<float>() <= 0) return Action::kStop;  // nothing else has any mass
  return static_cast<Action>(at::multinomial(others, 1, false, m.generator).item<int64_t>());
}

std::string PolicyAgent::describe() const {
  const Impl& m = *impl_;
  std::string s = "checkpoint " + m.options.checkpoint + " (" + std::to_string(m.info.policy.num_actions) + " actions" +
                  (m.info.policy.tethered ? ", tethered" : "") + ", " + std::to_string(m.info.frames) +
                  " frames), head " + (m.head == 0 ? "act" : "tether") + ", semantics from ";
  if (m.options.semantics == Semantics::kSegmenter) {
    const SegmenterOptions& g = m.segmenter.info.segmenter;
    s += "segmenter " + m.options.segmenter + " (ResNet-" + std::to_string(g.backbone_depth) + ", base " +
         std::to_string(g.base_channels) + ", " + std::to_string(g.input_width) + "x" + std::to_string(g.input_height) + ")";
  } else {
    s += "the server's ground truth";
  }
  s += m.options.greedy ? ", greedy" : ", sampled, seed " + std::to_string(m.options.seed);
  if (m.options.stop_threshold > 0) {
    char t[64];
    std::snprintf(t, sizeof t, ", STOP at p >= %g only", m.options.stop_threshold);
    s += t;
    if (m.rule_from_checkpoint) s += " (the checkpoint's rule)";
  }
  return s;
}

const CheckpointInfo& PolicyAgent::checkpoint() const { return impl_->info; }
int PolicyAgent::head() const { return impl_->head; }
const std::vector<float>& PolicyAgent::last_probabilities() const { return impl_->probabilities; }
float PolicyAgent::last_sge() const { return impl_->sge; }
const std::vector<int32_t>& PolicyAgent::last_semantic() const {
  const Impl& m = *impl_;
  if (!m.semantic_input.defined()) {
    m.semantic.clear();
    return m.semantic;
  }
  const uint8_t* p = m.semantic_input.data_ptr<uint8_t>();
  m.semantic.assign(p, p + m.semantic_input.numel());
  return m.semantic;
}

}  // namespace onav::policy
