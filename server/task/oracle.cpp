#include "server/task/oracle.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <queue>
#include <unordered_map>

#include "common/check.h"
#include "server/sim/navmesh.h"

namespace onav::task {

namespace {


// Plans over the agent's own motion: A* over body poses reachable with MOVE_FORWARD, TURN_LEFT
// and TURN_RIGHT (forward moves predicted exactly by the environment's body), the cost the
// path length (plus a small price per turn), the heuristic the geodesic distance to the
// nearest view point less the success distance. Poses closer than 2 cm and of the same heading
// are one search state. The plan ends where the distance to the goal is under the success
// distance, then STOP. It replans if the world ever disagrees with the plan.
class Oracle : public Agent {
 public:
  explicit Oracle(const Environment* env) : env_(env) {}
  std::string name() const override { return "oracle"; }
  void reset(const SessionInfo&, const EpisodeInfo&, const Observation&) override {
    distance_cache_.clear();
    goals_ready_ = false;
    plan_.clear();
    expected_.clear();
    next_ = 0;
  }

  Action act(const Observation&) override {
    const Environment& env = *env_;
    const Rules& rules = env.config().rules;
    if (env.metrics().distance_to_goal < rules.success_distance) return Action::kStop;
    // follow the plan while the body is where the plan expects it, facing the same way (a
    // caller may have executed another action: the trainer's DAgger does). Turned away on the
    // plan's spot: turn back, and the plan goes on from there. Moved off it: plan anew.
    if (next_ < plan_.size()) {
      const sim::AgentPose& want = next_ > 0 ? expected_[next_ - 1] : start_;
      if ((env.pose().position - want.position).norm() > 1e-4f) {
        plan_.clear();
      } else if (env.pose().rotation.angularDistance(want.rotation) > 1e-3f) {
        float turn = sim::yaw_of(want.rotation) - sim::yaw_of(env.pose().rotation);
        turn = std::remainder(turn, 2 * std::numbers::pi_v<float>);
        return turn > 0 ? Action::kTurnLeft : Action::kTurnRight;
      }
    }
    if (next_ >= plan_.size()) {
      plan(env);
      next_ = 0;
      if (plan_.empty()) return Action::kStop;  // no pose within reach is nearer: give up
    }
    return plan_[next_++];
  }

 private:
  struct Node {
    sim::AgentPose pose;
    int heading = 0;        // turns from the start of the search
    float g = 0;            // cost so far
    float h = 0;            // heuristic
    int parent = -1;
    Action action = Action::kStop;
  };

