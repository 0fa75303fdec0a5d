#include "datasets/Robot.hpp"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <numbers>
#include <random>
#include <stdexcept>

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/Text.hpp"

namespace keyshape {
namespace {

using Matrix6X = Eigen::Matrix<double, 6, Eigen::Dynamic>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// The KUKA LBR iiwa 14 R820. Link frames, joint origins and axes, velocity and effort limits: Drake's
// manipulation/models/iiwa_description/urdf/iiwa14_no_collision.urdf (its rpy "pi pi pi" of iiwa_joint_ee is the
// identity, written here as "0 0 0"). As in Drake, iiwa_link_ee_kuka is KUKA's flange frame (z out of the flange) and
// iiwa_link_ee is that frame turned by -90 degrees about y (x out of the flange). Position limits: KUKA's data sheet of
// the LBR iiwa 14 R820 (A1, A3, A5 +-170 deg; A2, A4, A6 +-120 deg; A7 +-175 deg). Drake's visuals, inertias and its
// root link "base" (fixed at iiwa_link_0) are left out.
const char* const kIiwa14Urdf = R"(<?xml version="1.0"?>
<robot name="iiwa14">
  <link name="iiwa_link_0"/>
  <link name="iiwa_link_1"/>
  <link name="iiwa_link_2"/>
  <link name="iiwa_link_3"/>
  <link name="iiwa_link_4"/>
  <link name="iiwa_link_5"/>
  <link name="iiwa_link_6"/>
  <link name="iiwa_link_7"/>
  <link name="iiwa_link_ee_kuka"/>
  <link name="iiwa_link_ee"/>
  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/> <child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/> <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="320" velocity="1.4835298641951802"/>
  </joint>
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/> <child link="iiwa_link_2"/>
    <origin xyz="0 0 0.2025" rpy="1.570796326794897 0 3.141592653589793"/> <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="320" velocity="1.4835298641951802"/>
  </joint>
  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/> <child link="iiwa_link_3"/>
    <origin xyz="0 0.2045 0" rpy="1.570796326794897 0 3.141592653589793"/> <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="176" velocity="1.7453292519943295"/>
  </joint>
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/> <child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.570796326794897 0 0"/> <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="176" velocity="1.3089969389957472"/>
  </joint>
  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/> <child link="iiwa_link_5"/>
    <origin xyz="0 0.1845 0" rpy="-1.570796326794897 3.141592653589793 0"/> <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="110" velocity="2.2689280275926285"/>
  </joint>
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/> <child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.570796326794897 0 0"/> <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="40" velocity="2.356194490192345"/>
  </joint>
  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/> <child link="iiwa_link_7"/>
    <origin xyz="0 0.081 0" rpy="-1.570796326794897 3.141592653589793 0"/> <axis xyz="0 0 1"/>
    <limit lower="-3.0543261909900767" upper="3.0543261909900767" effort="40" velocity="2.356194490192345"/>
  </joint>
  <joint name="iiwa_joint_ee" type="fixed">
    <parent link="iiwa_link_7"/> <child link="iiwa_link_ee_kuka"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <joint name="tool0_joint" type="fixed">
    <parent link="iiwa_link_7"/> <child link="iiwa_link_ee"/>
    <origin xyz="0 0 0.045" rpy="0 -1.570796326794897 0"/>
  </joint>
</robot>
)";

std::string Quoted(const std::string& name) { return "\"" + name + "\""; }

/// Collects urdfdom's error messages while it parses, instead of letting it print them.
class CapturedLog : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR && first_error.empty()) first_error = text;
  }
  std::string first_error;
};

urdf::ModelInterfaceSharedPtr ParseUrdf(const std::string& urdf, const std::filesystem::path& file) {
  urdf::ModelInterfaceSharedPtr model;
  std::string first_error = WithUrdfLogCaptured([&] { model = urdf::parseURDF(urdf); });
  if (!model) throw InputError(file, "cannot be parsed as URDF" + (first_error.empty() ? "" : ": " + first_error));
  return model;
}

