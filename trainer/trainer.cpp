#include "trainer/trainer.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>

#include "agent/policy/checkpoint_net.h"
#include "agent/policy/policy_net.h"
#include "agent/policy/threads.h"
#include "common/check.h"
#include "common/file.h"
#include "common/random.h"
#include "trainer/auxiliary.h"
#include "trainer/distributed.h"
#include "trainer/evaluation.h"
#include "trainer/events.h"
#include "trainer/ppo.h"
#include "trainer/vector_env.h"

namespace onav::trainer {

namespace fs = std::filesystem;
using nlohmann::json;
using policy::PolicyInput;
using policy::PolicyNet;
using policy::PolicyOutput;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// bc.stop_threshold, the rule of policy::PolicyAgentOptions::stop_threshold for a batch: STOP in
// the rows whose STOP probability is at least `threshold`, a sample of the other actions in the
// others. Every row draws its sample, so the generator's stream depends only on the batch size.
torch::Tensor stop_threshold_actions(const torch::Tensor& probs, double threshold, at::Generator& generator) {
  constexpr int64_t kStop = static_cast<int64_t>(Action::kStop);
  torch::Tensor others = probs.clone();
  others.select(1, kStop).zero_();
  // a row with all its mass on STOP stops; give it the other actions alike so that it can draw
  const torch::Tensor empty = others.sum(1, /*keepdim=*/true) <= 0;
  torch::Tensor uniform = torch::ones_like(others);
  uniform.select(1, kStop).zero_();
  others = torch::where(empty, uniform, others);
  const torch::Tensor sampled = at::multinomial(others, 1, false, generator).squeeze(-1);
  const torch::Tensor stop = probs.select(1, kStop) >= threshold;
  return torch::where(stop, torch::full_like(sampled, kStop), sampled);
}

// A checkpoint's "auxiliary" archive: the auxiliary tasks' modules (trainer checkpoints and
// `onav-train export --auxiliary`). Reading loads them into `aux` and says whether the archive
// held them; a configuration without auxiliary tasks reads nothing.
bool read_auxiliary(torch::serialize::InputArchive* archive, AuxiliaryTasks& aux) {
  torch::serialize::InputArchive nested;
  if (aux->tasks().empty() || !archive->try_read("auxiliary", nested)) return false;
  aux->load(nested);
  return true;
}
void write_auxiliary(torch::serialize::OutputArchive* archive, AuxiliaryTasks& aux) {
  torch::serialize::OutputArchive nested(archive->compilation_unit());
  aux->save(nested);
  archive->write("auxiliary", nested);
}

// ---- the rollout ----------------------------------------------------------------------------

// T + 1 observations of N environments (slot T: the bootstrap, the next rollout's slot 0), the
// T actions with each head's log-probability, value and reward, and the beliefs before slot 0.
struct Rollout {
  int64_t steps = 0, envs = 0, height = 0, width = 0, heads = 0;
  torch::Tensor rgb, depth, semantic;          // (T+1, N, H, W, 3) u8, (T+1, N, H, W, 1) f32, (T+1, N, H, W) u8
  torch::Tensor goal, gps, compass, sge;       // (T+1, N) i64, (T+1, N, 3), (T+1, N, 1), (T+1, N, 1)
  torch::Tensor masks, visits, coverage;       // (T+1, N) f32: 0 where an episode starts; v_s; C_s
  torch::Tensor actions;                       // (T, N) i64, executed
  torch::Tensor labels, label_weights;         // (T, N) i64, f32: behaviour cloning's oracle actions
  torch::Tensor log_probs, values, rewards;    // (T, N, heads), (T+1, N, heads), (T, N, heads)
  torch::Tensor hidden0;                       // (N, K, hidden)

  Rollout(int64_t t, int64_t n, const policy::PolicyOptions& p, int64_t num_heads)
      : steps(t), envs(n), height(p.height), width(p.width), heads(num_heads) {
    rgb = torch::zeros({t + 1, n, height, width, 3}, torch::kUInt8);
    depth = torch::zeros({t + 1, n, height, width, 1}, torch::kFloat32);
    semantic = torch::zeros({t + 1, n, height, width}, torch::kUInt8);
    goal = torch::zeros({t + 1, n}, torch::kInt64);
    gps = torch::zeros({t + 1, n, 3});
    compass = torch::zeros({t + 1, n, 1});
    sge = torch::zeros({t + 1, n, 1});
    masks = torch::zeros({t + 1, n});
    visits = torch::zeros({t + 1, n});
    coverage = torch::zeros({t + 1, n});
    actions = torch::zeros({t, n}, torch::kInt64);
    labels = torch::zeros({t, n}, torch::kInt64);
    label_weights = torch::ones({t, n});
    log_probs = torch::zeros({t, n, heads});
    values = torch::zeros({t + 1, n, heads});
    rewards = torch::zeros({t, n, heads});
  }

