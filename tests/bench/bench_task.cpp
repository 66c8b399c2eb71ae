// The task suite: environment steps per second (challenge mode at 480x640, train mode at
// 240x320) against rendering alone, and oracle episodes per second, on a generated house.
#include <cmath>
#include <cstdio>
#include <random>

#include "common/categories.h"
#include "server/sim/house_generator.h"
#include "server/sim/navmesh.h"
#include "server/task/env.h"
#include "server/task/episode_generator.h"
#include "server/task/oracle.h"
#include "tests/bench/bench.h"

namespace onav::bench {

int run_task(const Options& options) {
  const std::string suite = "task";
  const double budget = options.quick ? 2.0 : 8.0;
  const std::shared_ptr<const sim::Scene> scene = sim::Scene::build(sim::generate_house(options.seed));
  sim::Renderer renderer({}, Log::silent());

  // goals and episodes of the house (the episode generator's view points)
  Clock::time_point t0 = Clock::now();
  const std::vector<task::GoalObject> goals = task::goal_objects(*scene, &renderer);
  task::EpisodeOptions eo;
  eo.episodes = options.quick ? 6 : 20;
  eo.seed = options.seed;
  const std::vector<task::Episode> episodes = task::generate_episodes(*scene, scene->name() + ".glb", goals, eo);
  std::fprintf(stderr, "onav-bench task: %s, %zu goal objects, %zu episodes (%.1f s)\n", scene->name().c_str(),
               goals.size(), episodes.size(), seconds_since(t0));
  if (episodes.empty()) return 1;
  task::Dataset dataset;
  dataset.episodes = episodes;
  for (const task::GoalObject& g : goals) {
    dataset.goals_by_category[task::goals_key(scene->name() + ".glb", g.object_category)].push_back(g);
  }
  auto spec_of = [&](const task::Episode& e) {
    task::EpisodeSpec s;
    s.episode_id = e.episode_id;
    s.scene_id = e.scene_id;
    s.start = {e.start_position, e.start_rotation};
    s.goal_category = *onav::goal_category_from_name(e.object_category);
    for (const task::GoalObject& g : task::goals_of(dataset, e)) {
      for (const task::ViewPoint& v : g.view_points) s.view_points.push_back(v.position);
    }
    return s;
  };

  for (const onav::Mode mode : {onav::Mode::kChallenge, onav::Mode::kTrain}) {
    const task::TaskConfig config = task::config_for(mode);
    task::Environment env(config, &renderer);
    std::mt19937_64 rng(options.seed);
    std::uniform_int_distribution<int> action(1, 3);
    size_t k = 0;
    env.reset(scene, spec_of(episodes[0]));
    sim::CameraSpec camera;
    camera.width = config.sensors.width;
    camera.height = config.sensors.height;
    camera.hfov = config.sensors.hfov;
    sim::Frame frame;
    // Steps and renders alternate in blocks of kBlock: a block of environment steps, then the
    // very same views rendered alone, so that a drift of the shared machine's speed falls on
    // both sides of the ratio alike (on this shared machine a 480x640 render alone took 2.6 to
    // 4.2 ms in consecutive runs, so two phases timed one after the other did not compare).
    // The step's stages are timed apart: reset (each 500 steps), step (body, distance,
    // metrics, trace) and observe (render and sensors).
    constexpr int kBlock = 32;
    std::vector<Eigen::Isometry3f> cameras(kBlock);
    double reset_s = 0, step_s = 0, observe_s = 0, steps_s = 0, renders_s = 0;
    size_t stages = 0;
    for (int round = -1; round < 3 || steps_s + renders_s < 2 * budget; ++round) {
      const bool counted = round >= 0;  // the first round warms up
      Clock::time_point block = Clock::now();
      for (int j = 0; j < kBlock; ++j) {
        const Clock::time_point a = Clock::now();
        if (env.done()) env.reset(scene, spec_of(episodes[++k % episodes.size()]));
        const Clock::time_point b = Clock::now();
        env.step(static_cast<onav::Action>(action(rng)));
        const Clock::time_point c = Clock::now();
        env.observe();
        if (counted) {
          reset_s += std::chrono::duration<double>(b - a).count();
          step_s += std::chrono::duration<double>(c - b).count();
          observe_s += seconds_since(c);
        }
        cameras[static_cast<size_t>(j)] = sim::camera_pose(env.pose(), env.pitch());
      }
      if (counted) {
        steps_s += seconds_since(block);
        stages += kBlock;
      }
      block = Clock::now();
      for (const Eigen::Isometry3f& pose : cameras) {
        renderer.render(*scene, pose, camera, sim::kRgb | sim::kDepth | sim::kCategories, &frame);
      }
      if (counted) renders_s += seconds_since(block);
    }
    const double steps = static_cast<double>(stages) / steps_s;
    const double renders = static_cast<double>(stages) / renders_s;
    const std::string name = mode == onav::Mode::kChallenge ? "challenge_480x640" : "train_240x320";
    emit(suite, "env_steps_per_s_" + name, steps, "steps/s", "random forward/turns");
    emit(suite, "render_only_fps_" + name, renders, "fps", "rgb + depth + categories, what observe() renders");
    emit(suite, "overhead_vs_render_" + name, renders / steps, "ratio",
         "step time / render-only time (goal < 1.10)");
    const double per = 1e6 / static_cast<double>(std::max<size_t>(stages, 1));
    emit(suite, "reset_us_" + name, reset_s * per, "us", "Environment::reset, per step (one in 500 steps)");
    emit(suite, "step_us_" + name, step_s * per, "us", "Environment::step: body, distance, metrics, trace");
    emit(suite, "observe_us_" + name, observe_s * per, "us", "Environment::observe: render and sensors");
    emit(suite, "render_us_" + name, 1e6 / renders, "us", "the renderer alone, the same cameras");
  }

  // the oracle: planning plus stepping, whole episodes, rendering nothing (it needs no
  // observation: the environment in stages)
  {
    task::Environment env(task::config_for(onav::Mode::kChallenge), &renderer);
    std::unique_ptr<onav::Agent> oracle = task::make_oracle(&env);
    const size_t n = std::min<size_t>(episodes.size(), options.quick ? 3 : 10);
    double success = 0;
    t0 = Clock::now();
    for (size_t i = 0; i < n; ++i) {
      env.reset(scene, spec_of(episodes[i]));
      oracle->reset(task::session_info(env.config()), {}, {});
      while (!env.done()) env.step(oracle->act({}));
      success += env.metrics().success;
    }
    emit(suite, "oracle_episodes_per_s", static_cast<double>(n) / seconds_since(t0), "episodes/s",
         "challenge mode, success " + std::to_string(success / static_cast<double>(n)));
  }
  return 0;
}

}  // namespace onav::bench
