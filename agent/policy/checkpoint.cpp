#include "agent/policy/checkpoint.h"

#include <openssl/evp.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "agent/policy/checkpoint_net.h"
#include "common/categories.h"
#include "common/check.h"

namespace onav::policy {

namespace {

// the first line of a libtorch message (the rest is a C++ backtrace)
std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

// reads a module's own tensors and its children's, checking each name, shape and dtype
void read_module(torch::nn::Module& m, torch::serialize::InputArchive& archive, const std::string& prefix,
                 const std::string& path) {
  torch::NoGradGuard no_grad;
  std::set<std::string> expected = {"training"};  // the archive module's own flag
  auto read_tensor = [&](const std::string& key, torch::Tensor& target, bool is_buffer) {
    expected.insert(key);
    torch::Tensor t;
    if (!archive.try_read(key, t, is_buffer))
      throw Error(path + ": the weights lack '" + prefix + key + "' (" + shape_string(target.sizes()) + ")");
    if (t.sizes() != target.sizes())
      throw Error(path + ": '" + prefix + key + "' is " + shape_string(t.sizes()) + " in the checkpoint but " +
                  shape_string(target.sizes()) + " in the network");
    if (t.scalar_type() != target.scalar_type())
      throw Error(path + ": '" + prefix + key + "' is " + std::string(c10::toString(t.scalar_type())) +
                  " in the checkpoint but " + c10::toString(target.scalar_type()) + " in the network");
    target.copy_(t);
  };
  for (auto& p : m.named_parameters(/*recurse=*/false)) read_tensor(p.key(), p.value(), false);
  for (auto& b : m.named_buffers(/*recurse=*/false)) read_tensor(b.key(), b.value(), true);
  for (auto& child : m.named_children()) {
    expected.insert(child.key());
    torch::serialize::InputArchive nested;
    if (!archive.try_read(child.key(), nested))
      throw Error(path + ": the weights lack module '" + prefix + child.key() + "'");
    read_module(*child.value(), nested, prefix + child.key() + ".", path);
  }
  for (const std::string& key : archive.keys()) {
    if (!expected.count(key))
      throw Error(path + ": the weights hold '" + prefix + key + "', which the network does not have");
  }
}

// the archive's scalar entries
int64_t read_int(torch::serialize::InputArchive& archive, const char* key, const std::string& path) {
  c10::IValue v;
  if (!archive.try_read(key, v) || !v.isInt()) throw Error(path + ": no integer '" + std::string(key) + "'");
  return v.toInt();
}

std::string read_string(torch::serialize::InputArchive& archive, const char* key, const std::string& path) {
  c10::IValue v;
  if (!archive.try_read(key, v) || !v.isString()) throw Error(path + ": no string '" + std::string(key) + "'");
  return v.toStringRef();
}

// Loads an onav archive of either kind and reads its format version into `info`.
void load_archive(const std::string& path, torch::serialize::InputArchive* archive, ArchiveInfo* info) {
  if (!std::filesystem::is_regular_file(path)) throw Error(path + ": no such checkpoint file");
  try {
    archive->load_from(path);
  } catch (const c10::Error& e) {
    throw Error(path + ": not a readable checkpoint (truncated, or not a libtorch archive): " +
                first_line(e.what_without_backtrace()));
  }
  c10::IValue v;
  if (!archive->try_read("format_version", v) || !v.isInt())
    throw Error(path + ": no format_version: not an onav checkpoint");
  info->format_version = v.toInt();
  if (info->format_version > kCheckpointFormatVersion)
    throw Error(path + ": format version " + std::to_string(info->format_version) +
                " is newer than this build reads (" + std::to_string(kCheckpointFormatVersion) + ")");
  if (info->format_version < 1)
    throw Error(path + ": format version " + std::to_string(info->format_version) + " is not valid");
}

bool has_key(torch::serialize::InputArchive& archive, const char* key) {
  const std::vector<std::string> keys = archive.keys();
  return std::find(keys.begin(), keys.end(), key) != keys.end();
}

// Opens the archive and reads everything but the tensors into `info`; returns the
// architecture's JSON. `kind` is "policy" or "segmenter": an archive of the other kind is
// refused by name.
std::string open_archive(const std::string& path, const std::string& kind, torch::serialize::InputArchive* archive,
                         ArchiveInfo* info) {
  load_archive(path, archive, info);
  const auto has = [&](const char* key) { return has_key(*archive, key); };
  if (!has(kind.c_str())) {
    const char* other = kind == "policy" ? "segmenter" : "policy";
    if (has(other)) throw Error(path + ": this is a " + other + " checkpoint, not a " + kind + " one");
    throw Error(path + ": no '" + kind + "' configuration: not an onav " + kind + " checkpoint");
  }
  const std::string architecture = read_string(*archive, kind.c_str(), path);
  info->training = read_string(*archive, "training", path);
  info->frames = read_int(*archive, "frames", path);
  info->has_optimizer = has("optimizer");
  return architecture;
}

PlayRule play_rule_from_json(const std::string& text, const std::string& path) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (!j.is_object() || !j.contains("stop_threshold") || !j["stop_threshold"].is_number())
    throw Error(path + ": its play rule is not {\"stop_threshold\": P, \"chosen\": \"...\"}: " + text);
  PlayRule rule;
  rule.stop_threshold = j["stop_threshold"].get<double>();
  if (!(rule.stop_threshold > 0 && rule.stop_threshold <= 1))
    throw Error(path + ": its play rule's stop_threshold " + std::to_string(rule.stop_threshold) + " is not in (0, 1]");
  if (j.contains("chosen") && j["chosen"].is_string()) rule.chosen = j["chosen"].get<std::string>();
  return rule;
}

std::string play_rule_json(const PlayRule& rule) {
  return nlohmann::json{{"stop_threshold", rule.stop_threshold}, {"chosen", rule.chosen}}.dump();
}

CheckpointInfo open_checkpoint(const std::string& path, torch::serialize::InputArchive* archive) {
  CheckpointInfo info;
  info.policy = policy_options_from_json(open_archive(path, "policy", archive, &info), path);
  if (has_key(*archive, "play")) info.play = play_rule_from_json(read_string(*archive, "play", path), path);
  return info;
}

SegmenterInfo open_segmenter(const std::string& path, torch::serialize::InputArchive* archive) {
  SegmenterInfo info;
  info.segmenter = segmenter_options_from_json(open_archive(path, "segmenter", archive, &info), path);
  return info;
}

// Writes an archive whose header names `kind` with the `architecture` JSON, through a
// temporary beside the file and a rename: a reader never sees half a checkpoint.
void write_archive(const std::string& path, const std::string& kind, const std::string& architecture,
                   const torch::nn::Module& net, const std::string& training, int64_t frames,
                   const torch::optim::Optimizer* optimizer, const ArchiveExtraWriter& extra = {},
                   const std::string& play = "") {
  torch::serialize::OutputArchive archive;
  archive.write("format_version", c10::IValue(kCheckpointFormatVersion));
  archive.write(kind, c10::IValue(architecture));
  archive.write("training", c10::IValue(training));
  archive.write("frames", c10::IValue(frames));
  if (!play.empty()) archive.write("play", c10::IValue(play));
  torch::serialize::OutputArchive weights(archive.compilation_unit());
  net.save(weights);
  archive.write("weights", weights);
  if (optimizer) {
    torch::serialize::OutputArchive state(archive.compilation_unit());
    optimizer->save(state);
    archive.write("optimizer", state);
  }
  if (extra) extra(&archive);
  const std::string tmp = path + ".tmp";
  try {
    archive.save_to(tmp);
  } catch (const c10::Error& e) {
    throw Error(path + ": cannot write the checkpoint: " + first_line(e.what_without_backtrace()));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw Error(path + ": cannot write the checkpoint: " + ec.message());
}

// Reads the weights into `net`, and the optimiser state when both are there; then counts and
// hashes what was read into `info`.
void read_weights(const std::string& path, torch::serialize::InputArchive& archive, torch::nn::Module& net,
                  torch::optim::Optimizer* optimizer, ArchiveInfo* info) {
  const bool has_optimizer = info->has_optimizer;
  torch::serialize::InputArchive weights;
  if (!archive.try_read("weights", weights)) throw Error(path + ": no 'weights'");
  read_module(net, weights, "", path);
  if (optimizer && has_optimizer) {
    torch::serialize::InputArchive state;
    archive.read("optimizer", state);
    try {
      optimizer->load(state);
    } catch (const c10::Error& e) {
      throw Error(path + ": the optimiser state does not fit the optimiser: " + first_line(e.what_without_backtrace()));
    }
  }
  info->parameters = count_trainable(net);
  info->weights_sha256 = weights_sha256(net);
}

// The lines every checkpoint's description ends with.
std::string describe_archive(const ArchiveInfo& info) {
  std::string s = "format version: " + std::to_string(info.format_version) + "\n";
  s += "frames: " + std::to_string(info.frames) + "\n";
  s += "training: " + info.training + "\n";
  s += std::string("optimizer state: ") + (info.has_optimizer ? "yes" : "no") + "\n";
  s += "weights_sha256: " + info.weights_sha256 + "\n";
  return s;
}

}  // namespace

std::map<std::string, torch::Tensor> named_tensors(const torch::nn::Module& module) {
  std::map<std::string, torch::Tensor> tensors;
  for (const auto& p : module.named_parameters(/*recurse=*/true)) tensors.emplace(p.key(), p.value());
  for (const auto& b : module.named_buffers(/*recurse=*/true)) tensors.emplace(b.key(), b.value());
  return tensors;
}

std::string shape_string(c10::IntArrayRef sizes) {
  std::string s = "[";
  for (size_t i = 0; i < sizes.size(); ++i) s += (i ? ", " : "") + std::to_string(sizes[i]);
  return s + "]";
}

std::string weights_sha256(const torch::nn::Module& module) {
  const std::map<std::string, torch::Tensor> tensors = named_tensors(module);

  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), &EVP_MD_CTX_free);
  ONAV_CHECK(ctx && EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) == 1);
  auto feed = [&](const void* data, size_t n) { ONAV_CHECK(EVP_DigestUpdate(ctx.get(), data, n) == 1); };
  for (const auto& [name, tensor] : tensors) {
    const torch::Tensor t = tensor.detach().to(torch::kCPU).contiguous();
    const std::string dtype = c10::toString(t.scalar_type());
    feed(name.c_str(), name.size() + 1);
    feed(dtype.c_str(), dtype.size() + 1);
    for (const int64_t s : t.sizes()) {
      unsigned char le[8];
      for (int i = 0; i < 8; ++i) le[i] = static_cast<unsigned char>(static_cast<uint64_t>(s) >> (8 * i));
      feed(le, 8);
    }
    feed(t.data_ptr(), t.numel() * t.element_size());
  }
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  ONAV_CHECK(EVP_DigestFinal_ex(ctx.get(), digest, &n) == 1);
  std::string hex;
  char buf[3];
  for (unsigned int i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof buf, "%02x", digest[i]);
    hex += buf;
  }
  return hex;
}