  // environment i's current observation into slot s
  void write(int64_t s, int i, const Observation& o, const VectorEnv& env) {
    const int64_t pixels = height * width, row = s * envs + i;
    ONAV_CHECK(o.width == width && o.height == height && o.gps_size == 3);
    ONAV_CHECK(static_cast<int64_t>(o.rgb.size()) == 3 * pixels && static_cast<int64_t>(o.semantic.size()) == pixels);
    std::memcpy(rgb.data_ptr<uint8_t>() + row * pixels * 3, o.rgb.data(), static_cast<size_t>(pixels) * 3);
    std::memcpy(depth.data_ptr<float>() + row * pixels, o.depth.data(), static_cast<size_t>(pixels) * sizeof(float));
    uint8_t* sem = semantic.data_ptr<uint8_t>() + row * pixels;
    for (int64_t p = 0; p < pixels; ++p) sem[p] = static_cast<uint8_t>(o.semantic[static_cast<size_t>(p)]);
    goal.data_ptr<int64_t>()[row] = o.objectgoal;
    std::copy(o.gps.begin(), o.gps.end(), gps.data_ptr<float>() + row * 3);
    compass.data_ptr<float>()[row] = o.compass;
    sge.data_ptr<float>()[row] = env.sge(i);
    masks.data_ptr<float>()[row] = env.first(i) ? 0.0f : 1.0f;
    visits.data_ptr<float>()[row] = static_cast<float>(env.visits(i));
    coverage.data_ptr<float>()[row] = static_cast<float>(env.cells(i));
  }

  // slot s of every environment
  PolicyInput step_input(int64_t s) const {
    PolicyInput in;
    in.rgb = rgb[s];
    in.depth = depth[s];
    in.semantic = semantic[s];
    in.goal = goal[s];
    in.gps = gps[s];
    in.compass = compass[s];
    in.sge = sge[s];
    return in;
  }

  // slots 0..T-1 of environments idx, rows time-major
  static torch::Tensor rows(const torch::Tensor& x, const torch::Tensor& idx, int64_t t) {
    const torch::Tensor y = x.slice(0, 0, t).index_select(1, idx);
    std::vector<int64_t> shape = {t * idx.size(0)};
    for (int64_t d = 2; d < y.dim(); ++d) shape.push_back(y.size(d));
    return y.reshape(shape);
  }
  PolicyInput batch_input(const torch::Tensor& idx) const {
    PolicyInput in;
    in.rgb = rows(rgb, idx, steps);
    in.depth = rows(depth, idx, steps);
    in.semantic = rows(semantic, idx, steps);
    in.goal = rows(goal, idx, steps);
    in.gps = rows(gps, idx, steps);
    in.compass = rows(compass, idx, steps);
    in.sge = rows(sge, idx, steps);
    return in;
  }

  // the bootstrap slot becomes the next rollout's first
  void roll() {
    for (torch::Tensor* x : {&rgb, &depth, &semantic, &goal, &gps, &compass, &sge, &masks, &visits, &coverage})
      (*x)[0].copy_((*x)[steps]);
  }
};

// ---- predicted semantics --------------------------------------------------------------------

// run.semantics: predicted. The frozen segmenter on each stored frame: the semantic frames and
// SGE of a slot become the segmenter's (policy::segment_goal, as PolicyAgent in challenge
// mode), replacing the renderer's.
class PredictedSemantics {
 public:
  explicit PredictedSemantics(const std::string& path) : segmenter_(policy::load_goal_segmenter(path)) {}

  void apply(Rollout* ro, int64_t s) {
    const Clock::time_point t0 = Clock::now();
    torch::NoGradGuard no_grad;
    const policy::GoalSegmentation g =
        policy::segment_goal(segmenter_, ro->rgb[s], ro->depth[s], ro->goal[s], ro->height, ro->width);
    ro->semantic[s].copy_(g.mpcat40);
    ro->sge[s].copy_(g.sge.view({-1, 1}));
    seconds_ += seconds_since(t0);
  }

  double seconds() const { return seconds_; }

 private:
  policy::GoalSegmenter segmenter_;
  double seconds_ = 0;
};

// ---- the run's state ------------------------------------------------------------------------

struct Counters {
  int64_t update = 0, frames = 0, episodes = 0;
  int64_t warm_frames = 0;           // the frame count the run started from (its warm start's)
  std::deque<EpisodeRecord> recent;  // the last 100 finished episodes (running success)

  json to_json() const {
    json r = json::array();
    for (const EpisodeRecord& e : recent) r.push_back({e.success, e.spl, e.softspl, e.steps, e.reward});
    return {{"update", update}, {"frames", frames}, {"episodes", episodes}, {"warm_frames", warm_frames}, {"recent", r}};
  }
  void from_json(const json& j) {
    update = j.at("update").get<int64_t>();
    frames = j.at("frames").get<int64_t>();
    episodes = j.at("episodes").get<int64_t>();
    warm_frames = j.value("warm_frames", int64_t{0});
    recent.clear();
    for (const json& e : j.at("recent"))
      recent.push_back({e[0].get<float>(), e[1].get<float>(), e[2].get<float>(), e[3].get<int>(), e[4].get<float>()});
  }
};

std::string checkpoint_path(const std::string& run_dir, int64_t update) {
  return (fs::path(run_dir) / "checkpoints" / ("ckpt." + std::to_string(update) + ".ckpt")).string();
}

std::string duration_text(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  const int64_t total = static_cast<int64_t>(s);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%lldh%02lldm%02llds", static_cast<long long>(total / 3600),
                static_cast<long long>(total / 60 % 60), static_cast<long long>(total % 60));
  return buf;
}

// an update's metrics line as TensorBoard scalars at step = frames, one record each, grouped by
// their prefix (loss/, reward/, time/, eval/; the rest train/); nulls are skipped
void write_scalars(const json& line, EventWriter* events) {
  const int64_t step = line.at("frames").get<int64_t>();
  const double now = unix_seconds();
  for (const auto& [key, value] : line.items()) {
    if (!value.is_number() || key == "frames") continue;
    std::string group = "train";
    for (const char* prefix : {"loss", "reward", "time", "eval"})
      if (key.rfind(std::string(prefix) + "_", 0) == 0) group = prefix;
    events->scalar(group + "/" + key, step, value.get<double>(), now);
  }
  events->flush();
}

