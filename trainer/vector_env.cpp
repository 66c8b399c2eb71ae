#include "trainer/vector_env.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "common/categories.h"
#include "common/check.h"
#include "common/random.h"
#include "server/sim/renderer.h"
#include "server/sim/scene_loader.h"
#include "server/task/dataset.h"
#include "server/task/env.h"
#include "server/task/evaluation.h"
#include "server/task/oracle.h"

namespace onav::trainer {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// the 3-D episode-frame gps of the body now (what the next observation will read)
std::array<float, 3> gps_now(const task::Environment& env) {
  return task::gps(env.episode().start, env.pose().position, /*three_d=*/true);
}

std::array<float, 7> pose_of(const sim::AgentPose& p) {
  return {p.position.x(), p.position.y(), p.position.z(), p.rotation.w(), p.rotation.x(), p.rotation.y(), p.rotation.z()};
}

// the trainer's environments' task: train mode with the configuration's action space, step
// limit and frame size
task::TaskConfig training_task(const TrainConfig& c) {
  task::TaskConfig t = task::config_for(Mode::kTrain);
  t.rules.num_actions = c.policy.num_actions;
  t.rules.max_steps = c.max_episode_steps;
  t.sensors.width = c.policy.width;
  t.sensors.height = c.policy.height;
  task::check(t);
  return t;
}

}  // namespace

std::vector<Demo> read_demos(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot read the demonstrations (write them with onav-train demos)");
  std::vector<Demo> out;
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    ++n;
    if (line.empty()) continue;
    try {
      const nlohmann::json j = nlohmann::json::parse(line);
      Demo d;
      d.episode = j.at("episode").get<size_t>();
      d.episode_id = j.at("episode_id").get<std::string>();
      d.scene_id = j.at("scene_id").get<std::string>();
      d.actions = j.at("actions").get<std::vector<int>>();
      d.poses = j.at("poses").get<std::vector<std::array<float, 7>>>();
      d.success = j.at("success").get<float>();
      d.spl = j.at("spl").get<float>();
      if (d.poses.size() != d.actions.size() + 1)
        throw Error(std::to_string(d.poses.size()) + " poses for " + std::to_string(d.actions.size()) +
                    " actions (one more pose than actions: the start)");
      if (d.actions.empty()) throw Error("no action");
      out.push_back(std::move(d));
    } catch (const nlohmann::json::exception& e) {
      throw Error(path.string() + ":" + std::to_string(n) + ": " + e.what());
    } catch (const Error& e) {
      throw Error(path.string() + ":" + std::to_string(n) + ": " + e.what());
    }
  }
  if (out.empty()) throw Error(path.string() + ": no demonstrations in it");
  return out;
}

std::vector<Demo> record_demos(const TrainConfig& config, const fs::path& split, const fs::path& out, int episodes,
                               const Log& log, const std::function<void(const std::string&)>& progress) {
  const fs::path train = split / "objectnav" / "train" / "train.json.gz";
  if (!fs::is_regular_file(train))
    throw Error(split.string() + ": no train episodes (" + train.string() + " is missing; make a split with onav-dataset split)");
  const task::Dataset dataset = task::read_dataset(train);
  const size_t n = episodes < 0 ? dataset.episodes.size() : std::min(dataset.episodes.size(), static_cast<size_t>(episodes));
  sim::Renderer renderer(sim::RendererOptions{}, log);
  sim::SceneCache cache;
  task::Environment env(training_task(config), &renderer);
  const std::unique_ptr<Agent> oracle = task::make_oracle(&env);
  const fs::path tmp = out.string() + ".tmp";
  std::ofstream file(tmp, std::ios::trunc);
  if (!file) throw Error(tmp.string() + ": cannot write");
  std::vector<Demo> demos;
  for (size_t i = 0; i < n; ++i) {
    const task::Episode& e = dataset.episodes[i];
    Demo d;
    d.episode = i;
    d.episode_id = e.episode_id;
    d.scene_id = e.scene_id;
    try {
      env.reset(cache.get(task::scene_path(split / "scenes", e)), task::resolve(dataset, e));
    } catch (const Error& x) {
      log.warning("demonstration of episode " + e.episode_id + " skipped: " + x.what());
      continue;
    }
    oracle->reset(SessionInfo{}, EpisodeInfo{}, Observation{});
    d.poses.push_back(pose_of(env.pose()));
    for (bool done = false; !done;) {
      const int a = static_cast<int>(oracle->act(Observation{}));
      done = env.step(static_cast<Action>(a)).done;
      d.actions.push_back(a);
      d.poses.push_back(pose_of(env.pose()));
    }
    d.success = env.metrics().success;
    d.spl = env.metrics().spl;
    nlohmann::json j = {{"episode", d.episode}, {"episode_id", d.episode_id}, {"scene_id", d.scene_id},
                        {"success", d.success}, {"spl", d.spl}, {"steps", d.actions.size()},
                        {"actions", d.actions}, {"poses", d.poses}};
    file << j.dump() << "\n";
    if (progress) {
      char line[256];
      std::snprintf(line, sizeof line, "demonstration %zu/%zu: %s, %zu steps, success %.0f, spl %.3f", i + 1, n,
                    e.episode_id.c_str(), d.actions.size(), d.success, d.spl);
      progress(line);
    }
    demos.push_back(std::move(d));
  }
  file.close();
  if (!file) throw Error(tmp.string() + ": cannot write");
  fs::rename(tmp, out);
  return demos;
}

