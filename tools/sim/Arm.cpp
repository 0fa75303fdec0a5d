#include "tools/sim/Arm.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "datasets/Error.hpp"
#include "datasets/Robot.hpp"

namespace keyshape::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

Eigen::Vector3d RandomDirection(Rng& rng) {
  Eigen::Vector3d v;
  do {
    v = Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
  } while (v.norm() < 1e-6);
  return v.normalized();
}

}  // namespace

void ArmConfig::Validate() const {
  if (!enabled()) return;
  const auto names = KinematicChain::BuiltinNames();
  KS_THROW_UNLESS(std::find(names.begin(), names.end(), robot) != names.end(), "unknown robot", robot);
  KS_THROW_UNLESS(std::isfinite(hand_eye_error_mm) && hand_eye_error_mm >= 0 && hand_eye_error_mm <= 100, hand_eye_error_mm);
  KS_THROW_UNLESS(std::isfinite(hand_eye_error_deg) && hand_eye_error_deg >= 0 && hand_eye_error_deg <= 30, hand_eye_error_deg);
  KS_THROW_UNLESS(std::isfinite(joint_noise_deg) && joint_noise_deg >= 0 && joint_noise_deg <= 5, joint_noise_deg);
  KS_THROW_UNLESS(base_world.allFinite());
}

RobotInfo ArmRobotInfo(const ArmConfig& config) {
  RobotInfo robot;
  robot.model = config.robot;
  robot.base_link = KinematicChain::BuiltinBaseLink(config.robot);
  robot.flange_link = KinematicChain::BuiltinFlangeLink(config.robot);
  robot.T_world_base = Eigen::Matrix4d::Identity();
  robot.T_world_base.topRightCorner<3, 1>() = config.base_world;
  return robot;
}

TrajectoryConfig ArmTrajectory() {
  TrajectoryConfig trajectory;
  // The arm stands 0.42 m from the scan spot; a wrist camera there reaches over the object. Views close to the base
  // need the elbow folded beyond A4's 120 degrees, low views on the far side beyond its reach: the sweep goes around the
  // far side, high and close (every view of 200 random paths reached: Simulate.ARobotScanLogsJointsThatReachEveryView checks 25).
  trajectory.min_elevation_deg = 58;
  trajectory.max_elevation_deg = 82;
  trajectory.min_distance_m = 0.30;
  trajectory.max_distance_m = 0.36;
  trajectory.azimuth_span_deg = 180;
  trajectory.azimuth_center_deg = 0;  // the far side of the object, seen from the arm
  return trajectory;
}

Eigen::Isometry3d SimulatedHandEye() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.065, 0.0, 0.035);
  return T;
}

HandEye RecordedHandEye(const ArmConfig& config, Rng& rng) {
  Eigen::Isometry3d error = Eigen::Isometry3d::Identity();
  error.translation() = 1e-3 * config.hand_eye_error_mm * RandomDirection(rng);
  error.linear() = Eigen::AngleAxisd(config.hand_eye_error_deg * kDeg, RandomDirection(rng)).toRotationMatrix();
  HandEye recorded;
  recorded.T_flange_camera = SimulatedHandEye() * error;
  recorded.source = "keyshape simulate: the recorded calibration (truth/hand_eye.json has the true mount)";
  return recorded;
}

ArmScan FlyArm(const std::vector<Eigen::Isometry3d>& views, const ArmConfig& config, const HandEye& recorded_hand_eye,
               Rng& rng, double seconds_per_frame) {
  config.Validate();
  KS_THROW_UNLESS(config.enabled());
  ArmScan scan;
  scan.robot = ArmRobotInfo(config);
  const Eigen::Isometry3d T_world_base(scan.robot.T_world_base);
  const KinematicChain chain = LoadRobot({}, scan.robot);  // a built-in robot: no scan folder to read
  const Eigen::Isometry3d X = SimulatedHandEye();
  // A posture above the table, elbow up: the first view's solution is sought from here.
  Eigen::VectorXd q = Eigen::VectorXd::Zero(chain.dof());
  if (chain.dof() == 7) q << 0, 40 * kDeg, 0, -80 * kDeg, 0, 60 * kDeg, 0;
  for (size_t i = 0; i < views.size(); ++i) {
    const Eigen::Isometry3d goal = T_world_base.inverse() * views[i] * X.inverse();
    const auto solution = InverseKinematics(chain, goal, q);
    if (!solution) {
      throw std::invalid_argument("the arm cannot reach view " + std::to_string(i) + " (camera at " +
                                  std::to_string(views[i].translation().x()) + ", " +
                                  std::to_string(views[i].translation().y()) + ", " +
                                  std::to_string(views[i].translation().z()) + " m)");
    }
    q = *solution;
    const double time = seconds_per_frame * static_cast<double>(i);
    scan.true_joints.push_back({static_cast<int>(i), time, q});
    Eigen::VectorXd recorded = q;
    for (int j = 0; j < chain.dof(); ++j) {
      const auto& joint = chain.joints()[j];
      recorded[j] = std::clamp(q[j] + config.joint_noise_deg * kDeg * rng.Normal(), joint.lower, joint.upper);
    }
    scan.recorded_joints.push_back({static_cast<int>(i), time, recorded});
    scan.truth_poses.push_back(T_world_base * chain.Forward(q) * X);
    scan.reported_poses.push_back(T_world_base * chain.Forward(recorded) * recorded_hand_eye.T_flange_camera);
  }
  return scan;
}

}  // namespace keyshape::sim
