// Poses of the agent's body and camera (spec/CHALLENGE.md, "Coordinates"): world frame y up,
// right-handed, metres; the agent looks along its local -z; yaw turns about +y.
#pragma once

#include <numbers>

#include <Eigen/Geometry>

namespace onav::sim {

// Where the body stands: `position` is the point on the floor under the body's axis (world
// frame, metres); `rotation` turns the body frame into the world frame (a yaw about +y for
// every pose the simulator produces).
struct AgentPose {
  Eigen::Vector3f position = Eigen::Vector3f::Zero();
  Eigen::Quaternionf rotation = Eigen::Quaternionf::Identity();
};

// The challenge's camera: 0.88 m above the floor point, HFOV 79 deg.
inline constexpr float kCameraHeight = 0.88f;
inline constexpr float kDefaultHfovRad = 79.0f * std::numbers::pi_v<float> / 180.0f;

// A rotation of `yaw` radians about +y (positive turns left, as TURN_LEFT does).
Eigen::Quaternionf yaw_rotation(float yaw);
// The yaw angle of a rotation about +y (radians, in [-pi, pi]); the heading of its -z axis.
float yaw_of(const Eigen::Quaternionf& rotation);

// The camera's pose in the world (camera frame: x right, y up, looking along -z) for a body
// pose, a camera pitch (radians, positive looks up) and a camera height above the floor point.
Eigen::Isometry3f camera_pose(const AgentPose& body, float pitch, float height = kCameraHeight);

}  // namespace onav::sim