class Trainer {
 public:
  Trainer(const TrainConfig& config, const RunOptions& options, const Log& log)
      : config_(config), options_(options), log_(log) {
    workers_ = std::make_unique<Workers>(options_.rank, options_.world_size, options_.master);
    lead_ = workers_->rank() == 0;
    heads_ = config_.policy.tethered ? 2 : 1;
    net_ = policy::make_policy_net(config_.policy, config_.seed);
    aux_ = AuxiliaryTasks(config_.policy, config_.aux);
    // workers seed from (seed, rank); rank 0 as a run of one
    const uint64_t rank = static_cast<uint64_t>(workers_->rank());
    generator_ = at::detail::createCPUGenerator(mix64(config_.seed ^ 0x7261696eull) ^ (rank ? mix64(rank) : 0));
    if (!workers_->alone()) {
      // the running statistics' batch moments averaged, their image counts summed
      net_->running_stats->merge = [this](torch::Tensor* batch, double* images) {
        workers_->average({*batch});
        *images = workers_->sum(*images);
      };
    }
    // two groups, so that PIRLNav's schedule can hold the actor while the critic learns: the
    // critics (each head's value layer), and every other parameter of the policy and the
    // auxiliary modules
    std::vector<torch::Tensor> actor, critic;
    for (const auto& item : net_->named_parameters())
      (item.key().find(".critic.") != std::string::npos ? critic : actor).push_back(item.value());
    for (const torch::Tensor& p : aux_->parameters()) actor.push_back(p);
    params_ = actor;
    params_.insert(params_.end(), critic.begin(), critic.end());
    const torch::optim::AdamOptions adam = torch::optim::AdamOptions(config_.ppo.lr).eps(config_.ppo.adam_eps).weight_decay(0);
    std::vector<torch::optim::OptimizerParamGroup> groups;
    groups.emplace_back(actor, std::make_unique<torch::optim::AdamOptions>(adam));
    groups.emplace_back(critic, std::make_unique<torch::optim::AdamOptions>(adam));
    optimizer_ = std::make_unique<torch::optim::Adam>(std::move(groups), adam);
    previous_label_.assign(static_cast<size_t>(config_.ppo.envs), -1);
    env_ = std::make_unique<VectorEnv>(config_, config_.split, config_.seed,
                                       rank * static_cast<uint64_t>(config_.ppo.envs), log_);
    rollout_ = std::make_unique<Rollout>(config_.ppo.rollout, config_.ppo.envs, config_.policy, heads_);
    if (config_.semantics == "predicted") predicted_ = std::make_unique<PredictedSemantics>(config_.segmenter);
  }

  RunSummary run() {
    if (lead_) fs::create_directories(fs::path(options_.out) / "checkpoints");
    if (options_.resume) resume();
    else begin();
    // every worker starts from rank 0's weights (a warm start or a resume read them alike; this
    // makes sure)
    if (!workers_->alone()) {
      std::vector<torch::Tensor> state;
      for (const torch::Tensor& p : net_->parameters()) state.push_back(p.detach());
      for (const torch::Tensor& b : net_->buffers()) state.push_back(b);
      for (const torch::Tensor& p : aux_->parameters()) state.push_back(p.detach());
      torch::NoGradGuard no_grad;
      workers_->broadcast(state);
    }
    if (lead_) write_file_atomically(fs::path(options_.out) / "config.yaml", to_yaml(config_));

    RunSummary summary;
    const Clock::time_point t0 = Clock::now();
    const int64_t frames0 = counters_.frames;
    std::ofstream metrics;
    std::unique_ptr<EventWriter> events;
    if (lead_) {
      metrics.open(fs::path(options_.out) / "metrics.jsonl", std::ios::app);
      events = std::make_unique<EventWriter>(options_.out);  // a new file per process, as TensorFlow's writers do
    }
    int64_t last_saved = -1;
    // an evaluation a stopped run left unfinished is finished first (its checkpoint is the
    // latest); its update's line went out without it, so its scores get a line of their own
    if (lead_ && options_.resume && fs::exists(eval_dir(options_.out, counters_.frames)) &&
        !evaluated(options_.out, counters_.frames)) {
      json line = {{"update", counters_.update}, {"frames", counters_.frames}, {"eval_resumed", true}};
      evaluate_now(latest_checkpoint(options_.out), &line);
      if (line.contains("eval_success")) {
        metrics << line.dump() << "\n" << std::flush;
        write_scalars(line, events.get());
      }
    }
    while (counters_.frames < config_.frames) {
      const int64_t frames_before = counters_.frames;
      json line = update();
      // the paper's protocol: the weights of every eval.every_frames frames play val
      const int64_t every = config_.eval.every_frames;
      if (every > 0 && counters_.frames / every > frames_before / every) {
        summary.last_checkpoint = save();
        last_saved = counters_.update;
        if (lead_) evaluate_now(summary.last_checkpoint, &line);
      }
      const double elapsed = seconds_since(t0);
      const double fps = static_cast<double>(counters_.frames - frames0) / std::max(elapsed, 1e-9);
      line["frames_per_s"] = fps;
      if (lead_) {
        metrics << line.dump() << "\n" << std::flush;
        write_scalars(line, events.get());
        if (options_.progress) progress(fps);
      }
      if (counters_.update % config_.checkpoint_every == 0 && last_saved != counters_.update) {
        summary.last_checkpoint = save();
        last_saved = counters_.update;
      }
      // a signal to any worker stops them all after the same update
      if (workers_->any(options_.stop && options_.stop->load())) {
        summary.stopped = true;
        break;
      }
    }
    if (last_saved != counters_.update) summary.last_checkpoint = save();
    summary.updates = counters_.update;
    summary.frames = counters_.frames;
    summary.weights_sha256 = policy::weights_sha256(*net_);
    summary.frames_per_second = static_cast<double>(counters_.frames - frames0) / std::max(seconds_since(t0), 1e-9);
    return summary;
  }

