#include "trainer/config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "common/check.h"

namespace onav::trainer {

namespace fs = std::filesystem;

namespace {

// one leaf of the merged configuration: its value and where it was set
struct Entry {
  YAML::Node node;
  std::string file;
  int line = 0;
};
using Entries = std::map<std::string, Entry>;

std::string where(const Entry& e) { return e.file + ":" + std::to_string(e.line + 1); }

// flattens nested maps into dotted keys; later files (children) overwrite earlier ones
void flatten(const YAML::Node& node, const std::string& prefix, const std::string& file, Entries* out) {
  for (const auto& kv : node) {
    if (prefix.empty() && kv.first.as<std::string>() == "extends") continue;  // read by load_chain
    const std::string key = prefix + kv.first.as<std::string>();
    if (kv.second.IsMap()) {
      flatten(kv.second, key + ".", file, out);
    } else {
      (*out)[key] = Entry{kv.second, file, kv.second.Mark().line};
    }
  }
}

YAML::Node parse(const std::string& text, const std::string& file) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(file + ": not valid YAML: " + e.what());
  }
  if (!root.IsMap()) throw Error(file + ": the configuration is not a YAML mapping of keys");
  return root;
}

// reads `path` and what it extends (each file at most once in a chain)
void load_chain(const fs::path& path, std::vector<std::string>* seen, Entries* out) {
  const std::string file = path.string();
  if (std::find(seen->begin(), seen->end(), fs::weakly_canonical(path).string()) != seen->end())
    throw Error(file + ": extends itself (through " + std::to_string(seen->size()) + " files)");
  seen->push_back(fs::weakly_canonical(path).string());
  if (!fs::is_regular_file(path)) throw Error(file + ": no such configuration file");
  YAML::Node root;
  try {
    root = YAML::LoadFile(file);
  } catch (const YAML::Exception& e) {
    throw Error(file + ": not valid YAML: " + e.what());
  }
  if (!root.IsMap()) throw Error(file + ": the configuration is not a YAML mapping of keys");
  if (root["extends"]) {
    const YAML::Node base = root["extends"];
    if (!base.IsScalar()) throw Error(file + ": key 'extends': a file name is expected");
    load_chain(path.parent_path() / base.as<std::string>(), seen, out);
  }
  flatten(root, "", file, out);
}

// ---- the fields ---------------------------------------------------------------------------

// A field reads its value from a node (throwing a reason) and writes it to an emitter.
struct Field {
  std::string key;
  std::function<void(const YAML::Node&, TrainConfig*)> read;
  std::function<void(const TrainConfig&, YAML::Emitter*)> write;
  std::function<void(const TrainConfig&, nlohmann::json*)> json;
};

template <typename T>
T scalar(const YAML::Node& n, const char* what) {
  if (!n.IsScalar()) throw std::string("a ") + what + " is expected";
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    throw std::string("'") + n.as<std::string>() + "' is not a " + what;
  }
}

template <>
bool scalar<bool>(const YAML::Node& n, const char* what) {
  if (!n.IsScalar()) throw std::string("a ") + what + " is expected";
  const std::string s = n.as<std::string>();
  if (s == "true") return true;
  if (s == "false") return false;
  throw std::string("'") + s + "' is not a " + what + " (true or false)";
}

std::vector<std::string> names(const YAML::Node& n) {
  if (!n.IsSequence()) throw std::string("a list of names is expected");
  std::vector<std::string> v;
  for (const auto& x : n) v.push_back(scalar<std::string>(x, "name"));
  return v;
}

// fields by member pointer
template <typename T, typename Get>
Field field(const std::string& key, Get get, const char* what) {
  Field f;
  f.key = key;
  f.read = [get, what](const YAML::Node& n, TrainConfig* c) { get(*c) = scalar<T>(n, what); };
  f.write = [get](const TrainConfig& c, YAML::Emitter* e) {
    *e << get(const_cast<TrainConfig&>(c));
  };
  f.json = [key, get](const TrainConfig& c, nlohmann::json* j) {
    (*j)[nlohmann::json::json_pointer("/" + [&] {
      std::string p = key;
      std::replace(p.begin(), p.end(), '.', '/');
      return p;
    }())] = get(const_cast<TrainConfig&>(c));
  };
  return f;
}

