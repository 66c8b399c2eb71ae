#include "agent/policy/policy_agent.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>

#include "agent/policy/checkpoint_net.h"
#include "common/categories.h"
#include "common/check.h"

namespace onav::policy {

namespace {

constexpr int kSegmenterClasses = 1 + kNumGoalCategories;  // void + the goal categories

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

std::vector<float> resize_area(const std::vector<float>& src, int width, int height, int out_width, int out_height) {
  ONAV_CHECK(src.size() == static_cast<size_t>(width) * height);
  std::vector<std::vector<std::pair<int, float>>> wx(static_cast<size_t>(out_width));
  for (int x = 0; x < out_width; ++x) wx[static_cast<size_t>(x)] = footprint(x, out_width, width);
  std::vector<float> out(static_cast<size_t>(out_width) * out_height);
  for (int y = 0; y < out_height; ++y) {
    const std::vector<std::pair<int, float>> wy = footprint(y, out_height, height);
    for (int x = 0; x < out_width; ++x) {
      double sum = 0;
      for (const auto& [sy, fy] : wy) {
        const float* row = src.data() + static_cast<size_t>(sy) * width;
        for (const auto& [sx, fx] : wx[static_cast<size_t>(x)]) sum += static_cast<double>(fy) * fx * row[sx];
      }
      out[static_cast<size_t>(y) * out_width + x] = static_cast<float>(sum);
    }
  }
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
  RedNet segmenter{nullptr};
  SegmenterInfo segmenter_info;
  torch::Tensor class_to_mpcat40;  // (22) int32: segmenter class -> mpcat40 id

  // the session, as reset() saw it
  client::SessionInfo session;
  bool begun = false;
  bool use_segmenter = false;

  // the episode
  torch::Tensor hidden, masks;
  at::Generator generator = at::detail::createCPUGenerator(0);

  // the last step
  std::vector<float> probabilities;
  float sge = 0;
  std::vector<int32_t> semantic;

  // the segmenter's prediction on the full frame, as mpcat40 ids (height x width)
  std::vector<int32_t> segment(const client::Observation& o) {
    torch::NoGradGuard no_grad;
    const int64_t h = o.height, w = o.width;
    torch::Tensor rgb = torch::from_blob(const_cast<uint8_t*>(o.rgb.data()), {1, h, w, 3}, torch::kUInt8)
                            .permute({0, 3, 1, 2})
                            .to(torch::kFloat32)
                            .div_(255.0);
    torch::Tensor depth = torch::from_blob(const_cast<float*>(o.depth.data()), {1, 1, h, w}, torch::kFloat32);
    // RedNet takes multiples of 32: pad by replicating the last row and column, then crop
    const int64_t ph = (32 - h % 32) % 32, pw = (32 - w % 32) % 32;
    if (ph || pw) {
      namespace F = torch::nn::functional;
      const F::PadFuncOptions pad = F::PadFuncOptions({0, pw, 0, ph}).mode(torch::kReplicate);
      rgb = F::pad(rgb, pad);
      depth = F::pad(depth, pad);
    }
    const torch::Tensor classes = segmenter->predict(rgb, depth).slice(1, 0, h).slice(2, 0, w);
    const torch::Tensor ids = class_to_mpcat40.index({classes.reshape({-1})}).contiguous();
    const int32_t* p = ids.data_ptr<int32_t>();
    return std::vector<int32_t>(p, p + ids.numel());
  }
};

PolicyAgent::PolicyAgent(const PolicyAgentOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.options = options;
  if (options.checkpoint.empty()) throw Error("--checkpoint: no policy checkpoint named");
  m.net = load_policy(options.checkpoint, &m.info);
  m.net->eval();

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
    m.segmenter = load_segmenter(options.segmenter, &m.segmenter_info);
    m.segmenter->eval();
    if (m.segmenter_info.segmenter.num_classes != kSegmenterClasses)
      throw Error(options.segmenter + ": the segmenter predicts " + std::to_string(m.segmenter_info.segmenter.num_classes) +
                  " classes; the agent needs " + std::to_string(kSegmenterClasses) + " (void + the 21 goal categories)");
    std::vector<int32_t> lut(kSegmenterClasses, mpcat40::kVoid);
    for (int c = 0; c < kNumGoalCategories; ++c) lut[static_cast<size_t>(1 + c)] = goal_category_mpcat40(c);
    m.class_to_mpcat40 = torch::tensor(lut, torch::kInt32);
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

int PolicyAgent::act(const client::Observation& o) {
  Impl& m = *impl_;
  const PolicyOptions& p = m.info.policy;
  const size_t pixels = static_cast<size_t>(o.width) * static_cast<size_t>(o.height);
  if (o.width <= 0 || o.height <= 0 || o.rgb.size() != 3 * pixels || o.depth.size() != pixels)
    throw Error("observation: " + size_text(o.width, o.height) + " with " + std::to_string(o.rgb.size()) +
                " rgb bytes and " + std::to_string(o.depth.size()) + " depth values");
  if (o.objectgoal < 0 || o.objectgoal >= kNumGoalCategories)
    throw Error("observation: objectgoal " + std::to_string(o.objectgoal) + " is not a goal category (0..20)");
  const int w = p.width, h = p.height;
  const bool same = o.width == w && o.height == h;

  // the frame at the network's size
  std::vector<uint8_t> rgb = same ? o.rgb : resize_nearest(o.rgb, o.width, o.height, 3, w, h);
  std::vector<float> depth = same ? o.depth : resize_area(o.depth, o.width, o.height, w, h);
  if (m.use_segmenter) {
    const std::vector<int32_t> full = m.segment(o);
    m.semantic = same ? full : resize_nearest(full, o.width, o.height, 1, w, h);
  } else {
    if (o.semantic.size() != pixels)
      throw Error("observation: the session promised semantics but the frame carries " +
                  std::to_string(o.semantic.size()) + " of " + std::to_string(pixels) + " pixels");
    m.semantic = same ? o.semantic : resize_nearest(o.semantic, o.width, o.height, 1, w, h);
  }
  m.sge = semantic_goal_fraction(m.semantic, o.objectgoal);

  // the network's input: the semantic input is mpcat40 - 1 (void -1), embedded after + 1
  torch::NoGradGuard no_grad;
  PolicyInput in;
  in.rgb = torch::from_blob(rgb.data(), {1, h, w, 3}, torch::kUInt8);
  in.depth = torch::from_blob(depth.data(), {1, h, w, 1}, torch::kFloat32);
  in.semantic = torch::from_blob(m.semantic.data(), {1, h, w}, torch::kInt32).to(torch::kInt64) - 1;
  in.goal = torch::full({1}, o.objectgoal, torch::kInt64);
  const std::array<float, 3> gps = network_gps(o);
  in.gps = torch::tensor({gps[0], gps[1], gps[2]}, torch::kFloat32).view({1, 3});
  in.compass = torch::full({1, 1}, o.compass, torch::kFloat32);
  in.sge = torch::full({1, 1}, m.sge, torch::kFloat32);

  const ActResult r = m.net->act(in, m.hidden, m.masks, m.options.greedy, m.head, m.generator);
  m.hidden = r.hidden;
  m.masks = torch::ones({1, 1});
  const torch::Tensor probs = r.probabilities.reshape({-1}).contiguous();
  m.probabilities.assign(probs.data_ptr<float>(), probs.data_ptr<float>() + probs.numel());
  return static_cast<int>(r.actions.item<int64_t>());
}

std::string PolicyAgent::describe() const {
  const Impl& m = *impl_;
  std::string s = "checkpoint " + m.options.checkpoint + " (" + std::to_string(m.info.policy.num_actions) + " actions" +
                  (m.info.policy.tethered ? ", tethered" : "") + ", " + std::to_string(m.info.frames) +
                  " frames), head " + (m.head == 0 ? "act" : "tether") + ", semantics from ";
  if (m.options.semantics == Semantics::kSegmenter)
    s += "segmenter " + m.options.segmenter + " (ResNet-" + std::to_string(m.segmenter_info.segmenter.backbone_depth) + ")";
  else
    s += "the server's ground truth";
  s += m.options.greedy ? ", greedy" : ", sampled, seed " + std::to_string(m.options.seed);
  return s;
}

const CheckpointInfo& PolicyAgent::checkpoint() const { return impl_->info; }
int PolicyAgent::head() const { return impl_->head; }
const std::vector<float>& PolicyAgent::last_probabilities() const { return impl_->probabilities; }
float PolicyAgent::last_sge() const { return impl_->sge; }
const std::vector<int32_t>& PolicyAgent::last_semantic() const { return impl_->semantic; }

}  // namespace onav::policy
