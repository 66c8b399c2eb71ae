#include "server/sim/pose.h"

#include <cmath>

namespace onav::sim {

Eigen::Quaternionf yaw_rotation(float yaw) {
  return Eigen::Quaternionf(Eigen::AngleAxisf(yaw, Eigen::Vector3f::UnitY()));
}

float yaw_of(const Eigen::Quaternionf& rotation) {
  // heading of the rotated -z axis, measured from -z towards -x (left turns positive)
  const Eigen::Vector3f forward = rotation * Eigen::Vector3f(0, 0, -1);
  return std::atan2(-forward.x(), -forward.z());
}

Eigen::Isometry3f camera_pose(const AgentPose& body, float pitch, float height) {
  Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();
  pose.translate(body.position);
  pose.rotate(body.rotation);
  pose.translate(Eigen::Vector3f(0, height, 0));
  pose.rotate(Eigen::AngleAxisf(pitch, Eigen::Vector3f::UnitX()));
  return pose;
}

}  // namespace onav::sim
