#include "agent/baselines/baselines.h"

#include <cmath>
#include <random>

#include "common/check.h"

namespace onav::agent {

namespace {

class RandomBaseline : public Agent {
 public:
  RandomBaseline(uint64_t seed, float stop_probability) : seed_(seed), stop_(stop_probability) {}
  std::string name() const override { return "random"; }
  void reset(const SessionInfo& session, const EpisodeInfo& episode, const Observation&) override {
    num_actions_ = session.num_actions;
    rng_.seed(episode_seed(seed_, episode));
  }
  Action act(const Observation&) override {
    if (std::uniform_real_distribution<float>(0, 1)(rng_) < stop_) return Action::kStop;
    return static_cast<Action>(std::uniform_int_distribution<int>(1, num_actions_ - 1)(rng_));
  }

 private:
  uint64_t seed_;
  float stop_;
  int num_actions_ = 4;
  std::mt19937_64 rng_;
};

class ForwardBaseline : public Agent {
 public:
  explicit ForwardBaseline(float forward_step) : forward_step_(forward_step) {}
  std::string name() const override { return "forward"; }
  void reset(const SessionInfo&, const EpisodeInfo&, const Observation& first) override {
    last_ = Action::kStop;
    gps_ = first.gps;
  }
  Action act(const Observation& observation) override {
    // how far the last action moved the agent (the horizontal part of 2-D or 3-D gps)
    const float dx = observation.gps[0] - gps_[0];
    const float dy = observation.gps_size == 3 ? observation.gps[2] - gps_[2] : observation.gps[1] - gps_[1];
    const bool blocked = last_ == Action::kMoveForward && std::hypot(dx, dy) < 0.8f * forward_step_;
    gps_ = observation.gps;
    last_ = blocked ? Action::kTurnLeft : Action::kMoveForward;
    return last_;
  }

 private:
  float forward_step_;
  Action last_ = Action::kStop;
  std::array<float, 3> gps_ = {0, 0, 0};
};

}  // namespace

std::unique_ptr<Agent> make_random(uint64_t seed, float stop_probability) {
  return std::make_unique<RandomBaseline>(seed, stop_probability);
}

std::unique_ptr<Agent> make_forward(float forward_step) { return std::make_unique<ForwardBaseline>(forward_step); }

std::unique_ptr<Agent> make_baseline(const std::string& name, uint64_t seed, float stop_probability) {
  if (name == "random") return make_random(seed, stop_probability);
  if (name == "forward") return make_forward();
  throw Error("--baseline: \"" + name + "\" is not a baseline (random, forward)");
}

}  // namespace onav::agent