urdf::LinkConstSharedPtr RequireLink(const urdf::ModelInterface& model, const std::filesystem::path& file,
                                     const std::string& name) {
  if (auto link = model.getLink(name)) return link;
  std::string names;
  int listed = 0;
  for (const auto& [link_name, link] : model.links_) {
    if (listed++ == 40) {
      names += ", ... (" + std::to_string(model.links_.size()) + " links)";
      break;
    }
    names += (names.empty() ? "" : ", ") + link_name;
  }
  throw InputError(file, "no link " + Quoted(name) + " (links: " + names + ")");
}

Eigen::Isometry3d Origin(const urdf::Pose& pose) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  T.linear() = Eigen::Quaterniond(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  return T;
}

/// The moving joint `joint` (revolute, continuous or prismatic) with origin `T_previous_joint`.
ChainJoint MovingJoint(const urdf::Joint& joint, const std::filesystem::path& file,
                       const Eigen::Isometry3d& T_previous_joint) {
  ChainJoint moving;
  moving.name = joint.name;
  moving.prismatic = joint.type == urdf::Joint::PRISMATIC;
  moving.T_previous_joint = T_previous_joint;
  const Eigen::Vector3d axis(joint.axis.x, joint.axis.y, joint.axis.z);
  if (!axis.allFinite() || axis.norm() == 0) throw InputError(file, "joint " + Quoted(joint.name) + " has a zero axis");
  moving.axis = axis.normalized();
  if (joint.type != urdf::Joint::CONTINUOUS) {
    if (!joint.limits) throw InputError(file, "joint " + Quoted(joint.name) + " has no limits");
    moving.lower = joint.limits->lower;
    moving.upper = joint.limits->upper;
    if (!(moving.lower <= moving.upper)) {
      throw InputError(file, "joint " + Quoted(joint.name) + ": lower limit " + FormatDouble(moving.lower) +
                                 " > upper limit " + FormatDouble(moving.upper));
    }
  }
  return moving;
}

const char* JointTypeName(int type) {
  switch (type) {
    case urdf::Joint::FLOATING: return "floating";
    case urdf::Joint::PLANAR: return "planar";
    default: return "unknown";
  }
}

/// T_base_tip at `q`; with `jacobian`, also the geometric Jacobian in the base frame.
Eigen::Isometry3d Kinematics(const KinematicChain& chain, const Eigen::VectorXd& q, Matrix6X* jacobian,
                             std::vector<Eigen::Isometry3d>* frames = nullptr) {
  KS_THROW_UNLESS(q.size() == chain.dof(), q.size(), chain.dof());
  Eigen::Isometry3d T_base = Eigen::Isometry3d::Identity();
  for (int i = 0; i < chain.dof(); ++i) {
    const ChainJoint& joint = chain.joints()[i];
    T_base = T_base * joint.T_previous_joint;
    const Eigen::Vector3d axis_base = T_base.linear() * joint.axis;
    // Until the tip is known: the joint's axis and origin, both in the base frame.
    if (jacobian) jacobian->col(i) << T_base.translation(), axis_base;
    if (joint.prismatic) {
      T_base.translate(joint.axis * q[i]);
    } else {
      T_base.rotate(Eigen::AngleAxisd(q[i], joint.axis));
    }
    if (frames) frames->push_back(T_base);
  }
  T_base = T_base * chain.T_last_tip();
  if (frames) frames->push_back(T_base);
  if (jacobian) {
    for (int i = 0; i < chain.dof(); ++i) {
      const Eigen::Vector3d origin = jacobian->col(i).head<3>(), axis = jacobian->col(i).tail<3>();
      if (chain.joints()[i].prismatic) {
        jacobian->col(i) << axis, Eigen::Vector3d::Zero();
      } else {
        jacobian->col(i).head<3>() = axis.cross(T_base.translation() - origin);
      }
    }
  }
  return T_base;
}

}  // namespace