 private:
  // a fresh run: the environments' first episodes, and a warm start's weights and auxiliary
  // modules (never its optimiser: Adam starts afresh)
  void begin() {
    if (!latest_checkpoint(options_.out).empty())
      throw Error(options_.out + ": the run directory already holds checkpoints; use --resume or another --out");
    if (!config_.warm_start.empty()) {
      // a network without the goal mask warm-starts one with it (its channel from zero);
      // widen_to_goal_mask refuses, by name, any other difference
      policy::PolicyNet from = net_;
      if (net_->options().goal_mask) {
        const policy::PolicyOptions have = policy::read_checkpoint_info(config_.warm_start).policy;
        if (!have.goal_mask) from = policy::PolicyNet(have);
      }
      bool aux_loaded = false;
      const policy::CheckpointInfo info = policy::load_checkpoint(
          config_.warm_start, from, nullptr,
          [&](torch::serialize::InputArchive* a) { aux_loaded = read_auxiliary(a, aux_); });
      // an export (or onav-agent's checkpoint) holds the policy alone: the auxiliary heads start
      // from their initial weights, and their first gradients reach the trained encoders
      if (!aux_->tasks().empty() && !aux_loaded)
        log_.warning(config_.warm_start + " holds no auxiliary modules (an exported checkpoint?): the " +
                     std::to_string(aux_->tasks().size()) +
                     " auxiliary tasks start from initial weights; warm-start from the trainer's checkpoint, or an "
                     "onav-train export --auxiliary of it, to keep them");
      if (from.get() != net_.get()) {
        try {
          policy::widen_to_goal_mask(*from, *net_);
        } catch (const Error& e) {
          throw Error(config_.warm_start + ": cannot warm-start this network: " + e.what());
        }
      }
      counters_.frames = info.frames;
      counters_.warm_frames = info.frames;
      log_.info("warm start from " + config_.warm_start + " (" + std::to_string(info.frames) + " frames" +
                (from.get() != net_.get() ? "; the goal-mask channel added, its weights zero)" : ")"));
    }
    env_->start();
    hidden_ = net_->initial_hidden(config_.ppo.envs);
    observe(0);
  }

  // every environment's observation into slot s (with predicted semantics, the segmenter's)
  void observe(int64_t s) {
    for (int i = 0; i < env_->size(); ++i) rollout_->write(s, i, env_->observe(i), *env_);
    if (predicted_) predicted_->apply(rollout_.get(), s);
  }

  void resume() {
    const std::string path = latest_checkpoint(options_.out);
    if (path.empty()) throw Error(options_.out + ": --resume but the run directory holds no checkpoint");
    std::string env_state;
    policy::load_checkpoint(path, net_, optimizer_.get(), [&](torch::serialize::InputArchive* a) {
      c10::IValue yaml;
      if (!a->try_read("config_yaml", yaml) || !yaml.isString())
        throw Error(path + ": not a trainer checkpoint (no config_yaml): it cannot be resumed");
      // the run continues as it was configured; only its length may change
      TrainConfig stored = config_from_yaml(yaml.toStringRef(), path);
      // (a warm start is read when a run begins: a resumed run continues from its checkpoint)
      TrainConfig mine = config_;
      mine.frames = stored.frames;
      mine.split = stored.split;
      mine.threads = stored.threads;
      mine.eval = stored.eval;
      mine.warm_start = stored.warm_start;
      const std::vector<std::string> differ = differences(stored, mine);
      if (!differ.empty()) {
        std::string keys;
        for (const std::string& d : differ) keys += (keys.empty() ? "" : "; ") + d;
        throw Error(path + ": the checkpoint was trained with another configuration than " + config_.source + " (" +
                    keys + ", the checkpoint's first; only run.frames, run.split, run.threads, run.warm_start and "
                    "eval.* may change on --resume)");
      }
      if (!read_auxiliary(a, aux_) && !aux_->tasks().empty())
        throw Error(path + ": a trainer checkpoint without its auxiliary modules (no \"auxiliary\" archive): it "
                           "cannot be resumed");
      torch::serialize::InputArchive state;
      a->read("trainer", state);
      c10::IValue v;
      state.read("counters", v);
      counters_.from_json(json::parse(v.toStringRef()));
      state.read("envs", v);
      env_state = v.toStringRef();
      torch::Tensor g;
      state.read("generator", g);
      generator_.set_state(g);
      state.read("torch_generator", g);
      at::Generator global = at::detail::getDefaultCPUGenerator();
      global.set_state(g);
      state.read("hidden", hidden_);
      torch::Tensor labels;
      if (state.try_read("previous_labels", labels))
        previous_label_.assign(labels.data_ptr<int64_t>(), labels.data_ptr<int64_t>() + labels.numel());
    });
    // libtorch's zero_grad() zeroes gradients and keeps them, so Adam keeps stepping (by its
    // moments) every parameter that ever had one, as the release's PyTorch did; a resumed
    // run gives those parameters a zero gradient to continue exactly
    for (torch::Tensor& p : params_) {
      if (optimizer_->state().count(c10::guts::to_string(p.unsafeGetTensorImpl())))
        p.mutable_grad() = torch::zeros_like(p);
    }
    if (lead_) {
      env_->restore(env_state);
    } else {
      // the checkpoint holds rank 0's environments and generators: this worker's start afresh
      env_->start();
      hidden_ = net_->initial_hidden(config_.ppo.envs);
      generator_ = at::detail::createCPUGenerator(mix64(config_.seed ^ 0x7261696eull) ^
                                                  mix64(static_cast<uint64_t>(workers_->rank()) + counters_.update));
      previous_label_.assign(static_cast<size_t>(config_.ppo.envs), -1);
    }
    observe(0);
    log_.info("resumed " + path + " at update " + std::to_string(counters_.update) + ", " +
              std::to_string(counters_.frames) + " frames");
  }