struct VectorEnv::Impl {
  struct Slot {
    std::unique_ptr<task::Environment> env;
    EpisodeCoverage coverage;
    std::unique_ptr<Agent> oracle;  // the teacher of behaviour cloning
    int demo = -1;                  // the demonstration replayed (bc.demos), or -1
    uint64_t stream = 0;        // the episode stream's splitmix64 state
    size_t episode = 0;         // index into the dataset's episodes
    std::vector<int> actions;   // of the current episode
    bool first = true;
    float sge = 0;
    bool goal_seen = false;     // a goal pixel has been in view this episode (bc.look_around)
    float reward = 0;           // the current episode's acting return
    bool observed = false;
  };

  TrainConfig config;
  task::TaskConfig task;
  fs::path split, scenes;
  task::Dataset dataset;
  std::unique_ptr<sim::Renderer> renderer;
  sim::SceneCache cache;
  std::vector<Slot> slots;
  std::vector<EpisodeRecord> finished;
  std::vector<Demo> demos;  // bc.demos: replayed instead of the live oracle
  const Log* log = nullptr;
  double step_s = 0, render_s = 0, teacher_s = 0;
  int skipped = 0;

  // draws the next episode of slot s from its stream and starts it (an episode that cannot be
  // played is skipped with a warning, a few hundred at most in a row)
  void begin_episode(Slot& s) {
    if (!demos.empty()) {
      // a recorded episode, drawn from the demonstrations
      s.demo = static_cast<int>(splitmix64(&s.stream) % demos.size());
      s.episode = demos[static_cast<size_t>(s.demo)].episode;
      start(s);
      return;
    }
    for (int tries = 0;; ++tries) {
      s.episode = static_cast<size_t>(splitmix64(&s.stream) % dataset.episodes.size());
      try {
        start(s);
        return;
      } catch (const Error& e) {
        ++skipped;
        log->warning(std::string("training episode skipped: ") + e.what());
        if (tries > 200) throw Error(split.string() + ": 200 episodes in a row could not be played");
      }
    }
  }

  // resets slot s to its episode's start
  void start(Slot& s) {
    const task::Episode& e = dataset.episodes[s.episode];
    const task::EpisodeSpec spec = task::resolve(dataset, e);
    s.env->reset(cache.get(task::scene_path(scenes, e)), spec);
    s.actions.clear();
    s.first = true;
    s.reward = 0;
    s.observed = false;
    s.goal_seen = false;
    // the reset position is the episode's first visit
    s.coverage.reset(gps_now(*s.env));
    s.oracle->reset(SessionInfo{}, EpisodeInfo{}, Observation{});
  }

};

