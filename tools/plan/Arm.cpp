#include "tools/plan/Arm.hpp"

#include <numbers>

#include "datasets/Error.hpp"

namespace keyshape::plan {

Body Gripper::Open(double opening_m) {
  KS_THROW_UNLESS(opening_m >= 0 && opening_m <= kMaxOpening, opening_m);
  Body body;
  body.name = "gripper";
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0, 0, -0.049133);
  body.AddBox("palm", T, Eigen::Vector3d(0.146, 0.049521, 0.0725));
  for (const double side : {-1.0, 1.0}) {
    T.translation() = Eigen::Vector3d(side * (opening_m / 2 + kFingerThickness / 2), 0, kFingerCentre);
    body.AddBox(side < 0 ? "left_finger" : "right_finger", T,
                Eigen::Vector3d(kFingerThickness, kFingerWidth, kFingerLength));
  }
  return body;
}

Eigen::Isometry3d Gripper::T_flange_gripper() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0, 0, kFlangeOffset);
  T.linear() = Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

void ArmConfig::Validate() const {
  KS_THROW_UNLESS(base_world.allFinite() && std::isfinite(base_yaw_rad), "finite base pose");
}

const std::vector<double>& Arm::LinkRadii() {
  // Links 1-7 of the iiwa 14: its housings are 0.14-0.16 m across near the base and narrow towards the flange.
  static const std::vector<double> radii = {0.075, 0.075, 0.07, 0.07, 0.065, 0.06, 0.045};
  return radii;
}

Arm::Arm(const ArmConfig& config)
    : chain_(KinematicChain::FromUrdfText(KinematicChain::BuiltinUrdf("iiwa14"), "iiwa14.urdf",
                                          KinematicChain::BuiltinBaseLink("iiwa14"),
                                          KinematicChain::BuiltinFlangeLink("iiwa14"))) {
  config.Validate();
  T_world_base_.translation() = config.base_world;
  T_world_base_.linear() = Eigen::AngleAxisd(config.base_yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  // Each link's capsule runs from its joint to the next joint's origin (the flange for link 7), in the link's frame.
  for (int i = 0; i < chain_.dof(); ++i) {
    const Eigen::Vector3d next = i + 1 < chain_.dof() ? chain_.joints()[i + 1].T_previous_joint.translation()
                                                      : chain_.T_last_tip().translation();
    Body link;
    link.name = "iiwa_link_" + std::to_string(i + 1);
    link.AddCapsule("capsule", Eigen::Vector3d::Zero(), next, LinkRadii()[i]);
    links_.push_back(std::move(link));
  }
}

Eigen::Isometry3d Arm::GripperPose(const Eigen::VectorXd& q) const {
  return T_world_base_ * chain_.Forward(q) * Gripper::T_flange_gripper();
}

std::vector<std::pair<const Body*, Eigen::Isometry3d>> Arm::Links(const Eigen::VectorXd& q) const {
  const std::vector<Eigen::Isometry3d> frames = chain_.LinkFrames(q);
  std::vector<std::pair<const Body*, Eigen::Isometry3d>> links;
  for (int i = 0; i < chain_.dof(); ++i) links.emplace_back(&links_[i], T_world_base_ * frames[i]);
  return links;
}

Eigen::VectorXd Arm::Seed() const {
  Eigen::VectorXd q(7);
  q << 0, 0.5, 0, -1.5, 0, 1.1, 0;
  return q;
}

}  // namespace keyshape::plan