  // rank 0 writes the checkpoint; every worker returns its path
  std::string save() {
    const std::string path = checkpoint_path(options_.out, counters_.update);
    if (!lead_) return path;
    policy::save_checkpoint(path, net_, to_json(config_), counters_.frames, optimizer_.get(),
                            [&](torch::serialize::OutputArchive* a) {
                              write_auxiliary(a, aux_);
                              torch::serialize::OutputArchive state(a->compilation_unit());
                              state.write("counters", c10::IValue(counters_.to_json().dump()));
                              state.write("envs", c10::IValue(env_->state()));
                              state.write("generator", generator_.get_state());
                              state.write("torch_generator", at::detail::getDefaultCPUGenerator().get_state());
                              state.write("hidden", hidden_);
                              state.write("previous_labels", torch::tensor(previous_label_, torch::kInt64));
                              a->write("trainer", state);
                              a->write("config_yaml", c10::IValue(to_yaml(config_)));
                            });
    return path;
  }

  // plays `checkpoint` (the weights at counters_.frames) on val (or train: eval.episodes),
  // keeps best.ckpt (on val only), adds the scores to the update's metrics line when given
  void evaluate_now(const std::string& checkpoint, json* line) {
    const EvalResult r = evaluate(checkpoint, config_.split, options_.out, counters_.frames, config_, log_, options_.stop);
    if (!r.complete) {
      // stopped by a signal: the resumed run finishes this evaluation first
      log_.info("eval at " + std::to_string(r.frames) + " frames stopped by a signal; --resume finishes it");
      return;
    }
    const bool on_val = config_.eval.episodes == "val";
    const bool best = on_val && keep_best(r, checkpoint, options_.out);
    char text[256];
    std::snprintf(text, sizeof text, "eval at %lld frames: %zu %s episodes, success %.3f, spl %.3f%s (%.0f s)",
                  static_cast<long long>(r.frames), r.episodes, config_.eval.episodes.c_str(), r.success, r.spl,
                  best ? ", the best so far" : "", r.seconds);
    log_.info(text);
    if (!line) return;
    (*line)["eval_episodes"] = r.episodes;
    (*line)["eval_split"] = config_.eval.episodes;
    (*line)["eval_success"] = r.success;
    (*line)["eval_spl"] = r.spl;
    (*line)["eval_softspl"] = r.softspl;
    (*line)["time_eval_s"] = r.seconds;
  }

  void progress(double fps) {
    double success = 0;
    for (const EpisodeRecord& e : counters_.recent) success += e.success;
    const size_t n = counters_.recent.size();
    std::fprintf(stderr, "onav-train: update %lld, %lld / %lld frames, %.1f frames/s, ETA %s, success %.3f (last %zu episodes)\n",
                 static_cast<long long>(counters_.update), static_cast<long long>(counters_.frames),
                 static_cast<long long>(config_.frames), fps,
                 duration_text(static_cast<double>(config_.frames - counters_.frames) / std::max(fps, 1e-9)).c_str(),
                 n ? success / static_cast<double>(n) : 0.0, n);
  }

  // PIRLNav's schedule after a warm start: the actor's group at 0 for ppo.critic_warmup_frames,
  // then ramping linearly to ppo.lr over ppo.actor_ramp_frames; the critics' always at ppo.lr
  void set_learning_rates() {
    const PpoConfig& p = config_.ppo;
    double actor = p.lr;
    if (p.critic_warmup_frames > 0 || p.actor_ramp_frames > 0) {
      const int64_t since = counters_.frames - counters_.warm_frames;
      if (since < p.critic_warmup_frames) actor = 0;
      else if (p.actor_ramp_frames > 0)
        actor = p.lr * std::min(1.0, static_cast<double>(since - p.critic_warmup_frames) /
                                         static_cast<double>(p.actor_ramp_frames));
    }
    optimizer_->param_groups()[0].options().set_lr(actor);
    optimizer_->param_groups()[1].options().set_lr(p.lr);
  }

