#pragma once
/// The robot a plan moves: the built-in KUKA LBR iiwa 14 (datasets/Robot.hpp's kinematics, flange frame
/// iiwa_link_ee_kuka) with capsules fitted to its links, because its URDF carries no collision shapes, and a Schunk
/// WSG 50 parallel gripper as its two finger boxes and palm (dimensions of Drake's schunk_wsg_50.sdf). Every
/// dimension is in docs/planning.md.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "datasets/Robot.hpp"
#include "tools/plan/Collision.hpp"

namespace keyshape::plan {

/// The WSG 50 in its own frame G: z the approach (out of the palm, along the fingers), x the closing direction, the
/// origin where Drake's model frame lies (the fingers' roots). The palm is a box 0.146 (x) x 0.0495 (y) x 0.0725 (z)
/// centred 0.049 m behind the origin; each finger a box 0.016 x 0.02 x 0.075 centred 0.025 m ahead of it, its inner
/// face half the opening from the axis. Mounted 0.069 m out of the iiwa's flange (Drake's 0.114 m from link 7), x along
/// the flange's y.
struct Gripper {
  static constexpr double kMaxOpening = 0.110;  ///< between the finger pads
  static constexpr double kFingerLength = 0.075, kFingerThickness = 0.016, kFingerWidth = 0.02;
  static constexpr double kFingerCentre = 0.025;  ///< along z
  static constexpr double kPinch = 0.045;         ///< along z: where the fingers hold an object (17.5 mm from the tips)
  static constexpr double kFlangeOffset = 0.069;  ///< along the flange's z
  /// The gripper open by `opening_m` between its pads.
  static Body Open(double opening_m);
  static Eigen::Isometry3d T_flange_gripper();
};

struct ArmConfig {
  /// The base on the table (the simulator's: table top z = 0, centred at the origin), facing +x. 0.55 m behind the
  /// table's centre: from the simulator's scanning spot (-0.42 m), a top-down grasp of an object less than about
  /// 0.45 m from the base would bend joint 4 past its 120 degrees.
  Eigen::Vector3d base_world{-0.55, 0.0, 0.0};
  double base_yaw_rad = 0;
  void Validate() const;
};

class Arm {
 public:
  explicit Arm(const ArmConfig& config = {});
  const KinematicChain& chain() const { return chain_; }
  const Eigen::Isometry3d& T_world_base() const { return T_world_base_; }
  /// T_world_gripper at joint positions `q`.
  Eigen::Isometry3d GripperPose(const Eigen::VectorXd& q) const;
  /// Each link's capsule body (link i moved by joint i + 1) placed at `q`: (body, T_world_link).
  std::vector<std::pair<const Body*, Eigen::Isometry3d>> Links(const Eigen::VectorXd& q) const;
  /// The links' capsules and their radii (metres), for docs and pictures.
  const std::vector<Body>& link_bodies() const { return links_; }
  static const std::vector<double>& LinkRadii();
  /// Where the arm stands idle before a plan: elbow up, the flange pointing down over the table.
  Eigen::VectorXd Seed() const;

 private:
  KinematicChain chain_;
  Eigen::Isometry3d T_world_base_ = Eigen::Isometry3d::Identity();
  std::vector<Body> links_;
};

}  // namespace keyshape::plan
