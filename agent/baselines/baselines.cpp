#include "agent/baselines/baselines.h"

#include <cmath>
#include <random>

#include "common/check.h"

namespace onav::agent {

namespace {

constexpr int kStop = 0, kMoveForward = 1, kTurnLeft = 2;

class RandomBaseline : public Agent {
 public:
  RandomBaseline(uint64_t seed, float stop_probability) : seed_(seed), stop_(stop_probability) {}
  std::string name() const override { return "random"; }
  void reset(const client::SessionInfo& session, const client::EpisodeInfo& episode,
             const client::Observation&) override {
    num_actions_ = session.num_actions;
    rng_.seed(episode_seed(seed_, episode));
  }
  int act(const client::Observation&) override {
    if (std::uniform_real_distribution<float>(0, 1)(rng_) < stop_) return kStop;
    return std::uniform_int_distribution<int>(1, num_actions_ - 1)(rng_);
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
  void reset(const client::SessionInfo&, const client::EpisodeInfo&, const client::Observation& first) override {
    last_ = -1;
    gps_ = first.gps;
  }
  int act(const client::Observation& observation) override {
    // how far the last action moved the agent
    const float dx = observation.gps[0] - gps_[0], dy = observation.gps[1] - gps_[1];
    const bool blocked = last_ == kMoveForward && std::hypot(dx, dy) < 0.8f * forward_step_;
    gps_ = observation.gps;
    last_ = blocked ? kTurnLeft : kMoveForward;
    return last_;
  }

 private:
  float forward_step_;
  int last_ = -1;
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