  // one rollout and one PPO update; the metrics line
  json update() {
    Rollout& ro = *rollout_;
    ro.steps = config_.ppo.rollout;  // a pre-empted rollout (below) was shorter
    int64_t t = ro.steps;
    const int64_t n = ro.envs;
    const int b = config_.policy.tethered && counters_.frames >= config_.tether.switch_frames ? 1 : 0;
    const double env_s0 = env_->step_seconds(), render_s0 = env_->render_seconds();
    const double segment_s0 = predicted_ ? predicted_->seconds() : 0;
    json m;
    if (std::getenv("ONAV_TRAIN_DEBUG")) {
      double adam = 0;
      for (const auto& kv : optimizer_->state()) {
        const auto& st = static_cast<const torch::optim::AdamParamState&>(*kv.second);
        adam += st.exp_avg().sum().item<double>() + st.exp_avg_sq().sum().item<double>() + static_cast<double>(st.step());
      }
      std::fprintf(stderr, "DEBUG update %lld net %s aux %s adam %.17g (%zu) gen %.17g global %.17g hidden %.17g rgb %.17g depth %.17g masks %.17g vis %.17g cov %.17g sge %.17g gps %.17g\n",
                   static_cast<long long>(counters_.update), policy::weights_sha256(*net_).substr(0, 12).c_str(),
                   policy::weights_sha256(*aux_).substr(0, 12).c_str(), adam, optimizer_->state().size(),
                   generator_.get_state().to(torch::kFloat64).sum().item<double>(),
                   at::detail::getDefaultCPUGenerator().get_state().to(torch::kFloat64).sum().item<double>(),
                   hidden_.sum().item<double>(), ro.rgb[0].to(torch::kFloat64).sum().item<double>(),
                   ro.depth[0].to(torch::kFloat64).sum().item<double>(), ro.masks[0].sum().item<double>(),
                   ro.visits[0].sum().item<double>(), ro.coverage[0].sum().item<double>(), ro.sge[0].sum().item<double>(),
                   ro.gps[0].sum().item<double>());
    }

    // ---- the rollout: acting batched over the environments, in eval mode
    const Clock::time_point t_roll = Clock::now();
    const bool bc = config_.bc.enabled;
    const double teacher_s0 = env_->teacher_seconds();
    int64_t teacher_steps = 0;
    double act_s = 0;
    double slack = 0, exploration = 0, success_reward = 0, distance_reward = 0;
    net_->eval();
    ro.hidden0 = hidden_.clone();
    for (int64_t s = 0; s < t; ++s) {
      const Clock::time_point t_act = Clock::now();
      torch::Tensor actions;
      {
        torch::NoGradGuard no_grad;
        const PolicyOutput out = net_->forward(ro.step_input(s), hidden_, ro.masks[s].view({n, 1}));
        // the behaviour head's probabilities (exp of log_softmax, as sampled since the first runs)
        const torch::Tensor p_b = torch::log_softmax(out.logits[static_cast<size_t>(b)], -1).exp();
        actions = at::multinomial(p_b, 1, false, generator_).squeeze(-1);
        if (bc && config_.bc.stop_threshold > 0)
          actions = stop_threshold_actions(p_b, config_.bc.stop_threshold, generator_);
        for (int k = 0; k < heads_; ++k) {
          const torch::Tensor lp = torch::log_softmax(out.logits[static_cast<size_t>(k)], -1);
          ro.log_probs[s].select(1, k).copy_(lp.gather(-1, actions.unsqueeze(-1)).squeeze(-1));
          ro.values[s].select(1, k).copy_(out.values[static_cast<size_t>(k)].squeeze(-1));
        }
        hidden_ = out.hidden;
      }
      act_s += seconds_since(t_act);
      if (bc) {
        // the oracle labels the step; its action is executed with probability teacher_forcing
        const torch::Tensor u = at::rand({n}, generator_);
        int64_t* a = actions.data_ptr<int64_t>();
        int64_t* label = ro.labels[s].data_ptr<int64_t>();
        float* w = ro.label_weights[s].data_ptr<float>();
        const float* first = ro.masks[s].data_ptr<float>();
        for (int i = 0; i < n; ++i) {
          label[i] = env_->teacher_action(i);
          const bool inflection = first[i] == 0 || label[i] != previous_label_[static_cast<size_t>(i)];
          w[i] = inflection ? static_cast<float>(config_.bc.inflection_weight) : 1.0f;
          previous_label_[static_cast<size_t>(i)] = label[i];
          if (u.data_ptr<float>()[i] < config_.bc.teacher_forcing) {
            a[i] = label[i];
            ++teacher_steps;
          }
        }
      }
      ro.actions[s].copy_(actions);
      const int64_t* a = actions.data_ptr<int64_t>();
      float* r = ro.rewards[s].data_ptr<float>();
      for (int i = 0; i < n; ++i) {
        const EnvStep st = env_->step(i, static_cast<int>(a[i]));
        r[i * heads_] = st.reward.act;
        if (heads_ == 2) r[i * heads_ + 1] = st.reward.tether;
        slack += st.reward.slack;
        exploration += st.reward.exploration;
        success_reward += st.reward.success;
        distance_reward += st.reward.distance;
      }
      observe(s + 1);
      // DD-PPO's straggler pre-emption: with at least a quarter of the rollout, stop once more
      // than 60 % of the workers have finished theirs
      if (!workers_->alone() && s + 1 < t && 4 * (s + 1) >= t &&
          workers_->finished_count(counters_.update) > 0.6 * workers_->size()) {
        t = s + 1;
        ro.steps = t;
        break;
      }
    }
    workers_->finished(counters_.update);
    // the bootstrap values of slot T (a terminal step's m_{s+1} = 0 drops them)
    {
      const Clock::time_point t_act = Clock::now();
      torch::NoGradGuard no_grad;
      const PolicyOutput out = net_->forward(ro.step_input(t), hidden_, ro.masks[t].view({n, 1}));
      for (int k = 0; k < heads_; ++k) ro.values[t].select(1, k).copy_(out.values[static_cast<size_t>(k)].squeeze(-1));
      act_s += seconds_since(t_act);
    }
    const double rollout_s = seconds_since(t_roll);

    // ---- the returns of each head: GAE, importance-weighted for the head that does not act
    const Clock::time_point t_learn = Clock::now();
    const Returns returns =
        bc ? Returns{}
           : head_returns(ro.rewards.slice(0, 0, t), ro.values.slice(0, 0, t + 1), ro.masks.slice(0, 0, t + 1),
                          ro.log_probs.slice(0, 0, t), b, config_.ppo.gamma, config_.ppo.lambda);
    set_learning_rates();

    // ---- PPO epochs over minibatches of whole trajectories, in train mode
    net_->train();
    aux_->train();
    const int64_t per = n / config_.ppo.minibatches;
    std::map<std::string, double> sums;
    int batches = 0;
    for (int e = 0; e < config_.ppo.epochs; ++e) {
      const torch::Tensor perm = at::randperm(n, generator_, torch::kInt64);
      for (int mb = 0; mb < config_.ppo.minibatches; ++mb) {
        const torch::Tensor idx = perm.slice(0, mb * per, (mb + 1) * per);
        const torch::Tensor masks = Rollout::rows(ro.masks, idx, t).view({t * per, 1});
        const PolicyOutput out = net_->forward_sequence(ro.batch_input(idx), ro.hidden0.index_select(0, idx), masks, t);
        const torch::Tensor actions = Rollout::rows(ro.actions, idx, t);
        HeadLosses heads;
        if (bc) {
          const torch::Tensor labels = Rollout::rows(ro.labels, idx, t);
          heads = cloning_losses(out.logits, labels, Rollout::rows(ro.label_weights, idx, t));
          sums["bc_accuracy"] += (out.logits[static_cast<size_t>(b)].argmax(-1) == labels)
                                     .to(torch::kFloat64).mean().item<double>();
        } else {
          heads = head_losses(out.logits, out.values, actions, Rollout::rows(ro.log_probs, idx, t),
                              Rollout::rows(ro.values.slice(0, 0, t), idx, t), Rollout::rows(returns.advantages, idx, t),
                              Rollout::rows(returns.returns, idx, t), b, config_.ppo.clip, config_.ppo.value_clip);
        }
        const torch::Tensor &policy_loss = heads.policy, &value_loss = heads.value, &entropy = heads.entropy;
        const torch::Tensor attention_entropy = out.attention_entropy.mean();

        // the auxiliary losses on the same trajectories
        AuxBatch ab;
        ab.steps = t;
        ab.envs = per;
        ab.visual = out.visual;
        ab.beliefs = out.hidden;
        ab.actions = actions;
        ab.starts = masks.view({-1}) == 0;
        ab.visits = Rollout::rows(ro.visits, idx, t);
        ab.coverage = Rollout::rows(ro.coverage, idx, t);
        const std::map<std::string, torch::Tensor> aux = aux_->losses(ab, generator_);
        torch::Tensor aux_total = torch::zeros({});
        for (const auto& [name, l] : aux) aux_total = aux_total + l;

        // behaviour cloning: the cross-entropy (in policy_loss) and no value or entropy term
        const torch::Tensor total =
            bc ? policy_loss + aux_total - config_.ppo.attention_entropy_coef * attention_entropy
               : config_.ppo.value_coef * value_loss + policy_loss + aux_total -
                     config_.ppo.entropy(config_.policy.num_actions) * entropy -
                     config_.ppo.attention_entropy_coef * attention_entropy;
        optimizer_->zero_grad();
        total.backward();
        // DD-PPO: every worker steps with the workers' mean gradient (policy and auxiliary
        // modules alike); a parameter without one this minibatch counts as zero
        if (!workers_->alone()) {
          std::vector<torch::Tensor> grads;
          for (torch::Tensor& p : params_) {
            if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
            grads.push_back(p.mutable_grad());
          }
          workers_->average(grads);
        }
        const double grad_norm = torch::nn::utils::clip_grad_norm_(params_, config_.ppo.max_grad_norm);
        optimizer_->step();

        sums["loss_total"] += total.item<double>();
        sums["loss_value"] += value_loss.item<double>();
        sums["loss_policy"] += policy_loss.item<double>();
        sums["entropy"] += entropy.item<double>();
        sums["attention_entropy"] += attention_entropy.item<double>();
        sums["grad_norm"] += grad_norm;
        for (const auto& [name, l] : aux) sums["loss_aux_" + name] += l.item<double>();
        ++batches;
      }
    }
    const double learn_s = seconds_since(t_learn);
    ro.roll();

    // ---- counters and the metrics line
    ++counters_.update;
    counters_.frames += workers_->sum(t * n);  // every worker's frames
    std::vector<EpisodeRecord> done = env_->take_finished();
    double ep_success = 0, ep_spl = 0;
    for (const EpisodeRecord& e : done) {
      ep_success += e.success;
      ep_spl += e.spl;
      counters_.recent.push_back(e);
      if (counters_.recent.size() > 100) counters_.recent.pop_front();
    }
    counters_.episodes += static_cast<int64_t>(done.size());
    m["update"] = counters_.update;
    m["frames"] = counters_.frames;
    m["behaviour_head"] = b;
    for (const auto& [k, v] : sums) m[k] = v / batches;
    for (const std::string& name : policy::all_beliefs())
      if (!m.contains("loss_aux_" + name)) m["loss_aux_" + name] = 0.0;  // dummy tasks
    const double steps = static_cast<double>(t * n);
    m["reward_slack"] = slack / steps;
    m["reward_exploration"] = exploration / steps;
    m["reward_success"] = success_reward / steps;
    m["reward_distance"] = distance_reward / steps;
    m["episodes"] = done.size();
    m["rollout_steps"] = t;  // this worker's (DD-PPO pre-empts stragglers)
    m["workers"] = workers_->size();
    m["episode_success"] = done.empty() ? json(nullptr) : json(ep_success / static_cast<double>(done.size()));
    m["episode_spl"] = done.empty() ? json(nullptr) : json(ep_spl / static_cast<double>(done.size()));
    // how much of the frames the goal filled (the policy's SGE input: the renderer's or, with
    // predicted semantics, the segmenter's), over the rollout's T x N observations
    m["sge_mean"] = ro.sge.slice(0, 0, t).mean().item<double>();
    if (bc) {
      m["teacher_share"] = static_cast<double>(teacher_steps) / steps;
      m["time_teacher_s"] = env_->teacher_seconds() - teacher_s0;
    }
    m["lr_actor"] = optimizer_->param_groups()[0].options().get_lr();
    m["time_env_s"] = env_->step_seconds() - env_s0;
    m["time_render_s"] = env_->render_seconds() - render_s0;
    if (predicted_) m["time_segment_s"] = predicted_->seconds() - segment_s0;
    m["time_act_s"] = act_s;
    m["time_rollout_s"] = rollout_s;
    m["time_learn_s"] = learn_s;
    return m;
  }