VectorEnv::VectorEnv(const TrainConfig& config, const fs::path& split, uint64_t seed, uint64_t stream,
                     const Log& log)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.config = config;
  m.task = training_task(config);
  m.split = split;
  m.scenes = split / "scenes";
  m.log = &log;
  const fs::path train = split / "objectnav" / "train" / "train.json.gz";
  if (!fs::is_regular_file(train))
    throw Error(split.string() + ": no train episodes (" + train.string() + " is missing; make a split with onav-dataset split)");
  m.dataset = task::read_dataset(train);
  if (m.dataset.episodes.empty()) throw Error(train.string() + ": no episodes");
  if (!config.bc.demos.empty()) {
    m.demos = read_demos(config.bc.demos);
    for (const Demo& d : m.demos) {
      if (d.episode >= m.dataset.episodes.size() || m.dataset.episodes[d.episode].episode_id != d.episode_id ||
          m.dataset.episodes[d.episode].scene_id != d.scene_id)
        throw Error(config.bc.demos + ": episode " + d.episode_id + " (" + d.scene_id + ", index " +
                    std::to_string(d.episode) + ") is not that of " + train.string() +
                    ": the demonstrations were recorded on another split");
    }
  }
  m.renderer = std::make_unique<sim::Renderer>(sim::RendererOptions{}, log);
  for (int i = 0; i < config.ppo.envs; ++i) {
    Impl::Slot s{std::make_unique<task::Environment>(m.task, m.renderer.get()), EpisodeCoverage(config.reward)};
    s.oracle = task::make_oracle(s.env.get());
    s.stream = mix64(seed ^ mix64(stream + static_cast<uint64_t>(i) + 1));
    m.slots.push_back(std::move(s));
  }
}

VectorEnv::~VectorEnv() = default;

int VectorEnv::size() const { return static_cast<int>(impl_->slots.size()); }

void VectorEnv::start() {
  Impl& m = *impl_;
  for (size_t i = 0; i < m.slots.size(); ++i) {
    m.begin_episode(m.slots[i]);
    observe(static_cast<int>(i));
  }
}

EnvStep VectorEnv::step(int i, int action) {
  Impl& m = *impl_;
  Impl::Slot& s = m.slots.at(static_cast<size_t>(i));
  ONAV_CHECK(s.observed);
  const Clock::time_point t0 = Clock::now();
  const float before = s.env->metrics().distance_to_goal;
  const task::StepResult r = s.env->step(static_cast<Action>(action));
  s.actions.push_back(action);
  const int t = static_cast<int>(s.actions.size());
  if (s.demo >= 0) {
    // a replayed demonstration goes where it went when recorded, or the file is not this world's
    const Demo& d = m.demos[static_cast<size_t>(s.demo)];
    const std::array<float, 7> want = d.poses.at(static_cast<size_t>(t)), got = pose_of(s.env->pose());
    float off = 0;
    for (size_t k = 0; k < 3; ++k) off = std::max(off, std::abs(want[k] - got[k]));
    if (off > 1e-4f || d.actions[static_cast<size_t>(t - 1)] != action)
      throw Error(m.config.bc.demos + ": episode " + d.episode_id + " step " + std::to_string(t) +
                  ": the replay is " + std::to_string(off) + " m from the recorded pose (action " +
                  std::to_string(action) + ", recorded " + std::to_string(d.actions[static_cast<size_t>(t - 1)]) +
                  "): recorded with other rules or scenes");
  }
  EnvStep out;
  out.success = r.reward_success > 0;
  out.done = r.done;
  // v from the position after the action (the environment's 3-D episode-frame gps)
  const int v = s.coverage.visit(gps_now(*s.env));
  out.reward = step_reward(m.config.reward, t, v, out.success, before, s.env->metrics().distance_to_goal);
  s.reward += out.reward.act;
  s.first = false;
  s.observed = false;
  if (r.done) {
    const Metrics& metrics = s.env->metrics();
    m.finished.push_back({metrics.success, metrics.spl, metrics.softspl, metrics.steps, s.reward});
    m.begin_episode(s);
  }
  m.step_s += seconds_since(t0);
  return out;
}

const Observation& VectorEnv::observe(int i) {
  Impl& m = *impl_;
  Impl::Slot& s = m.slots.at(static_cast<size_t>(i));
  const Clock::time_point t0 = Clock::now();
  const Observation& o = s.env->observe();
  // SGE: the goal category's fraction of the frame
  const int goal = goal_category_mpcat40(static_cast<int>(o.objectgoal));
  size_t n = 0;
  for (const int32_t c : o.semantic) n += c == goal;
  s.sge = o.semantic.empty() ? 0.0f : static_cast<float>(static_cast<double>(n) / static_cast<double>(o.semantic.size()));
  s.goal_seen = s.goal_seen || n > 0;
  s.observed = true;
  m.render_s += seconds_since(t0);
  return o;
}

