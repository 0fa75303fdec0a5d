#pragma once
/// `simulate --robot`: the wrist camera carried by a simulated arm. Each viewpoint of the scan's path is reached by
/// inverse kinematics from the previous one (joint limits kept); the scan records the joint angles with encoder noise
/// and a hand-eye calibration with an error, as a real rig's log would; the truth keeps the exact ones.

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "datasets/RobotScan.hpp"
#include "datasets/Scan.hpp"
#include "tools/sim/Random.hpp"
#include "tools/sim/Trajectory.hpp"

namespace keyshape::sim {

struct ArmConfig {
  std::string robot;                  ///< "": a free-flying camera (no joints); else a built-in robot ("iiwa14")
  double hand_eye_error_mm = 5;       ///< of the recorded hand-eye calibration, against the true mount
  double hand_eye_error_deg = 1;
  double joint_noise_deg = 0.02;      ///< standard deviation of each recorded joint angle (encoder noise)
  /// Where the arm's base stands on the table (world frame: table top z = 0, centred at the origin), facing +x.
  Eigen::Vector3d base_world{-0.42, 0.0, 0.0};

  bool enabled() const { return !robot.empty(); }
  void Validate() const;
};

/// scan.json's "robot" of the arm's scans.
RobotInfo ArmRobotInfo(const ArmConfig& config);

/// The path of a wrist camera that the arm can reach over the object (a hemisphere cap around its far side), in place
/// of the free camera's TrajectoryConfig.
TrajectoryConfig ArmTrajectory();
/// How far from the scan spot the object may rest on the table in an arm's scans (the free camera's is 0.10 m).
inline constexpr double kArmWorkspaceHalfM = 0.04;

/// The true mount of the simulated camera on the flange: 6.5 cm off the flange axis, 3.5 cm out, looking along it.
Eigen::Isometry3d SimulatedHandEye();

/// The recorded hand-eye calibration of a run: the true mount with an error of config's size in a random direction.
/// One per run (one rig), drawn from `rng`.
HandEye RecordedHandEye(const ArmConfig& config, Rng& rng);

/// One scan flown by the arm.
struct ArmScan {
  RobotInfo robot;
  std::vector<JointSample> true_joints;      ///< reach the views exactly
  std::vector<JointSample> recorded_joints;  ///< with encoder noise
  std::vector<Eigen::Isometry3d> truth_poses;     ///< FK(true joints) * true mount
  std::vector<Eigen::Isometry3d> reported_poses;  ///< FK(recorded joints) * recorded hand-eye: the scan's poses.txt
};

/// Reaches every view in `views` (T_world_camera) with the arm, at `seconds_per_frame` apart. Throws
/// std::invalid_argument naming the first view the arm cannot reach.
ArmScan FlyArm(const std::vector<Eigen::Isometry3d>& views, const ArmConfig& config, const HandEye& recorded_hand_eye,
               Rng& rng, double seconds_per_frame = 0.2);

}  // namespace keyshape::sim
