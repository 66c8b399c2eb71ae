#include "agent/policy/policy.h"

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "agent/policy/policy_net.h"
#include "common/check.h"

namespace onav::policy {

using nlohmann::json;

void validate(const PolicyOptions& o) {
  if (o.num_actions != 4 && o.num_actions != 6)
    throw Error("policy: num_actions is " + std::to_string(o.num_actions) + "; it must be 4 or 6");
  if (o.auxiliary_beliefs && o.beliefs.empty()) throw Error("policy: beliefs is empty; name at least one");
  // beliefs: known names, no repeats, in all_beliefs() order
  const std::vector<std::string>& all = all_beliefs();
  long last = -1;
  for (const std::string& b : o.beliefs) {
    const auto it = std::find(all.begin(), all.end(), b);
    if (it == all.end()) throw Error("policy: unknown belief '" + b + "'");
    const long i = it - all.begin();
    if (i <= last) throw Error("policy: belief '" + b + "' repeated or out of order");
    last = i;
  }
  if (o.belief_size <= 0 || o.single_belief_size <= 0) throw Error("policy: belief sizes must be positive");
  if (o.height < 64 || o.width < 64)
    throw Error("policy: frames of " + std::to_string(o.height) + "x" + std::to_string(o.width) +
                " are too small (at least 64x64)");
  if (o.dropout < 0 || o.dropout >= 1) throw Error("policy: dropout must be in [0, 1)");
  if (!(o.depth_scale > 0) || o.depth_scale > 1e3) throw Error("policy: depth_scale must be in (0, 1000]");
}

std::string to_json(const PolicyOptions& o) {
  const json j = {{"num_actions", o.num_actions},
                  {"tethered", o.tethered},
                  {"auxiliary_beliefs", o.auxiliary_beliefs},
                  {"beliefs", o.beliefs},
                  {"sge", o.sge},
                  {"goal_mask", o.goal_mask},
                  {"belief_size", o.belief_size},
                  {"single_belief_size", o.single_belief_size},
                  {"height", o.height},
                  {"width", o.width},
                  {"dropout", o.dropout},
                  {"depth_scale", o.depth_scale}};
  return j.dump();
}

PolicyOptions policy_options_from_json(const std::string& text, const std::string& source) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw Error(source + ": the policy configuration is not JSON: " + e.what());
  }
  if (!j.is_object()) throw Error(source + ": the policy configuration is not a JSON object");
  PolicyOptions o;
  auto get = [&](const char* key, auto* value) {
    if (!j.contains(key)) throw Error(source + ": the policy configuration lacks '" + key + "'");
    try {
      j.at(key).get_to(*value);
    } catch (const json::exception&) {
      throw Error(source + ": the policy configuration's '" + key + "' has the wrong type");
    }
  };
  get("num_actions", &o.num_actions);
  get("tethered", &o.tethered);
  get("auxiliary_beliefs", &o.auxiliary_beliefs);
  get("beliefs", &o.beliefs);
  get("sge", &o.sge);
  get("belief_size", &o.belief_size);
  get("single_belief_size", &o.single_belief_size);
  get("height", &o.height);
  get("width", &o.width);
  get("dropout", &o.dropout);
  // checkpoints written before goal_mask existed have the paper's 8 channels
  if (j.contains("goal_mask")) get("goal_mask", &o.goal_mask);
  // checkpoints written before depth_scale existed fed the normalised depth as it is
  if (j.contains("depth_scale")) get("depth_scale", &o.depth_scale);
  else o.depth_scale = 1.0;
  try {
    validate(o);
  } catch (const Error& e) {
    throw Error(source + ": " + e.what());
  }
  return o;
}