int VectorEnv::teacher_action(int i) {
  Impl& m = *impl_;
  Impl::Slot& s = m.slots.at(static_cast<size_t>(i));
  if (s.demo >= 0) {
    const Demo& d = m.demos[static_cast<size_t>(s.demo)];
    if (s.actions.size() >= d.actions.size())
      throw Error(m.config.bc.demos + ": episode " + d.episode_id + " ran past its " +
                  std::to_string(d.actions.size()) + " recorded actions");
    return d.actions[s.actions.size()];
  }
  // bc.look_around: an episode's first steps turn in place while no goal pixel has been in view,
  // as an agent that sees only its frames must; then the oracle
  if (static_cast<int>(s.actions.size()) < m.config.bc.look_around && !s.goal_seen)
    return static_cast<int>(Action::kTurnLeft);
  const Clock::time_point t0 = Clock::now();
  const int a = static_cast<int>(s.oracle->act(Observation{}));
  m.teacher_s += seconds_since(t0);
  return a;
}

float VectorEnv::sge(int i) const { return impl_->slots.at(static_cast<size_t>(i)).sge; }
int VectorEnv::visits(int i) const { return impl_->slots.at(static_cast<size_t>(i)).coverage.voxel_visits(); }
int VectorEnv::cells(int i) const { return impl_->slots.at(static_cast<size_t>(i)).coverage.cells(); }
bool VectorEnv::first(int i) const { return impl_->slots.at(static_cast<size_t>(i)).first; }

std::vector<EpisodeRecord> VectorEnv::take_finished() {
  std::vector<EpisodeRecord> out;
  out.swap(impl_->finished);
  return out;
}

std::string VectorEnv::state() const {
  nlohmann::json j = nlohmann::json::array();
  for (const Impl::Slot& s : impl_->slots)
    j.push_back({{"stream", s.stream},
                 {"episode", s.episode},
                 {"demo", s.demo},
                 {"actions", s.actions},
                 {"reward", s.reward},
                 {"goal_seen", s.goal_seen}});
  return j.dump();
}

void VectorEnv::restore(const std::string& state) {
  Impl& m = *impl_;
  const nlohmann::json j = nlohmann::json::parse(state);
  if (!j.is_array() || j.size() != m.slots.size())
    throw Error("the checkpoint's environments (" + std::to_string(j.size()) + ") are not this run's " +
                std::to_string(m.slots.size()) + " (ppo.envs)");
  for (size_t i = 0; i < m.slots.size(); ++i) {
    Impl::Slot& s = m.slots[i];
    s.stream = j[i].at("stream").get<uint64_t>();
    s.episode = j[i].at("episode").get<size_t>();
    s.demo = j[i].value("demo", -1);
    if (s.demo >= static_cast<int>(m.demos.size()))
      throw Error("the checkpoint's environment " + std::to_string(i) + " replays demonstration " +
                  std::to_string(s.demo) + " but bc.demos has " + std::to_string(m.demos.size()));
    if (s.episode >= m.dataset.episodes.size())
      throw Error("the checkpoint's environment " + std::to_string(i) + " plays episode " + std::to_string(s.episode) +
                  " but the split has " + std::to_string(m.dataset.episodes.size()));
    const std::vector<int> actions = j[i].at("actions").get<std::vector<int>>();
    // the episode replayed: its start, then its actions (deterministic), then one observation
    m.start(s);
    observe(static_cast<int>(i));
    for (const int a : actions) {
      const task::StepResult r = s.env->step(static_cast<Action>(a));
      ONAV_CHECK(!r.done);
      s.actions.push_back(a);
      s.coverage.visit(gps_now(*s.env));
      s.first = false;
    }
    s.reward = j[i].at("reward").get<float>();
    s.observed = false;
    observe(static_cast<int>(i));
    // the replay rendered only the start and the last step: what was in view between is saved
    s.goal_seen = s.goal_seen || j[i].value("goal_seen", false);
  }
}

double VectorEnv::step_seconds() const { return impl_->step_s; }
double VectorEnv::render_seconds() const { return impl_->render_s; }
double VectorEnv::teacher_seconds() const { return impl_->teacher_s; }

}  // namespace onav::trainer
