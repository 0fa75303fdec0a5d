#pragma once
/// Serial-arm kinematics: a chain of joints read from a URDF (parsed with urdfdom), forward kinematics to the chain's
/// tip link, its geometric Jacobian, joint limits, and damped-least-squares inverse kinematics. The KUKA LBR iiwa 14
/// R820 is built in ("iiwa14").

#include <filesystem>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace keyshape {

/// One moving joint of the chain, with the fixed joints before it folded into its origin.
struct ChainJoint {
  std::string name;
  bool prismatic = false;                                      ///< false: revolute or continuous
  Eigen::Isometry3d T_previous_joint = Eigen::Isometry3d::Identity();  ///< previous moving joint's frame (the base
                                                               ///< link for the first) to this joint's frame, at q = 0
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();             ///< unit, in this joint's frame
  double lower = -std::numeric_limits<double>::infinity();     ///< radians (metres when prismatic)
  double upper = std::numeric_limits<double>::infinity();
};

class KinematicChain {
 public:
  /// The chain from `base_link` to `tip_link` of the URDF file at `urdf`. An empty `base_link` means the URDF's root
  /// link. Throws InputError naming the file when it cannot be read or parsed, when a link is missing (naming the link
  /// and listing the URDF's links), when `tip_link` is not below `base_link`, or when a joint on the chain is of a type
  /// other than fixed, revolute, continuous or prismatic, or has a zero axis or lower limit > upper limit.
  static KinematicChain FromUrdfFile(const std::filesystem::path& urdf, const std::string& base_link,
                                     const std::string& tip_link);
  /// The same from URDF text; `file` names it in errors.
  static KinematicChain FromUrdfText(const std::string& urdf, const std::filesystem::path& file,
                                     const std::string& base_link, const std::string& tip_link);

  /// Names of the built-in robots: {"iiwa14"}.
  static std::vector<std::string> BuiltinNames();
  /// URDF text of built-in robot `name` (std::invalid_argument for an unknown name, listing the known ones).
  static const std::string& BuiltinUrdf(const std::string& name);
  /// Default base and flange links of built-in robot `name` (iiwa14: "iiwa_link_0", "iiwa_link_ee_kuka"). As in
  /// Drake's iiwa14 model, iiwa_link_ee_kuka is KUKA's flange frame (z out of the flange, the orientation of
  /// iiwa_link_7: the frame KUKA's own hand-eye calibration refers to); iiwa_link_ee, at the same origin, is Drake's
  /// tool frame with its x axis out of the flange. A scan can name either as its flange_link.
  static std::string BuiltinBaseLink(const std::string& name);
  static std::string BuiltinFlangeLink(const std::string& name);

  int dof() const { return static_cast<int>(joints_.size()); }
  const std::vector<ChainJoint>& joints() const { return joints_; }
  const std::string& base_link() const { return base_link_; }
  const std::string& tip_link() const { return tip_link_; }
  /// Fixed transform from the last moving joint's frame to the tip link.
  const Eigen::Isometry3d& T_last_tip() const { return T_last_tip_; }

  /// T_base_tip at joint positions `q` (size dof(); std::invalid_argument otherwise).
  Eigen::Isometry3d Forward(const Eigen::VectorXd& q) const;
  /// T_base_joint of every moving joint at `q`, after its own motion (the frame of the link it moves), then T_base_tip:
  /// dof() + 1 frames, the last equal to Forward(q). A planner places each link's collision shapes with them.
  std::vector<Eigen::Isometry3d> LinkFrames(const Eigen::VectorXd& q) const;
  /// Geometric Jacobian at `q`, in the base frame: rows 0-2 the tip origin's linear velocity, rows 3-5 the tip's
  /// angular velocity, per unit joint velocity.
  Eigen::Matrix<double, 6, Eigen::Dynamic> Jacobian(const Eigen::VectorXd& q) const;
  /// Index of the first joint whose position lies outside its limits by more than `tolerance`, or -1.
  int FirstOutOfLimits(const Eigen::VectorXd& q, double tolerance = 1e-9) const;

 private:
  std::string base_link_, tip_link_;
  std::vector<ChainJoint> joints_;
  Eigen::Isometry3d T_last_tip_ = Eigen::Isometry3d::Identity();
};

/// Runs `parse` with urdfdom's console messages (console_bridge's) captured instead of printed, and returns the first
/// error it logged, or the message of an exception `parse` threw ("" when neither). One such call runs at a time: the
/// handler is process-wide. libsdformat, which tries a file it cannot read as SDFormat as URDF, parses inside it too.
std::string WithUrdfLogCaptured(const std::function<void()>& parse);

struct IkConfig {
  int max_iterations = 300;
  double tolerance_m = 1e-7;    ///< position error of the tip at which it has converged
  double tolerance_rad = 1e-7;  ///< rotation error (angle) likewise
  double damping = 1e-2;        ///< of the damped least squares step at first; x10 after a step that raises the
                                ///< error, /10 (down to damping / 1000) after one that lowers it
  double limit_margin = 0.02;   ///< radians (metres) kept from each limit by the solution when it can
  int restarts = 20;            ///< tries from seeds drawn within the limits when the given seed does not converge

  /// Throws std::invalid_argument for a negative count, margin or damping, or a tolerance <= 0.
  void Validate() const;
};

/// Joint positions within the chain's limits whose tip reaches `T_base_tip_goal`, starting from `q_seed` (e.g. the
/// previous solution along a path, so that consecutive solutions stay close). Damped least squares with the step's
/// null-space pulled toward the middle of the limits; then deterministic restarts. nullopt when no try converges.
std::optional<Eigen::VectorXd> InverseKinematics(const KinematicChain& chain, const Eigen::Isometry3d& T_base_tip_goal,
                                                 const Eigen::VectorXd& q_seed, const IkConfig& config = {});

}  // namespace keyshape
