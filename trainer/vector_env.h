// The trainer's environments: N train-mode task::Environments in this process over a split's
// train episodes, one renderer, automatic reset, episodes drawn from a seeded stream per
// environment, rewards and coverage counted as spec/METHOD.md says (trainer/rewards.h).
// Stepping and rendering are separate stages: step() moves every environment, observe()
// renders those whose observation is wanted. Plain C++ (no libtorch).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/log.h"
#include "common/vocabulary.h"
#include "trainer/config.h"
#include "trainer/rewards.h"

namespace onav::trainer {

// One finished training episode.
struct EpisodeRecord {
  float success = 0, spl = 0, softspl = 0;
  int steps = 0;
  float reward = 0;  // the acting head's return (undiscounted)
};

// One environment's step.
struct EnvStep {
  StepReward reward;
  bool done = false;     // the episode ended (STOP or the step limit): its next observation
                         // starts a new one
  bool success = false;
};

// One recorded episode of the oracle (`onav-train demos`, docs/FORMATS.md): the split's episode
// (its index in train.json.gz), the actions, and the body's pose before the first and after
// each action (x, y, z, qw, qx, qy, qz).
struct Demo {
  size_t episode = 0;
  std::string episode_id, scene_id;
  std::vector<int> actions;
  std::vector<std::array<float, 7>> poses;
  float success = 0, spl = 0;
};
// Reads a demos file; throws onav::Error naming the file and line.
std::vector<Demo> read_demos(const std::filesystem::path& path);
// Plays the oracle on the first `episodes` episodes of SPLIT/objectnav/train (all when < 0) with
// the trainer's task (train mode, the configuration's actions and step limit) and writes them to `out` as JSON lines; `progress` gets
// one line per episode. Returns the demos written.
std::vector<Demo> record_demos(const TrainConfig& config, const std::filesystem::path& split,
                               const std::filesystem::path& out, int episodes, const Log& log,
                               const std::function<void(const std::string&)>& progress = {});

class VectorEnv {
 public:
  // `split`: a directory written by `onav-dataset split` (scenes/, objectnav/train/). `stream`
  // offsets the environments' episode streams (a distributed worker's rank * envs). Throws
  // onav::Error naming the split when it has no train episodes.
  VectorEnv(const TrainConfig& config, const std::filesystem::path& split, uint64_t seed, uint64_t stream,
            const Log& log);
  ~VectorEnv();

  int size() const;
  // Draws and starts each environment's first episode and renders its observation.
  void start();
  // Applies action `action` in environment i; a finished episode is recorded and the next one
  // drawn and started. Renders nothing.
  EnvStep step(int i, int action);
  // Renders environment i's observation (after start(), and after each step()).
  const Observation& observe(int i);
  // The A* oracle's action in environment i's current state (server/task/oracle.h): behaviour
  // cloning's label. It plans once per episode and again whenever the executed actions left
  // its plan. With bc.look_around N, the episode's first N steps are TURN_LEFT until a goal
  // pixel has been in view (in an observation observe() rendered). Renders nothing.
  int teacher_action(int i);

  // Of environment i's current observation: SGE (the goal category's pixel fraction), v (its
  // voxel's visits, the reset included), C (distinct cells so far), whether it starts an episode.
  float sge(int i) const;
  int visits(int i) const;
  int cells(int i) const;
  bool first(int i) const;

  // The episodes finished since the last call.
  std::vector<EpisodeRecord> take_finished();

  // What continues the environments exactly (JSON: each one's stream, episode and the actions
  // of its episode so far); restore() replays those actions and renders.
  std::string state() const;
  void restore(const std::string& state);

  // Seconds spent stepping and rendering so far.
  double step_seconds() const;
  double render_seconds() const;
  double teacher_seconds() const;  // in teacher_action()

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace onav::trainer
