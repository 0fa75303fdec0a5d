#pragma once
/// A robot scan's own files (docs/robots.md; owners: docs/architecture.md): SCAN/joints.txt, the joint log
/// ("index time q1 ... qN", radians),
/// and SCAN/hand_eye.json, the camera's mount on the flange (T_flange_camera), with the arm named in scan.json
/// "robot" (a built-in robot or SCAN/<name>.urdf). The camera poses are their forward kinematics:
/// T_world_camera = T_world_base * FK(q + joint_offsets) * T_flange_camera.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "datasets/Robot.hpp"
#include "datasets/Scan.hpp"

namespace keyshape {

/// One line of joints.txt.
struct JointSample {
  int index = 0;        ///< frame index
  double time_s = 0;    ///< the log's time stamp (not used by the pipeline)
  Eigen::VectorXd q;    ///< joint angles, radians (metres for prismatic joints), in chain order
};

/// hand_eye.json: {"format": "keyshape-hand-eye", "version": 1, "T_flange_camera": 4 rows of 4 numbers,
/// "joint_offsets_rad": [...] (optional: added to every logged angle), "source": free text, "calibration": figures}.
struct HandEye {
  Eigen::Isometry3d T_flange_camera = Eigen::Isometry3d::Identity();
  Eigen::VectorXd joint_offsets_rad;  ///< empty: none
  std::string source;                 ///< e.g. "keyshape calibrate: 3 scans"
  std::map<std::string, double> calibration;  ///< figures of the estimate ("calibration" in the file; not read back)
};

inline constexpr const char* kHandEyeFormat = "keyshape-hand-eye";

/// Paths of the robot files inside a scan folder.
std::filesystem::path JointsPath(const std::filesystem::path& scan);
std::filesystem::path HandEyePath(const std::filesystem::path& scan);

/// The kinematic chain from the robot's base link to its flange link: a built-in model, or the URDF file in the scan
/// folder. Throws InputError naming the URDF (or scan.json for an unknown built-in name).
KinematicChain LoadRobot(const std::filesystem::path& scan, const RobotInfo& robot);

/// Reads joints.txt: `frames` lines (blank lines and '#' comments skipped), frame indices 0, 1, ... in order, each
/// with a time and chain.dof() finite angles within the chain's joint limits. Throws InputError naming the file and
/// the frame (wrong count of angles, an angle outside a limit naming the joint, a missing or extra frame).
std::vector<JointSample> ReadJointLog(const std::filesystem::path& path, const KinematicChain& chain, int frames);
/// Writes joints.txt atomically; numbers in their shortest exact form.
void WriteJointLog(const std::filesystem::path& path, const std::vector<JointSample>& samples);

/// Reads hand_eye.json; throws InputError naming the file when T_flange_camera is missing or not rigid, or when
/// joint_offsets_rad does not have `dof` finite entries.
HandEye ReadHandEye(const std::filesystem::path& path, int dof);
/// Writes hand_eye.json atomically.
void WriteHandEye(const std::filesystem::path& path, const HandEye& hand_eye);

/// Everything that gives a robot scan its poses.
struct RobotScan {
  KinematicChain chain;
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  std::vector<JointSample> joints;
  HandEye hand_eye;

  /// T_world_base * FK(q + joint_offsets) of every frame.
  std::vector<Eigen::Isometry3d> FlangePoses(const Eigen::VectorXd& joint_offsets_rad) const;
  /// The camera poses with `hand_eye` (by default the scan's own).
  std::vector<Eigen::Isometry3d> CameraPoses(const HandEye& hand_eye) const;
  std::vector<Eigen::Isometry3d> CameraPoses() const { return CameraPoses(hand_eye); }
};

/// Reads the robot, joints.txt and hand_eye.json of a scan whose scan.json (`info`) has a robot.
RobotScan ReadRobotScan(const std::filesystem::path& scan, const ScanInfo& info);

}  // namespace keyshape
