// The agent's body (ODE): a cylinder of the challenge's size against the scene's static
// triangle mesh, and onav's physical motion of MOVE_FORWARD (task::Motion::kPhysics, a training
// option). The challenge never tests the body (spec/CHALLENGE.md, "Actions"): under habitat's
// motion the body only measures where the agent intersects the scene (overlaps).
//
// BodyWorld holds one scene's collision geometry (immutable, shared). Body is one agent's
// collision state (owns its ODE space and cylinder); one per environment, one thread.
#pragma once

#include <memory>

#include <Eigen/Core>

#include "server/sim/pose.h"

namespace onav::sim {

class Scene;
class NavQuery;

struct BodyParams {
  float height = 0.88f;    // metres
  float radius = 0.18f;    // metres
  // The bottom of the collision cylinder sits this far above the floor point: the agent
  // steps over anything lower (the navmesh's max climb), so floors, thresholds and stair
  // treads do not block it.
  float step_height = 0.2f;  // metres
};

// The outcome of one forward move.
struct MoveResult {
  AgentPose pose;          // where the body ended: on the scene's surface under the navmesh
                           // (Body::move_forward), or on the navmesh itself (habitat's motion,
                           // task::Environment::predict_forward)
  float moved = 0;         // metres actually moved (horizontal displacement; 3-D for habitat's)
  bool collided = false;   // |moved|^2 + 1e-5 < |asked|^2, the challenge's rule
};

class BodyWorld {
 public:
  // The scene's static collision mesh. The scene must outlive the world.
  explicit BodyWorld(const Scene& scene, BodyParams params = {});
  ~BodyWorld();
  BodyWorld(const BodyWorld&) = delete;
  BodyWorld& operator=(const BodyWorld&) = delete;

  const BodyParams& params() const { return params_; }
  const Scene& scene() const { return scene_; }

  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  const Scene& scene_;
  BodyParams params_;
  std::unique_ptr<Impl> impl_;
};

class Body {
 public:
  explicit Body(const BodyWorld& world);
  ~Body();
  Body(const Body&) = delete;
  Body& operator=(const Body&) = delete;

  // Whether the body standing at `position` overlaps the scene's geometry.
  bool overlaps(const Eigen::Vector3f& position) const;

  // Moves `distance` metres along the body's -z from `pose`.
  // Sliding off (the challenge): the body stops where the straight segment first meets
  // geometry or leaves the navmesh (to 1 mm). Sliding on (a training option): the blocked
  // remainder of the move is projected onto the contact's tangent and tried again.
  // The end lies on the scene's surface under the navmesh (NavQuery's points do).
  MoveResult move_forward(const AgentPose& pose, float distance, bool sliding,
                          const NavQuery& nav) const;

 private:
  const BodyWorld& world_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace onav::sim