template <typename Get>
Field list_field(const std::string& key, Get get) {
  Field f;
  f.key = key;
  f.read = [get](const YAML::Node& n, TrainConfig* c) { get(*c) = names(n); };
  f.write = [get](const TrainConfig& c, YAML::Emitter* e) {
    *e << YAML::Flow << get(const_cast<TrainConfig&>(c));
  };
  f.json = [key, get](const TrainConfig& c, nlohmann::json* j) {
    std::string p = key;
    std::replace(p.begin(), p.end(), '.', '/');
    (*j)[nlohmann::json::json_pointer("/" + p)] = get(const_cast<TrainConfig&>(c));
  };
  return f;
}

// a string field restricted to `choices`
template <typename Get>
Field choice_field(const std::string& key, Get get, std::vector<std::string> choices) {
  Field f = field<std::string>(key, get, "name");
  f.read = [get, choices](const YAML::Node& n, TrainConfig* c) {
    const std::string s = scalar<std::string>(n, "name");
    if (std::find(choices.begin(), choices.end(), s) == choices.end()) {
      std::string all;
      for (const std::string& x : choices) all += (all.empty() ? "" : ", ") + x;
      throw "'" + s + "' is not one of " + all;
    }
    get(*c) = s;
  };
  return f;
}

const std::vector<Field>& fields() {
  static const std::vector<Field> kFields = [] {
    std::vector<Field> f;
#define ONAV_FIELD(T, key, member, what) \
  f.push_back(field<T>(key, [](TrainConfig& c) -> T& { return c.member; }, what))
    ONAV_FIELD(uint64_t, "run.seed", seed, "non-negative integer");
    ONAV_FIELD(int64_t, "run.frames", frames, "integer");
    ONAV_FIELD(int, "run.checkpoint_every", checkpoint_every, "integer");
    ONAV_FIELD(std::string, "run.split", split, "path");
    f.push_back(choice_field("run.semantics", [](TrainConfig& c) -> std::string& { return c.semantics; },
                             {"ground_truth", "predicted"}));
    ONAV_FIELD(std::string, "run.segmenter", segmenter, "path");
    ONAV_FIELD(std::string, "run.warm_start", warm_start, "path");
    ONAV_FIELD(int, "run.threads", threads, "integer");
    ONAV_FIELD(int, "run.max_episode_steps", max_episode_steps, "integer");

    ONAV_FIELD(int, "policy.num_actions", policy.num_actions, "integer");
    ONAV_FIELD(bool, "policy.tethered", policy.tethered, "boolean");
    ONAV_FIELD(bool, "policy.auxiliary_beliefs", policy.auxiliary_beliefs, "boolean");
    f.push_back(list_field("policy.beliefs", [](TrainConfig& c) -> std::vector<std::string>& { return c.policy.beliefs; }));
    ONAV_FIELD(bool, "policy.sge", policy.sge, "boolean");
    ONAV_FIELD(bool, "policy.goal_mask", policy.goal_mask, "boolean");
    ONAV_FIELD(int, "policy.belief_size", policy.belief_size, "integer");
    ONAV_FIELD(int, "policy.single_belief_size", policy.single_belief_size, "integer");
    ONAV_FIELD(int, "policy.height", policy.height, "integer");
    ONAV_FIELD(int, "policy.width", policy.width, "integer");
    ONAV_FIELD(double, "policy.dropout", policy.dropout, "number");
    ONAV_FIELD(double, "policy.depth_scale", policy.depth_scale, "number");

    ONAV_FIELD(bool, "reward.shaped", reward.shaped, "boolean");
    ONAV_FIELD(double, "reward.slack", reward.slack, "number");
    ONAV_FIELD(bool, "reward.exploration", reward.exploration, "boolean");
    ONAV_FIELD(double, "reward.exploration_scale", reward.exploration_scale, "number");
    ONAV_FIELD(double, "reward.exploration_decay", reward.exploration_decay, "number");
    ONAV_FIELD(double, "reward.success", reward.success, "number");
    ONAV_FIELD(double, "reward.distance", reward.distance, "number");
    ONAV_FIELD(double, "reward.voxel_size", reward.voxel_size, "number");
    ONAV_FIELD(double, "reward.cell_size", reward.cell_size, "number");
    {
      Field r;
      r.key = "reward.voxel_rounding";
      r.read = [](const YAML::Node& n, TrainConfig* c) {
        const std::string s = scalar<std::string>(n, "name");
        if (s == "floor") c->reward.rounding = VoxelRounding::kFloor;
        else if (s == "truncate") c->reward.rounding = VoxelRounding::kTruncate;
        else throw "'" + s + "' is not one of floor, truncate";
      };
      auto name = [](const TrainConfig& c) {
        return std::string(c.reward.rounding == VoxelRounding::kFloor ? "floor" : "truncate");
      };
      r.write = [name](const TrainConfig& c, YAML::Emitter* e) { *e << name(c); };
      r.json = [name](const TrainConfig& c, nlohmann::json* j) { (*j)["reward"]["voxel_rounding"] = name(c); };
      f.push_back(r);
    }

    f.push_back(list_field("aux.tasks", [](TrainConfig& c) -> std::vector<std::string>& { return c.aux.tasks; }));
#define ONAV_TASK(name)                                                              \
  ONAV_FIELD(int, "aux." #name ".k", aux.name.k, "integer");                        \
  ONAV_FIELD(double, "aux." #name ".beta", aux.name.beta, "number");                \
  ONAV_FIELD(double, "aux." #name ".p", aux.name.p, "number")
    ONAV_TASK(cpca_short);
    ONAV_TASK(cpca_long);
    ONAV_TASK(pbl);
    ONAV_TASK(gid);
    ONAV_TASK(adp);
    ONAV_TASK(coverage);
#undef ONAV_TASK
    ONAV_FIELD(double, "aux.dropout", aux.dropout, "number");
    ONAV_FIELD(double, "aux.pbl_phi_norm", aux.pbl_phi_norm, "number");
    ONAV_FIELD(double, "aux.pbl_prediction_norm", aux.pbl_prediction_norm, "number");

    ONAV_FIELD(int, "ppo.envs", ppo.envs, "integer");
    ONAV_FIELD(int, "ppo.rollout", ppo.rollout, "integer");
    ONAV_FIELD(int, "ppo.epochs", ppo.epochs, "integer");
    ONAV_FIELD(int, "ppo.minibatches", ppo.minibatches, "integer");
    ONAV_FIELD(double, "ppo.lr", ppo.lr, "number");
    ONAV_FIELD(double, "ppo.adam_eps", ppo.adam_eps, "number");
    ONAV_FIELD(double, "ppo.clip", ppo.clip, "number");
    ONAV_FIELD(double, "ppo.value_clip", ppo.value_clip, "number");
    ONAV_FIELD(double, "ppo.value_coef", ppo.value_coef, "number");
    ONAV_FIELD(double, "ppo.entropy_coef", ppo.entropy_coef, "number");
    ONAV_FIELD(double, "ppo.attention_entropy_coef", ppo.attention_entropy_coef, "number");
    ONAV_FIELD(double, "ppo.gamma", ppo.gamma, "number");
    ONAV_FIELD(double, "ppo.lambda", ppo.lambda, "number");
    ONAV_FIELD(double, "ppo.max_grad_norm", ppo.max_grad_norm, "number");
    ONAV_FIELD(int64_t, "ppo.critic_warmup_frames", ppo.critic_warmup_frames, "integer");
    ONAV_FIELD(int64_t, "ppo.actor_ramp_frames", ppo.actor_ramp_frames, "integer");

    ONAV_FIELD(int64_t, "tether.switch_frames", tether.switch_frames, "integer");

    ONAV_FIELD(bool, "bc.enabled", bc.enabled, "boolean");
    ONAV_FIELD(double, "bc.teacher_forcing", bc.teacher_forcing, "number");
    ONAV_FIELD(int, "bc.look_around", bc.look_around, "integer");
    ONAV_FIELD(double, "bc.stop_threshold", bc.stop_threshold, "number");
    ONAV_FIELD(double, "bc.inflection_weight", bc.inflection_weight, "number");
    ONAV_FIELD(std::string, "bc.demos", bc.demos, "path");

    ONAV_FIELD(int64_t, "eval.every_frames", eval.every_frames, "integer");
    ONAV_FIELD(int, "eval.max_episodes", eval.max_episodes, "integer");
    ONAV_FIELD(int, "eval.max_steps", eval.max_steps, "integer");
    ONAV_FIELD(bool, "eval.greedy", eval.greedy, "boolean");
    ONAV_FIELD(double, "eval.stop_threshold", eval.stop_threshold, "number");
    f.push_back(choice_field("eval.episodes", [](TrainConfig& c) -> std::string& { return c.eval.episodes; },
                             {"val", "train"}));
    f.push_back(choice_field("eval.head", [](TrainConfig& c) -> std::string& { return c.eval.head; },
                             {"auto", "act", "tether"}));
#undef ONAV_FIELD
    return f;
  }();
  return kFields;
}

// checks that hold between fields; throws "key: reason"
void validate(const TrainConfig& c, const std::function<void(const std::string&, const std::string&)>& fail) {
  if (c.frames <= 0) fail("run.frames", "must be positive");
  if (c.checkpoint_every <= 0) fail("run.checkpoint_every", "must be positive (updates)");
  if (c.threads <= 0) fail("run.threads", "must be positive");
  if (c.max_episode_steps <= 0) fail("run.max_episode_steps", "must be positive");
  if (c.semantics == "predicted" && c.segmenter.empty())
    fail("run.segmenter", "predicted semantics need a segmenter checkpoint (onav-train segmenter): name it");
  if (c.semantics != "predicted" && !c.segmenter.empty())
    fail("run.segmenter", "a segmenter is named but run.semantics is " + c.semantics + "; set it to predicted or drop it");
  try {
    policy::validate(c.policy);
  } catch (const Error& e) {
    fail("policy", e.what());
  }
  const auto& beliefs = c.policy.beliefs;
  for (const std::string& t : c.aux.tasks) {
    if (!c.policy.auxiliary_beliefs)
      fail("aux.tasks", "the single-belief network (policy.auxiliary_beliefs: false) has no auxiliary task; "
                        "use an empty list");
    if (std::find(beliefs.begin(), beliefs.end(), t) == beliefs.end())
      fail("aux.tasks", "'" + t + "' is not one of policy.beliefs");
  }
  for (const std::string& name : policy::all_beliefs()) {
    const AuxTaskConfig& t = c.aux.task(name);
    if (t.k < 1) fail("aux." + name + ".k", "must be at least 1");
    if (t.beta < 0) fail("aux." + name + ".beta", "must not be negative");
    if (t.p <= 0 || t.p > 1) fail("aux." + name + ".p", "must be in (0, 1]");
  }
  if (c.aux.dropout < 0 || c.aux.dropout >= 1) fail("aux.dropout", "must be in [0, 1)");
  if (!(c.reward.distance >= 0)) fail("reward.distance", "must be a non-negative number (0: off)");
  if (!c.reward.shaped && c.reward.distance != 0)
    fail("reward.distance", "the sparse reward (reward.shaped: false) pays success only; drop the distance term");
  if (!c.reward.shaped && c.warm_start.empty())
    fail("run.warm_start", "sparse-reward fine-tuning starts from a trained checkpoint: name it");
  if (!c.reward.shaped && c.policy.tethered)
    fail("reward.shaped", "the sparse reward trains one head; a tethered policy needs the shaped reward");
  if (c.reward.voxel_size <= 0) fail("reward.voxel_size", "must be positive");
  if (c.reward.cell_size <= 0) fail("reward.cell_size", "must be positive");
  const PpoConfig& p = c.ppo;
  if (p.envs < 1) fail("ppo.envs", "must be at least 1");
  if (p.rollout < 2) fail("ppo.rollout", "must be at least 2");
  if (p.epochs < 1) fail("ppo.epochs", "must be at least 1");
  if (p.minibatches < 1 || p.envs % p.minibatches != 0)
    fail("ppo.minibatches", "must divide ppo.envs (" + std::to_string(p.envs) + ")");
  if (p.lr <= 0) fail("ppo.lr", "must be positive");
  if (p.adam_eps <= 0) fail("ppo.adam_eps", "must be positive");
  if (p.clip <= 0) fail("ppo.clip", "must be positive");
  if (p.value_clip <= 0) fail("ppo.value_clip", "must be positive");
  if (p.gamma <= 0 || p.gamma > 1) fail("ppo.gamma", "must be in (0, 1]");
  if (p.lambda < 0 || p.lambda > 1) fail("ppo.lambda", "must be in [0, 1]");
  if (p.max_grad_norm <= 0) fail("ppo.max_grad_norm", "must be positive");
  if (p.critic_warmup_frames < 0) fail("ppo.critic_warmup_frames", "must not be negative");
  if (p.actor_ramp_frames < 0) fail("ppo.actor_ramp_frames", "must not be negative");
  if ((p.critic_warmup_frames > 0 || p.actor_ramp_frames > 0) && c.warm_start.empty())
    fail("run.warm_start", "the critic warm-up and the actor's ramp follow a warm start (a behaviour-cloned "
                           "checkpoint): name it");
  if (c.bc.teacher_forcing < 0 || c.bc.teacher_forcing > 1) fail("bc.teacher_forcing", "must be in [0, 1]");
  if (c.bc.inflection_weight < 1) fail("bc.inflection_weight", "must be at least 1");
  if (!c.bc.demos.empty() && c.bc.teacher_forcing != 1)
    fail("bc.demos", "recorded demonstrations are replayed as they were: bc.teacher_forcing must be 1 (DAgger "
                     "needs the live oracle: leave bc.demos empty)");
  if (c.bc.look_around < 0) fail("bc.look_around", "must not be negative (0: the oracle labels every step)");
  if (c.bc.look_around > 0 && !c.bc.enabled)
    fail("bc.look_around", "labels behaviour cloning's steps: it needs bc.enabled");
  if (c.bc.look_around > 0 && !c.bc.demos.empty())
    fail("bc.look_around", "recorded demonstrations are labelled by their recorded actions: leave bc.demos empty");
  if (!(c.bc.stop_threshold >= 0 && c.bc.stop_threshold <= 1))
    fail("bc.stop_threshold", "must be in [0, 1] (0: the policy's actions are sampled)");
  if (c.bc.stop_threshold > 0 && !c.bc.enabled)
    fail("bc.stop_threshold", "rules the policy's actions in behaviour cloning's rollouts: it needs bc.enabled");
  if (c.bc.stop_threshold > 0 && c.bc.teacher_forcing == 1)
    fail("bc.stop_threshold", "rules the policy's own actions, and at bc.teacher_forcing 1 the oracle takes every "
                              "one: it needs DAgger (bc.teacher_forcing below 1)");
  if (c.bc.enabled && (p.critic_warmup_frames > 0 || p.actor_ramp_frames > 0))
    fail("bc.enabled", "behaviour cloning trains no critic: the critic warm-up belongs to the RL run after it");
  if (c.tether.switch_frames < 0) fail("tether.switch_frames", "must not be negative");
  if (c.eval.every_frames < 0) fail("eval.every_frames", "must not be negative (0: no evaluation)");
  if (c.eval.max_episodes == 0) fail("eval.max_episodes", "must be positive, or negative for every val episode");
  if (c.eval.max_steps < 1) fail("eval.max_steps", "must be positive");
  if (!(c.eval.stop_threshold >= 0 && c.eval.stop_threshold <= 1))
    fail("eval.stop_threshold", "must be in [0, 1] (0: the paper's sampling)");
  if (c.eval.stop_threshold > 0 && c.eval.greedy)
    fail("eval.stop_threshold", "a rule for sampled actions: eval.greedy takes STOP when it is the argmax");
  if (c.eval.head == "tether" && !c.policy.tethered)
    fail("eval.head", "'tether' needs a tethered policy (policy.tethered: true)");
}

TrainConfig from_entries(const Entries& entries, const std::string& source, const std::string& warm_start = "") {
  TrainConfig c;
  c.source = source;
  std::set<std::string> known;
  for (const Field& f : fields()) {
    known.insert(f.key);
    const auto it = entries.find(f.key);
    if (it == entries.end())
      throw Error(source + ": key '" + f.key + "' is missing (neither this file nor what it extends sets it)");
    try {
      f.read(it->second.node, &c);
    } catch (const std::string& reason) {
      throw Error(where(it->second) + ": key '" + f.key + "': " + reason);
    }
  }
  for (const auto& [key, entry] : entries) {
    if (!known.count(key)) throw Error(where(entry) + ": unknown key '" + key + "'");
  }
  if (!warm_start.empty()) c.warm_start = warm_start;
  validate(c, [&](const std::string& key, const std::string& reason) {
    const auto it = entries.find(key);
    throw Error((it == entries.end() ? source : where(it->second)) + ": key '" + key + "': " + reason);
  });
  return c;
}

}  // namespace

const AuxTaskConfig& AuxConfig::task(const std::string& name) const {
  if (name == "cpca_short") return cpca_short;
  if (name == "cpca_long") return cpca_long;
  if (name == "pbl") return pbl;
  if (name == "gid") return gid;
  if (name == "adp") return adp;
  if (name == "coverage") return coverage;
  ONAV_CHECK(false);
  return cpca_short;
}

bool AuxConfig::enabled(const std::string& name) const {
  return std::find(tasks.begin(), tasks.end(), name) != tasks.end();
}

void check(const TrainConfig& config, const std::string& source) {
  const auto fail = [&](const std::string& key, const std::string& reason) {
    throw Error(source + ": key '" + key + "': " + reason);
  };
  // each field's own rule (a choice among names) is the one its reading applies
  TrainConfig scratch = config;
  for (const Field& f : fields()) {
    YAML::Emitter e;
    e.SetDoublePrecision(17);
    f.write(config, &e);
    try {
      f.read(YAML::Load(e.c_str()), &scratch);
    } catch (const std::string& reason) {
      fail(f.key, reason);
    }
  }
  validate(config, fail);
}

TrainConfig load_config(const std::string& path, const std::string& warm_start) {
  Entries entries;
  std::vector<std::string> seen;
  load_chain(path, &seen, &entries);
  return from_entries(entries, path, warm_start);
}

namespace {

// Keys added after onav-train's first checkpoints (86fd484), each with the value that does what
// the trainer did before the key existed. An effective configuration (a checkpoint's, a run
// directory's config.yaml) written before a key gets it from here; a configuration file must
// still name every key. A key added from now on is added here too, with such a value.
const std::vector<std::pair<std::string, std::string>>& later_keys() {
  static const std::vector<std::pair<std::string, std::string>> kLater = {
      {"ppo.critic_warmup_frames", "0"}, {"ppo.actor_ramp_frames", "0"},  // 7b52c75
      {"bc.enabled", "false"},           {"bc.teacher_forcing", "1.0"},
      {"bc.inflection_weight", "1.0"},   {"bc.demos", "\"\""},              // 7b52c75, 865a5e4
      {"eval.every_frames", "0"},        {"eval.max_episodes", "-1"},      // 9ac2b7f: no evaluation
      {"eval.max_steps", "500"},         {"eval.head", "auto"},
      {"run.segmenter", "\"\""},                                          // predicted semantics
      {"reward.distance", "0"},                                           // the paper's reward
      {"policy.goal_mask", "false"},                                      // the paper's 8 channels
      {"eval.greedy", "false"},                                           // the paper's sampling
      {"bc.look_around", "0"},                                            // the plain oracle
      {"eval.episodes", "val"},                                           // the protocol's
      {"eval.stop_threshold", "0"},                                       // the paper's sampling
      {"bc.stop_threshold", "0"},                                         // sampled
  };
  return kLater;
}

}  // namespace

TrainConfig config_from_yaml(const std::string& text, const std::string& source) {
  Entries entries;
  const YAML::Node root = parse(text, source);
  if (root["extends"]) throw Error(source + ": key 'extends': an effective configuration extends nothing");
  flatten(root, "", source, &entries);
  for (const auto& [key, value] : later_keys()) {
    if (entries.count(key)) continue;
    Entry e;
    e.node = YAML::Load(value);
    e.file = source + " (written before '" + key + "': its earlier behaviour, " + value + ")";
    entries.emplace(key, e);
  }
  return from_entries(entries, source);
}

std::vector<std::string> differences(const TrainConfig& a, const TrainConfig& b) {
  std::vector<std::string> out;
  for (const Field& f : fields()) {
    YAML::Emitter ea, eb;
    ea.SetDoublePrecision(17);
    eb.SetDoublePrecision(17);
    ea << YAML::Flow;
    eb << YAML::Flow;
    f.write(a, &ea);
    f.write(b, &eb);
    if (std::string(ea.c_str()) != eb.c_str()) out.push_back(f.key + ": " + ea.c_str() + " vs " + eb.c_str());
  }
  return out;
}

std::string to_yaml(const TrainConfig& c) {
  // the fields grouped by section, in the table's order
  YAML::Emitter e;
  e.SetDoublePrecision(17);
  e << YAML::BeginMap;
  std::vector<std::string> open;  // the sections open on the emitter
  for (const Field& f : fields()) {
    std::vector<std::string> parts;
    std::stringstream ss(f.key);
    for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
    const std::vector<std::string> sections(parts.begin(), parts.end() - 1);
    size_t common = 0;
    while (common < open.size() && common < sections.size() && open[common] == sections[common]) ++common;
    while (open.size() > common) {
      e << YAML::EndMap;
      open.pop_back();
    }
    while (open.size() < sections.size()) {
      e << YAML::Key << sections[open.size()] << YAML::Value << YAML::BeginMap;
      open.push_back(sections[open.size()]);
    }
    e << YAML::Key << parts.back() << YAML::Value;
    f.write(c, &e);
  }
  while (!open.empty()) {
    e << YAML::EndMap;
    open.pop_back();
  }
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

std::string to_json(const TrainConfig& c) {
  nlohmann::json j = nlohmann::json::object();
  for (const Field& f : fields()) f.json(c, &j);
  return j.dump();
}

}  // namespace onav::trainer