std::string WithUrdfLogCaptured(const std::function<void()>& parse) {
  // console_bridge's output handler is process-wide: one parse at a time swaps it.
  static std::mutex mutex;
  const std::lock_guard lock(mutex);
  CapturedLog log;
  console_bridge::useOutputHandler(&log);
  try {
    parse();
  } catch (const std::exception& error) {
    if (log.first_error.empty()) log.first_error = error.what();
  }
  console_bridge::restorePreviousOutputHandler();
  return log.first_error;
}

KinematicChain KinematicChain::FromUrdfFile(const std::filesystem::path& urdf, const std::string& base_link,
                                            const std::string& tip_link) {
  return FromUrdfText(ReadFileBytes(urdf), urdf, base_link, tip_link);
}

KinematicChain KinematicChain::FromUrdfText(const std::string& urdf, const std::filesystem::path& file,
                                            const std::string& base_link, const std::string& tip_link) {
  const urdf::ModelInterfaceSharedPtr model = ParseUrdf(urdf, file);
  KinematicChain chain;
  chain.base_link_ = base_link.empty() ? model->getRoot()->name : base_link;
  chain.tip_link_ = tip_link;
  RequireLink(*model, file, chain.base_link_);
  std::vector<urdf::JointConstSharedPtr> joints_up;  // from the tip up to the base
  for (auto link = RequireLink(*model, file, tip_link); link->name != chain.base_link_; link = link->getParent()) {
    if (!link->parent_joint) {
      throw InputError(file, "link " + Quoted(tip_link) + " is not below link " + Quoted(chain.base_link_));
    }
    joints_up.push_back(link->parent_joint);
  }
  Eigen::Isometry3d T_pending = Eigen::Isometry3d::Identity();  // fixed joints since the last moving one
  for (auto joint = joints_up.rbegin(); joint != joints_up.rend(); ++joint) {
    const int type = (*joint)->type;
    if (type != urdf::Joint::FIXED && type != urdf::Joint::REVOLUTE && type != urdf::Joint::CONTINUOUS &&
        type != urdf::Joint::PRISMATIC) {
      throw InputError(file, "joint " + Quoted((*joint)->name) + " is a " + JointTypeName(type) +
                                 " joint; a chain holds fixed, revolute, continuous and prismatic joints");
    }
    T_pending = T_pending * Origin((*joint)->parent_to_joint_origin_transform);
    if (type == urdf::Joint::FIXED) continue;
    chain.joints_.push_back(MovingJoint(**joint, file, T_pending));
    T_pending = Eigen::Isometry3d::Identity();
  }
  chain.T_last_tip_ = T_pending;
  return chain;
}

std::vector<std::string> KinematicChain::BuiltinNames() { return {"iiwa14"}; }

const std::string& KinematicChain::BuiltinUrdf(const std::string& name) {
  static const std::string iiwa14 = kIiwa14Urdf;
  if (name == "iiwa14") return iiwa14;
  std::string known;
  for (const std::string& builtin : BuiltinNames()) known += (known.empty() ? "" : ", ") + builtin;
  throw std::invalid_argument("no built-in robot " + Quoted(name) + " (built-in: " + known + ")");
}

std::string KinematicChain::BuiltinBaseLink(const std::string& name) {
  BuiltinUrdf(name);
  return "iiwa_link_0";
}

std::string KinematicChain::BuiltinFlangeLink(const std::string& name) {
  BuiltinUrdf(name);
  return "iiwa_link_ee_kuka";
}

Eigen::Isometry3d KinematicChain::Forward(const Eigen::VectorXd& q) const { return Kinematics(*this, q, nullptr); }

std::vector<Eigen::Isometry3d> KinematicChain::LinkFrames(const Eigen::VectorXd& q) const {
  std::vector<Eigen::Isometry3d> frames;
  frames.reserve(joints_.size() + 1);
  Kinematics(*this, q, nullptr, &frames);
  return frames;
}

