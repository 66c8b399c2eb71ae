#include "server/sim/pose.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

namespace onav::sim {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;

TEST(Pose, YawRoundTripsAndTurnsLeft) {
  for (float yaw : {0.0f, 0.5f, -2.0f, 3.0f}) EXPECT_NEAR(yaw_of(yaw_rotation(yaw)), yaw, 1e-5f);
  // a quarter turn left takes the heading -z to -x
  const Eigen::Vector3f f = yaw_rotation(kPi / 2) * Eigen::Vector3f(0, 0, -1);
  EXPECT_TRUE(f.isApprox(Eigen::Vector3f(-1, 0, 0), 1e-5f)) << f.transpose();
}

TEST(Pose, CameraSitsAtItsHeightAndPitchLooksUp) {
  const AgentPose body{Eigen::Vector3f(1, 0.5f, -2), yaw_rotation(kPi / 2)};
  const Eigen::Isometry3f cam = camera_pose(body, 0);
  EXPECT_TRUE(cam.translation().isApprox(Eigen::Vector3f(1, 0.5f + kCameraHeight, -2)));
  EXPECT_TRUE((cam.linear() * Eigen::Vector3f(0, 0, -1)).isApprox(Eigen::Vector3f(-1, 0, 0), 1e-5f));
  const Eigen::Isometry3f up = camera_pose(body, kPi / 6);
  const Eigen::Vector3f look = up.linear() * Eigen::Vector3f(0, 0, -1);
  EXPECT_NEAR(look.y(), std::sin(kPi / 6), 1e-5f);
  EXPECT_TRUE(up.translation().isApprox(cam.translation()));
}

}  // namespace
}  // namespace onav::sim
