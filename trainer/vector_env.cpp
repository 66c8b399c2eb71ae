#include "trainer/vector_env.h"

#include <algorithm>
#include <chrono>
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

task::TaskConfig task_config(const TrainConfig& c) {
  task::TaskConfig t = task::config_for(Mode::kTrain);
  t.rules.num_actions = c.policy.num_actions;
  t.rules.max_steps = c.max_episode_steps;
  t.sensors.width = c.policy.width;
  t.sensors.height = c.policy.height;
  task::check(t);
  return t;
}

// the 3-D episode-frame gps of the body now (what the next observation will read)
std::array<float, 3> gps_now(const task::Environment& env) {
  return task::gps(env.episode().start, env.pose().position, /*three_d=*/true);
}

}  // namespace

struct VectorEnv::Impl {
  struct Slot {
    std::unique_ptr<task::Environment> env;
    EpisodeCoverage coverage;
    std::unique_ptr<Agent> oracle;  // the teacher of behaviour cloning
    uint64_t stream = 0;        // the episode stream's splitmix64 state
    size_t episode = 0;         // index into the dataset's episodes
    std::vector<int> actions;   // of the current episode
    bool first = true;
    float sge = 0;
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
  const Log* log = nullptr;
  double step_s = 0, render_s = 0, teacher_s = 0;
  int skipped = 0;

  // draws the next episode of slot s from its stream and starts it (an episode that cannot be
  // played is skipped with a warning, a few hundred at most in a row)
  void begin_episode(Slot& s) {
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
  m.task = task_config(config);
  m.split = split;
  m.scenes = split / "scenes";
  m.log = &log;
  const fs::path train = split / "objectnav" / "train" / "train.json.gz";
  if (!fs::is_regular_file(train))
    throw Error(split.string() + ": no train episodes (" + train.string() + " is missing; make a split with onav-dataset split)");
  m.dataset = task::read_dataset(train);
  if (m.dataset.episodes.empty()) throw Error(train.string() + ": no episodes");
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
  const task::StepResult r = s.env->step(static_cast<Action>(action));
  s.actions.push_back(action);
  const int t = static_cast<int>(s.actions.size());
  EnvStep out;
  out.success = r.reward_success > 0;
  out.done = r.done;
  // v from the position after the action (the environment's 3-D episode-frame gps)
  const int v = s.coverage.visit(gps_now(*s.env));
  out.reward = step_reward(m.config.reward, t, v, out.success);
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
  s.observed = true;
  m.render_s += seconds_since(t0);
  return o;
}

int VectorEnv::teacher_action(int i) {
  Impl& m = *impl_;
  Impl::Slot& s = m.slots.at(static_cast<size_t>(i));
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
    j.push_back({{"stream", s.stream}, {"episode", s.episode}, {"actions", s.actions}, {"reward", s.reward}});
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
  }
}

double VectorEnv::step_seconds() const { return impl_->step_s; }
double VectorEnv::render_seconds() const { return impl_->render_s; }
double VectorEnv::teacher_seconds() const { return impl_->teacher_s; }

}  // namespace onav::trainer