  TrainConfig config_;
  RunOptions options_;
  const Log& log_;
  int heads_ = 1;
  PolicyNet net_{nullptr};
  AuxiliaryTasks aux_{nullptr};
  at::Generator generator_;
  std::vector<torch::Tensor> params_;
  std::unique_ptr<torch::optim::Adam> optimizer_;
  std::unique_ptr<VectorEnv> env_;
  std::unique_ptr<Rollout> rollout_;
  std::unique_ptr<PredictedSemantics> predicted_;  // run.semantics: predicted
  torch::Tensor hidden_;
  Counters counters_;
  std::vector<int64_t> previous_label_;  // per environment: the oracle's last label
  std::unique_ptr<Workers> workers_;      // DD-PPO's group (alone: a run of one)
  bool lead_ = true;                      // rank 0: writes the run directory
};

}  // namespace

RunSummary train(const TrainConfig& config_in, const RunOptions& options, const Log& log) {
  TrainConfig config = config_in;
  if (!options.split.empty()) config.split = options.split;
  if (options.frames >= 0) config.frames = options.frames;
  if (options.threads > 0) config.threads = options.threads;
  if (!options.warm_start.empty()) config.warm_start = options.warm_start;
  if (config.split.empty()) throw Error(config.source + ": no split (run.split is empty and no --split given)");
  if (options.out.empty()) throw Error("no run directory (--out)");
  if (config.eval.every_frames > 0) evaluation_episodes(config.split, config.eval.episodes);  // refused before any work
  policy::configure_cpu_threads(config.threads);
  Trainer trainer(config, options, log);
  return trainer.run();
}