void save_checkpoint(const std::string& path, const PolicyNet& net, const std::string& training, int64_t frames,
                     const torch::optim::Optimizer* optimizer, const ArchiveExtraWriter& extra, const PlayRule& play) {
  write_archive(path, "policy", to_json(net->options()), *net, training, frames, optimizer, extra,
                play.recorded() ? play_rule_json(play) : "");
}

CheckpointInfo load_checkpoint(const std::string& path, PolicyNet net, torch::optim::Optimizer* optimizer,
                               const ArchiveExtraReader& extra) {
  torch::serialize::InputArchive archive;
  CheckpointInfo info = open_checkpoint(path, &archive);

  // the architecture first, so a mismatch is named by its option rather than by a tensor
  const std::vector<std::string> diff = differences(info.policy, net->options());
  if (!diff.empty()) {
    std::string s;
    for (const std::string& d : diff) s += (s.empty() ? "" : "; ") + d;
    throw Error(path + ": the checkpoint's architecture does not match the network's (checkpoint vs network): " + s);
  }
  read_weights(path, archive, *net, optimizer, &info);
  if (extra) extra(&archive);
  return info;
}

PolicyNet load_policy(const std::string& path, CheckpointInfo* info) {
  // one read of the file: the network is built from the header it was opened with
  torch::serialize::InputArchive archive;
  CheckpointInfo loaded = open_checkpoint(path, &archive);
  PolicyNet net(loaded.policy);
  read_weights(path, archive, *net, nullptr, &loaded);
  if (info) *info = loaded;
  return net;
}

