// A robot scan's own files: the joint log, hand_eye.json and a URDF (LoadRobot, ReadJointLog, ReadHandEye). The first
// byte picks which file the rest is: 0 joints.txt and 1 hand_eye.json of the built-in iiwa14, 2 a URDF whose "tool"
// link is the flange (the seed: a 3-joint arm with revolute, prismatic and continuous joints). The other files are
// valid.
#include <cmath>
#include <string>

#include "datasets/Error.hpp"
#include "datasets/RobotScan.hpp"
#include "tests/fuzz/Harness.hpp"

KEYSHAPE_FUZZ_TARGET(robot_files) {
  if (size == 0) return false;
  const int which = data[0] % 3;
  const auto scan = keyshape::fuzz::Scratch();
  const auto bytes = keyshape::fuzz::View(data + 1, size - 1);
  keyshape::RobotInfo robot;
  if (which == 2) {
    robot.model = "arm.urdf";
    robot.flange_link = "tool";
    keyshape::fuzz::WriteBytes(scan / "arm.urdf", bytes);
  }
  try {
    const keyshape::KinematicChain chain = keyshape::LoadRobot(scan, robot);
    std::string log = "# index time q...\n";
    for (int i = 0; i < 2; ++i) {
      log += std::to_string(i) + " 0";
      for (int j = 0; j < chain.dof(); ++j) log += " 0";
      log += "\n";
    }
    keyshape::fuzz::WriteBytes(keyshape::JointsPath(scan), which == 0 ? bytes : std::string_view(log));
    if (which != 1) keyshape::WriteHandEye(keyshape::HandEyePath(scan), keyshape::HandEye{});
    else keyshape::fuzz::WriteBytes(keyshape::HandEyePath(scan), bytes);
    const auto joints = keyshape::ReadJointLog(keyshape::JointsPath(scan), chain, 2);
    const keyshape::HandEye hand_eye = keyshape::ReadHandEye(keyshape::HandEyePath(scan), chain.dof());
    // What is read is usable: angles within the limits, a rigid mount, finite poses.
    const Eigen::Matrix3d R = hand_eye.T_flange_camera.linear();
    if ((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6) __builtin_trap();
    for (const auto& sample : joints) {
      if (chain.FirstOutOfLimits(sample.q) != -1) __builtin_trap();
      const Eigen::VectorXd q = hand_eye.joint_offsets_rad.size() ? Eigen::VectorXd(sample.q + hand_eye.joint_offsets_rad) : sample.q;
      if (!(chain.Forward(q) * hand_eye.T_flange_camera).matrix().allFinite()) __builtin_trap();
    }
    return true;
  } catch (const keyshape::InputError& error) {
    return keyshape::fuzz::Refused(error);
  }
}