  void plan(const Environment& env) {
    start_ = env.pose();
    const Rules& rules = env.config().rules;
    const int turns = static_cast<int>(std::lround(2 * std::numbers::pi_v<float> / rules.turn_angle));
    // a turn costs 1 cm: among paths of equal length, the one with fewer turns
    constexpr float turn_cost = 0.01f;
    // plain A* (weight 1): weighted A* found paths 10-20 % longer, which SPL would show
    // poses within 4 cm (and of one heading) are one state: 2 cm gave the same SPL at twice
    // the nodes
    constexpr float kCell = 0.04f;
    constexpr float kHeuristicCell = 0.12f;
    constexpr float kHeuristicSlack = 0.21f;  // the heuristic's largest error: a 12 cm cell's diagonal
    constexpr size_t kMaxNodes = 400000;
    if (!goals_ready_) {
      goals_ = env.nav().prepare_goals(env.episode().view_points);
      goals_ready_ = true;
    }
    const sim::NavGoals& goals = goals_;

    std::vector<Node> nodes;
    std::unordered_map<uint64_t, int> seen;                  // state -> node
    const auto cell = [](const Eigen::Vector3f& p, float size) {
      const auto q = [&](float v) { return static_cast<uint64_t>(static_cast<int64_t>(std::floor(v / size)) + (1 << 20)) & 0x1FFFFF; };
      return q(p.x()) | (q(p.y()) << 21) | (q(p.z()) << 42);
    };
    auto cell_of = [&](const Eigen::Vector3f& p) { return cell(p, kCell); };
    // the heuristic: the geodesic distance at the first point seen of its cell, kept for the
    // episode (a replan reuses it). The geodesic to hundreds of view points is the search's
    // cost: 12 cm cells need a ninth of the queries of 4 cm ones for an error under 17 cm.
    auto distance = [&](const Eigen::Vector3f& p) {
      const uint64_t c = cell(p, kHeuristicCell);
      auto it = distance_cache_.find(c);
      if (it != distance_cache_.end()) return it->second;
      const float d = env.nav().geodesic_distance(p, goals);
      distance_cache_.emplace(c, d);
      return d;
    };
    auto key = [&](const Eigen::Vector3f& p, int heading) {
      return cell_of(p) * 16 + static_cast<uint64_t>(((heading % turns) + turns) % turns);
    };
    using Entry = std::pair<float, int>;  // f, node
    std::priority_queue<Entry, std::vector<Entry>, std::greater<>> open;
    auto push = [&](Node n) {
      const uint64_t k = key(n.pose.position, n.heading);
      auto it = seen.find(k);
      if (it != seen.end() && nodes[static_cast<size_t>(it->second)].g <= n.g) return;
      nodes.push_back(n);
      const int id = static_cast<int>(nodes.size()) - 1;
      seen[k] = id;
      open.emplace(n.g + n.h, id);
    };

    Node start;
    start.pose = env.pose();
    start.h = std::max(0.0f, distance(start.pose.position) - rules.success_distance);
    push(start);
    int goal = -1;
    while (!open.empty() && nodes.size() < kMaxNodes) {
      const auto [f, id] = open.top();
      open.pop();
      const Node n = nodes[static_cast<size_t>(id)];
      if (f > n.g + n.h + 1e-6f) continue;  // a stale entry
      if (seen[key(n.pose.position, n.heading)] != id) continue;
      if (n.h <= kHeuristicSlack && env.distance_from(n.pose.position) < rules.success_distance) {
        goal = id;
        break;
      }
      // forward
      const sim::MoveResult m = env.predict_forward(n.pose);
      if (m.moved > 1e-3f) {
        Node c = n;
        c.pose = m.pose;
        c.g = n.g + (m.pose.position - n.pose.position).norm();
        c.h = std::max(0.0f, distance(c.pose.position) - rules.success_distance);
        c.parent = id;
        c.action = Action::kMoveForward;
        if (std::isfinite(c.h)) push(c);
      }
      // turns
      for (const int dir : {1, -1}) {
        Node c = n;
        c.pose.rotation = (n.pose.rotation * sim::yaw_rotation(static_cast<float>(dir) * rules.turn_angle)).normalized();
        c.heading = n.heading + dir;
        c.g = n.g + turn_cost;
        c.parent = id;
        c.action = dir > 0 ? Action::kTurnLeft : Action::kTurnRight;
        push(c);
      }
    }
    plan_.clear();
    expected_.clear();
    if (goal < 0) return;
    for (int id = goal; nodes[static_cast<size_t>(id)].parent >= 0; id = nodes[static_cast<size_t>(id)].parent) {
      plan_.push_back(nodes[static_cast<size_t>(id)].action);
      expected_.push_back(nodes[static_cast<size_t>(id)].pose);
    }
    std::reverse(plan_.begin(), plan_.end());
    std::reverse(expected_.begin(), expected_.end());
    plan_.push_back(Action::kStop);
    expected_.push_back(expected_.empty() ? env.pose() : expected_.back());
  }

  const Environment* env_;
  std::vector<Action> plan_;
  sim::NavGoals goals_;  // the episode's view points, prepared at its first plan
  bool goals_ready_ = false;
  std::unordered_map<uint64_t, float> distance_cache_;  // heuristic cell -> geodesic distance, this episode's
  std::vector<sim::AgentPose> expected_;  // the body's pose after each planned action
  sim::AgentPose start_;                  // where the plan starts
  size_t next_ = 0;
};

}  // namespace

std::unique_ptr<Agent> make_oracle(const Environment* env) {
  ONAV_CHECK(env != nullptr);
  return std::make_unique<Oracle>(env);
}

}  // namespace onav::task