CheckpointInfo read_checkpoint_info(const std::string& path) {
  CheckpointInfo info;
  load_policy(path, &info);
  return info;
}

CheckpointInfo write_initial_checkpoint(const std::string& path, const PolicyOptions& options, uint64_t seed) {
  const PolicyNet net = make_policy_net(options, seed);
  save_checkpoint(path, net, "{\"init_seed\": " + std::to_string(seed) + "}", 0);
  return read_checkpoint_info(path);
}

std::string describe(const CheckpointInfo& info) {
  char rule[64];
  std::snprintf(rule, sizeof rule, "STOP at p >= %g only", info.play.stop_threshold);
  const std::string play = info.play.recorded()
                               ? std::string(rule) + (info.play.chosen.empty() ? "" : " (" + info.play.chosen + ")")
                               : "none recorded (the paper's sampling)";
  return describe(info.policy) + describe_archive(info) + "play rule: " + play + "\n";
}

void save_segmenter(const std::string& path, const RedNet& net, const std::string& training, int64_t frames,
                    const torch::optim::Optimizer* optimizer) {
  write_archive(path, "segmenter", to_json(net->options()), *net, training, frames, optimizer);
}

SegmenterInfo load_segmenter_checkpoint(const std::string& path, RedNet net, torch::optim::Optimizer* optimizer) {
  torch::serialize::InputArchive archive;
  SegmenterInfo info = open_segmenter(path, &archive);
  const SegmenterOptions& have = net->options();
  if (to_json(info.segmenter) != to_json(have))
    throw Error(path + ": the checkpoint's segmenter (" + to_json(info.segmenter) + ") does not match the network's (" +
                to_json(have) + ")");
  read_weights(path, archive, *net, optimizer, &info);
  return info;
}