void export_checkpoint(const std::string& checkpoint, const std::string& out, bool auxiliary, double stop_threshold,
                       const std::string& chosen) {
  if (!(stop_threshold >= 0 && stop_threshold <= 1))
    throw Error("export --stop-threshold: must be in (0, 1], got " + std::to_string(stop_threshold));
  if (stop_threshold == 0 && !chosen.empty()) throw Error("export --chosen: says how a --stop-threshold was chosen");
  if (policy::is_segmenter_checkpoint(checkpoint)) {
    if (auxiliary) throw Error(checkpoint + ": a segmenter checkpoint has no auxiliary modules to export");
    if (stop_threshold > 0) throw Error(checkpoint + ": a segmenter checkpoint has no play rule");
    policy::SegmenterInfo info;
    const policy::RedNet net = policy::load_segmenter(checkpoint, &info);
    policy::save_segmenter(out, net, info.training, info.frames);
    return;
  }
  policy::CheckpointInfo info;
  const PolicyNet net = policy::load_policy(checkpoint, &info);
  if (stop_threshold > 0) info.play = policy::PlayRule{stop_threshold, chosen};
  if (!auxiliary) {
    policy::save_checkpoint(out, net, info.training, info.frames, nullptr, {}, info.play);
    return;
  }
  // the auxiliary modules as the checkpoint's configuration builds them, loaded from its archive
  const TrainConfig config = config_from_yaml(info.training, checkpoint);
  AuxiliaryTasks aux(config.policy, config.aux);
  bool found = false;
  policy::load_checkpoint(checkpoint, net, nullptr,
                          [&](torch::serialize::InputArchive* a) { found = read_auxiliary(a, aux); });
  if (!found)
    throw Error(checkpoint + ": holds no auxiliary modules to export (an export without them, or a configuration "
                             "without auxiliary tasks)");
  policy::save_checkpoint(out, net, info.training, info.frames, nullptr,
                          [&](torch::serialize::OutputArchive* a) { write_auxiliary(a, aux); }, info.play);
}

std::string latest_checkpoint(const std::string& run_dir) {
  const fs::path dir = fs::path(run_dir) / "checkpoints";
  if (!fs::is_directory(dir)) return "";
  static const std::regex kName(R"(ckpt\.(\d+)\.ckpt)");
  int64_t best = -1;
  std::string path;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    std::smatch m;
    const std::string name = e.path().filename().string();
    if (!std::regex_match(name, m, kName)) continue;
    const int64_t u = std::stoll(m[1].str());
    if (u > best) best = u, path = e.path().string();
  }
  return path;
}

}  // namespace onav::trainer
