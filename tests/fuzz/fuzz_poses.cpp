// Trajectories in TUM's format: a scan's poses.txt and TUM's groundtruth.txt (ReadTumTrajectory).
#include <cmath>

#include "datasets/Error.hpp"
#include "datasets/Pose.hpp"
#include "tests/fuzz/Harness.hpp"

KEYSHAPE_FUZZ_TARGET(poses) {
  const auto path = keyshape::fuzz::Scratch() / "poses.txt";
  keyshape::fuzz::WriteBytes(path, keyshape::fuzz::View(data, size));
  try {
    for (const auto& pose : keyshape::ReadTumTrajectory(path)) {
      // A pose that is read is a finite rigid motion.
      if (!pose.T_world_camera.matrix().allFinite()) __builtin_trap();
      const Eigen::Matrix3d R = pose.T_world_camera.linear();
      if ((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6) __builtin_trap();
    }
    return true;
  } catch (const keyshape::InputError& error) {
    return keyshape::fuzz::Refused(error);
  }
}
