#include "server/task/oracle.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "common/check.h"
#include "server/sim/navmesh.h"

namespace onav::task {

namespace {

constexpr float kPi = 3.14159265358979f;

float wrap(float a) {
  while (a > kPi) a -= 2 * kPi;
  while (a < -kPi) a += 2 * kPi;
  return a;
}

class Oracle : public InProcessAgent {
 public:
  std::string name() const override { return "oracle"; }
  void reset(const Environment&) override {}

  Action act(const Environment& env) override {
    const Rules& rules = env.config().rules;
    if (env.metrics().distance_to_goal < rules.success_distance) return Action::kStop;
    const sim::Path path = nearest_path(env);
    if (!std::isfinite(path.length) || path.points.size() < 2) return Action::kStop;

    // the first corner of the path far enough away to steer by
    const Eigen::Vector3f& here = env.pose().position;
    Eigen::Vector3f corner = path.points.back();
    for (size_t i = 1; i < path.points.size(); ++i) {
      const Eigen::Vector3f d = path.points[i] - here;
      if (Eigen::Vector2f(d.x(), d.z()).norm() > 0.05f) {
        corner = path.points[i];
        break;
      }
    }
    const Eigen::Vector3f d = corner - here;
    const float error = wrap(std::atan2(-d.x(), -d.z()) - sim::yaw_of(env.pose().rotation));
    if (std::abs(error) > rules.turn_angle / 2) return error > 0 ? Action::kTurnLeft : Action::kTurnRight;
    // blocked last step although heading along the path: the heading points into the edge
    // the path runs along, and the path lies on the side the error points to
    const std::vector<TraceStep>& trace = env.trace();
    if (!trace.empty() && trace.back().action == Action::kMoveForward && trace.back().collided) {
      return error >= 0 ? Action::kTurnLeft : Action::kTurnRight;
    }
    return Action::kMoveForward;
  }

 private:
  // the shortest path to the nearest view point: targets in order of Euclidean distance,
  // stopping once none left can be nearer
  static sim::Path nearest_path(const Environment& env) {
    const Eigen::Vector3f& here = env.pose().position;
    std::vector<std::pair<float, size_t>> order;
    const std::vector<Eigen::Vector3f>& vps = env.episode().view_points;
    order.reserve(vps.size());
    for (size_t i = 0; i < vps.size(); ++i) order.emplace_back((vps[i] - here).norm(), i);
    std::sort(order.begin(), order.end());
    sim::Path best;
    best.length = std::numeric_limits<float>::infinity();
    for (const auto& [euclidean, i] : order) {
      if (euclidean - 0.3f >= best.length) break;  // the slack covers snapping
      sim::Path p = env.nav().path(here, vps[i]);
      if (p.length < best.length) best = std::move(p);
    }
    return best;
  }
};

class RandomAgent : public InProcessAgent {
 public:
  RandomAgent(uint64_t seed, float stop_probability) : seed_(seed), stop_(stop_probability) {}
  std::string name() const override { return "random"; }
  void reset(const Environment& env) override {
    rng_.seed(seed_ ^ std::hash<std::string>{}(env.episode().episode_id));
  }
  Action act(const Environment& env) override {
    std::uniform_real_distribution<float> u(0, 1);
    if (u(rng_) < stop_) return Action::kStop;
    std::uniform_int_distribution<int> a(1, env.config().rules.num_actions - 1);
    return static_cast<Action>(a(rng_));
  }

 private:
  uint64_t seed_;
  float stop_;
  std::mt19937_64 rng_;
};

class ForwardAgent : public InProcessAgent {
 public:
  std::string name() const override { return "forward"; }
  void reset(const Environment&) override {}
  Action act(const Environment& env) override {
    const std::vector<TraceStep>& t = env.trace();
    if (!t.empty() && t.back().collided) return Action::kTurnLeft;
    return Action::kMoveForward;
  }
};

}  // namespace

std::unique_ptr<InProcessAgent> make_oracle() { return std::make_unique<Oracle>(); }
std::unique_ptr<InProcessAgent> make_random(uint64_t seed, float stop_probability) {
  return std::make_unique<RandomAgent>(seed, stop_probability);
}
std::unique_ptr<InProcessAgent> make_forward() { return std::make_unique<ForwardAgent>(); }

std::unique_ptr<InProcessAgent> make_agent(const std::string& name, uint64_t seed) {
  if (name == "oracle") return make_oracle();
  if (name == "random") return make_random(seed);
  if (name == "forward") return make_forward();
  throw Error("agent \"" + name + "\": unknown (choose oracle, random or forward)");
}

}  // namespace onav::task