Eigen::Matrix<double, 6, Eigen::Dynamic> KinematicChain::Jacobian(const Eigen::VectorXd& q) const {
  Matrix6X jacobian(6, dof());
  Kinematics(*this, q, &jacobian);
  return jacobian;
}

int KinematicChain::FirstOutOfLimits(const Eigen::VectorXd& q, double tolerance) const {
  KS_THROW_UNLESS(q.size() == dof(), q.size(), dof());
  for (int i = 0; i < dof(); ++i) {
    if (!(q[i] >= joints_[i].lower - tolerance && q[i] <= joints_[i].upper + tolerance)) return i;
  }
  return -1;
}

}  // namespace keyshape

namespace keyshape {
namespace {

/// Position error and rotation error (angle-axis of R_goal R^T), in the base frame.
Vector6d PoseError(const Eigen::Isometry3d& T_goal, const Eigen::Isometry3d& T) {
  const Eigen::AngleAxisd rotation(T_goal.linear() * T.linear().transpose());
  Vector6d error;
  error << T_goal.translation() - T.translation(), rotation.angle() * rotation.axis();
  return error;
}

bool Converged(const Vector6d& error, const IkConfig& config) {
  return error.head<3>().norm() <= config.tolerance_m && error.tail<3>().norm() <= config.tolerance_rad;
}

/// Joint bounds an IK try keeps to, and the middle its null-space term pulls toward (0 pull where unbounded).
struct Bounds {
  Eigen::VectorXd lower, upper, middle, pull_weight;
};

Bounds ChainBounds(const KinematicChain& chain, double margin) {
  const int n = chain.dof();
  Bounds bounds{Eigen::VectorXd(n), Eigen::VectorXd(n), Eigen::VectorXd::Zero(n), Eigen::VectorXd::Zero(n)};
  for (int i = 0; i < n; ++i) {
    const ChainJoint& joint = chain.joints()[i];
    const bool fits = joint.upper - joint.lower >= 2 * margin;
    bounds.lower[i] = fits ? joint.lower + margin : joint.lower;
    bounds.upper[i] = fits ? joint.upper - margin : joint.upper;
    if (std::isfinite(joint.lower) && std::isfinite(joint.upper)) {
      bounds.middle[i] = 0.5 * (joint.lower + joint.upper);
      bounds.pull_weight[i] = 1;
    }
  }
  return bounds;
}

// Above this 6-D error the step's null space pulls toward the middle of the limits; below it, plain damped least
// squares finishes (a damped null-space projector leaks into the task and would hold the error above tolerance).
constexpr double kPullBelowError = 1e-3;
constexpr double kPullGain = 0.1;
constexpr double kMaxStep = 0.5;  ///< largest joint change per iteration, radians (metres)
constexpr double kMaxDamping = 1e3;
constexpr double kMinDampingFactor = 1e-3;  ///< of config.damping: less damping after good steps speeds convergence
                                            ///< near a singularity (a stretched elbow), where damped steps crawl

struct Descent {
  Eigen::VectorXd q;
  bool converged = false;
};

/// Damped least squares from `q` within `bounds`, Levenberg-Marquardt style: the damping grows tenfold when a step
/// does not lower the error (the step is then retried) and shrinks tenfold, down to kMinDampingFactor * config.damping,
/// when one does; the descent gives up once the damping passes kMaxDamping.
Descent Descend(const KinematicChain& chain, const Eigen::Isometry3d& T_goal, Eigen::VectorXd q, const Bounds& bounds,
                const IkConfig& config) {
  Matrix6X jacobian(6, chain.dof()), next_jacobian(6, chain.dof());
  Vector6d error = PoseError(T_goal, Kinematics(chain, q, &jacobian));
  double damping = config.damping;
  for (int iteration = 0; iteration < config.max_iterations && !Converged(error, config); ++iteration) {
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> solver(jacobian * jacobian.transpose() +
                                                          damping * damping * Eigen::Matrix<double, 6, 6>::Identity());
    Eigen::VectorXd step = jacobian.transpose() * solver.solve(error);
    if (damping <= config.damping && error.norm() > kPullBelowError) {
      // In proportion to the error, so that a solve from a nearby seed (along a path) stays near it.
      const double gain = kPullGain * std::min(1.0, error.norm());
      const Eigen::VectorXd pull = gain * bounds.pull_weight.cwiseProduct(bounds.middle - q);
      step += pull - jacobian.transpose() * solver.solve(jacobian * pull);
    }
    const double largest = step.cwiseAbs().maxCoeff();
    if (largest > kMaxStep) step *= kMaxStep / largest;
    const Eigen::VectorXd next_q = (q + step).cwiseMax(bounds.lower).cwiseMin(bounds.upper);
    const Vector6d next_error = PoseError(T_goal, Kinematics(chain, next_q, &next_jacobian));
    if (next_error.norm() < error.norm()) {
      q = next_q;
      error = next_error;
      jacobian.swap(next_jacobian);
      damping = std::max(kMinDampingFactor * config.damping, 0.1 * damping);
    } else if ((damping = std::max(10 * damping, 1e-6)) > kMaxDamping) {
      break;
    }
  }
  return {q, Converged(error, config)};
}

bool AtInnerBound(const Eigen::VectorXd& q, const Bounds& inner, const Bounds& limits) {
  for (int i = 0; i < q.size(); ++i) {
    if ((q[i] <= inner.lower[i] && inner.lower[i] > limits.lower[i]) ||
        (q[i] >= inner.upper[i] && inner.upper[i] < limits.upper[i])) {
      return true;
    }
  }
  return false;
}

}  // namespace

void IkConfig::Validate() const {
  KS_THROW_UNLESS(max_iterations >= 0 && restarts >= 0, max_iterations, restarts);
  KS_THROW_UNLESS(tolerance_m > 0 && tolerance_rad > 0, tolerance_m, tolerance_rad);
  KS_THROW_UNLESS(damping >= 0 && limit_margin >= 0, damping, limit_margin);
}

std::optional<Eigen::VectorXd> InverseKinematics(const KinematicChain& chain, const Eigen::Isometry3d& T_base_tip_goal,
                                                 const Eigen::VectorXd& q_seed, const IkConfig& config) {
  config.Validate();
  KS_THROW_UNLESS(q_seed.size() == chain.dof() && q_seed.allFinite(), q_seed.size(), chain.dof());
  const Bounds inner = ChainBounds(chain, config.limit_margin), limits = ChainBounds(chain, 0);
  // Seeds after the given one: the middle of the limits, then uniform within them (a fixed sequence per call).
  std::mt19937 rng(20240607u);
  Eigen::VectorXd seed = q_seed;
  for (int attempt = 0; attempt <= config.restarts; ++attempt) {
    if (attempt == 1) seed = inner.middle;
    for (int i = 0; attempt > 1 && i < chain.dof(); ++i) {
      const bool bounded = inner.pull_weight[i] > 0;
      seed[i] = std::uniform_real_distribution<double>(bounded ? inner.lower[i] : -std::numbers::pi,
                                                       bounded ? inner.upper[i] : std::numbers::pi)(rng);
    }
    seed = seed.cwiseMax(inner.lower).cwiseMin(inner.upper);
    Descent descent = Descend(chain, T_base_tip_goal, seed, inner, config);
    // A goal that needs a joint within the margin of its limit: finish against the limits themselves.
    if (!descent.converged && AtInnerBound(descent.q, inner, limits)) {
      descent = Descend(chain, T_base_tip_goal, descent.q, limits, config);
    }
    if (descent.converged && chain.FirstOutOfLimits(descent.q) < 0) return descent.q;
  }
  return std::nullopt;
}

}  // namespace keyshape