std::vector<std::string> differences(const PolicyOptions& a, const PolicyOptions& b) {
  std::vector<std::string> d;
  auto join = [](const std::vector<std::string>& v) {
    std::string s = "[";
    for (size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + v[i];
    return s + "]";
  };
  auto num = [](double x) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", x);
    return std::string(buf);
  };
  auto flag = [](bool x) { return std::string(x ? "true" : "false"); };
  if (a.num_actions != b.num_actions) d.push_back("num_actions: " + num(a.num_actions) + " vs " + num(b.num_actions));
  if (a.tethered != b.tethered) d.push_back("tethered: " + flag(a.tethered) + " vs " + flag(b.tethered));
  if (a.auxiliary_beliefs != b.auxiliary_beliefs)
    d.push_back("auxiliary_beliefs: " + flag(a.auxiliary_beliefs) + " vs " + flag(b.auxiliary_beliefs));
  if (a.beliefs != b.beliefs) d.push_back("beliefs: " + join(a.beliefs) + " vs " + join(b.beliefs));
  if (a.sge != b.sge) d.push_back("sge: " + flag(a.sge) + " vs " + flag(b.sge));
  if (a.goal_mask != b.goal_mask) d.push_back("goal_mask: " + flag(a.goal_mask) + " vs " + flag(b.goal_mask));
  if (a.belief_size != b.belief_size) d.push_back("belief_size: " + num(a.belief_size) + " vs " + num(b.belief_size));
  if (a.single_belief_size != b.single_belief_size)
    d.push_back("single_belief_size: " + num(a.single_belief_size) + " vs " + num(b.single_belief_size));
  if (a.height != b.height || a.width != b.width)
    d.push_back("frame: " + num(a.height) + "x" + num(a.width) + " vs " + num(b.height) + "x" + num(b.width));
  if (a.dropout != b.dropout) d.push_back("dropout: " + num(a.dropout) + " vs " + num(b.dropout));
  if (a.depth_scale != b.depth_scale)
    d.push_back("depth_scale: " + num(a.depth_scale) + " vs " + num(b.depth_scale));
  return d;
}

int64_t count_parameters(const PolicyOptions& options) { return count_trainable(*PolicyNet(options)); }

std::string describe(const PolicyOptions& o) {
  const PolicyNet net(o);
  std::string s;
  char line[256];
  std::snprintf(line, sizeof line, "policy: %d actions, %s, %s, SGE %s, %dx%d frames, depth x %g\n", o.num_actions,
                o.tethered ? "tethered (head_act + head_tether)" : "one actor-critic head",
                o.auxiliary_beliefs ? (std::to_string(o.beliefs.size()) + " beliefs of " +
                                       std::to_string(o.belief_size) + " fused by attention")
                                          .c_str()
                                    : ("one GRU of " + std::to_string(o.single_belief_size)).c_str(),
                o.sge ? "on" : "off", o.height, o.width, o.depth_scale);
  s += line;
  std::snprintf(line, sizeof line,
                "visual: [r,g,b,d] running mean/var, semantic Embedding(42, 4)%s, input %d x %d x %d, "
                "avg-pool (2,3), half-width ResNet-18 (GroupNorm 16), compression conv 256->128, fc -> %d\n",
                o.goal_mask ? ", goal mask" : "", o.visual_channels(), o.height, o.width, o.belief_size);
  s += line;
  std::snprintf(line, sizeof line, "step embedding %d = vision %d | goal 32 | gps 3 | compass 1%s\n",
                o.step_embedding_size(), o.belief_size, o.sge ? " | SGE 1" : "");
  s += line;
  // the top-level modules, the visual encoder's parts below it
  for (const auto& child : net->named_children()) {
    std::snprintf(line, sizeof line, "  %-24s %10lld parameters\n", child.key().c_str(),
                  static_cast<long long>(count_trainable(*child.value())));
    s += line;
    if (child.key() != "visual") continue;
    for (const auto& part : child.value()->named_children()) {
      std::snprintf(line, sizeof line, "    %-22s %10lld parameters\n", part.key().c_str(),
                    static_cast<long long>(count_trainable(*part.value())));
      s += line;
    }
  }
  std::snprintf(line, sizeof line, "trainable parameters: %lld\n", static_cast<long long>(count_trainable(*net)));
  s += line;
  return s;
}

}  // namespace onav::policy