RedNet load_segmenter(const std::string& path, SegmenterInfo* info) {
  torch::serialize::InputArchive archive;
  SegmenterInfo loaded = open_segmenter(path, &archive);
  RedNet net(loaded.segmenter);
  read_weights(path, archive, *net, nullptr, &loaded);
  if (info) *info = loaded;
  return net;
}

bool is_segmenter_checkpoint(const std::string& path) {
  torch::serialize::InputArchive archive;
  ArchiveInfo info;
  load_archive(path, &archive, &info);
  if (has_key(archive, "segmenter")) return true;
  if (has_key(archive, "policy")) return false;
  throw Error(path + ": neither a 'policy' nor a 'segmenter' configuration: not an onav checkpoint");
}

GoalSegmenter load_goal_segmenter(const std::string& path) {
  constexpr int kClasses = 1 + kNumGoalCategories;
  GoalSegmenter g;
  g.net = load_segmenter(path, &g.info);
  g.net->eval();
  if (g.info.segmenter.num_classes != kClasses)
    throw Error(path + ": the segmenter predicts " + std::to_string(g.info.segmenter.num_classes) +
                " classes; the agent needs " + std::to_string(kClasses) + " (void + the 21 goal categories)");
  std::vector<int32_t> lut(kClasses, mpcat40::kVoid);
  for (int c = 0; c < kNumGoalCategories; ++c) lut[static_cast<size_t>(1 + c)] = goal_category_mpcat40(c);
  g.class_to_mpcat40 = torch::tensor(lut, torch::kInt32);
  return g;
}

SegmenterInfo read_segmenter_info(const std::string& path) {
  SegmenterInfo info;
  load_segmenter(path, &info);
  return info;
}

SegmenterInfo write_initial_segmenter(const std::string& path, const SegmenterOptions& options, uint64_t seed) {
  torch::manual_seed(seed);
  const RedNet net(options);
  save_segmenter(path, net, "{\"init_seed\": " + std::to_string(seed) + "}", 0);
  return read_segmenter_info(path);
}

std::string describe(const SegmenterInfo& info) {
  const SegmenterOptions& o = info.segmenter;
  std::string s = "segmenter: RedNet, ResNet-" + std::to_string(o.backbone_depth) + " RGB and depth encoders (base " +
                  std::to_string(o.base_channels) + " channels), " + std::to_string(o.num_classes) +
                  " classes (0 void, 1 + goal category), segmenting at " + std::to_string(o.input_width) + "x" +
                  std::to_string(o.input_height) + "\n";
  s += "trainable parameters: " + std::to_string(info.parameters) + "\n";
  return s + describe_archive(info);
}

}  // namespace onav::policy
