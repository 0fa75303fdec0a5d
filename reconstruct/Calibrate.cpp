#include "reconstruct/Calibrate.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "datasets/Error.hpp"

namespace keyshape::reconstruct {
namespace fs = std::filesystem;
namespace {

constexpr double kDeg = std::numbers::pi / 180;

template <typename T>
using Matrix3 = Eigen::Matrix<T, 3, 3>;
template <typename T>
using Vector3 = Eigen::Matrix<T, 3, 1>;

/// A rigid motion as rotation and translation, templated for Ceres' automatic differentiation.
template <typename T>
struct Rigid {
  Matrix3<T> R = Matrix3<T>::Identity();
  Vector3<T> t = Vector3<T>::Zero();

  static Rigid From(const Eigen::Isometry3d& pose) {
    return {pose.linear().template cast<T>(), pose.translation().template cast<T>()};
  }
  /// exp of a correction: rotation vector delta[0..2], translation delta[3..5].
  static Rigid FromDelta(const T* delta) {
    Rigid motion;
    ceres::AngleAxisToRotationMatrix(delta, ceres::ColumnMajorAdapter3x3(motion.R.data()));
    motion.t = Vector3<T>(delta[3], delta[4], delta[5]);
    return motion;
  }
  Rigid operator*(const Rigid& other) const { return {R * other.R, R * other.t + t}; }
  Rigid Inverse() const { return {R.transpose(), -(R.transpose() * t)}; }
};

/// T_base_flange of `chain` at q + offsets, templated in the offsets.
template <typename T>
Rigid<T> Forward(const KinematicChain& chain, const Eigen::VectorXd& q, const T* offsets) {
  Rigid<T> pose;
  for (int j = 0; j < chain.dof(); ++j) {
    const ChainJoint& joint = chain.joints()[j];
    Rigid<T> motion;
    const T position = T(q[j]) + (offsets ? offsets[j] : T(0));
    if (joint.prismatic) {
      motion.t = joint.axis.cast<T>() * position;
    } else {
      const Vector3<T> rotation = joint.axis.cast<T>() * position;
      ceres::AngleAxisToRotationMatrix(rotation.data(), ceres::ColumnMajorAdapter3x3(motion.R.data()));
    }
    pose = pose * Rigid<T>::From(joint.T_previous_joint) * motion;
  }
  return pose * Rigid<T>::From(chain.T_last_tip());
}

/// One frame: the disagreement E = T_icp^-1 * G_s * T_world_base * FK(q + offsets) * X, as (rotation vector,
/// translation) over their scales.
struct FrameCost {
  const KinematicChain* chain;
  Eigen::VectorXd q;
  Eigen::Isometry3d T_world_base, T_icp, X0, G0;
  double sigma_m, sigma_rad;

  template <typename T>
  bool operator()(const T* x_delta, const T* g_delta, const T* offsets, T* residual) const {
    const Rigid<T> X = Rigid<T>::From(X0) * Rigid<T>::FromDelta(x_delta);
    const Rigid<T> G = Rigid<T>::From(G0) * Rigid<T>::FromDelta(g_delta);
    const Rigid<T> E = Rigid<T>::From(T_icp).Inverse() * G * Rigid<T>::From(T_world_base) *
                       Forward(*chain, q, offsets) * X;
    T rotation[3];
    ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(E.R.data()), rotation);
    for (int k = 0; k < 3; ++k) {
      residual[k] = rotation[k] / T(sigma_rad);
      residual[3 + k] = E.t[k] / T(sigma_m);
    }
    return true;
  }
};

/// With joint offsets, whose count is the robot's (Ceres' dynamic form).
struct FrameCostWithOffsets {
  FrameCost cost;
  template <typename T>
  bool operator()(T const* const* parameters, T* residual) const {
    return cost(parameters[0], parameters[1], parameters[2], residual);
  }
};

/// Without joint offsets.
struct FrameCostNoOffsets {
  FrameCost cost;
  template <typename T>
  bool operator()(const T* x_delta, const T* g_delta, T* residual) const {
    return cost(x_delta, g_delta, static_cast<const T*>(nullptr), residual);
  }
};

struct OffsetPrior {
  int dof;
  double sigma_rad;
  template <typename T>
  bool operator()(T const* const* parameters, T* residual) const {
    for (int j = 0; j < dof; ++j) residual[j] = parameters[0][j] / T(sigma_rad);
    return true;
  }
};

/// A scan ready for calibration.
struct ScanData {
  fs::path path;
  std::unique_ptr<ScanReader> reader;
  RobotScan robot;
  std::vector<Eigen::Isometry3d> icp;  ///< this round's ICP poses
  std::vector<bool> aligned;
  Eigen::Isometry3d G = Eigen::Isometry3d::Identity();
};

/// The poses the scan's geometry gives at calibration `current`: reconstruct's frame-to-model tracking from the
/// kinematic poses (which reconstruct anchors to the kinematic poses as a whole). Returns the count of frames aligned.
int MeasurePoses(ScanData& scan, const HandEye& current, const CalibrateConfig& config) {
  const Reconstruction reconstruction = Reconstruct(scan.reader->WithPoses(scan.robot.CameraPoses(current)), config.reconstruct);
  scan.icp = reconstruction.poses;
  scan.aligned.clear();
  for (const FrameReport& frame : reconstruction.frames) scan.aligned.push_back(frame.aligned);
  scan.G = Eigen::Isometry3d::Identity();
  return static_cast<int>(std::count(scan.aligned.begin(), scan.aligned.end(), true));
}

Eigen::Isometry3d Exp(const Eigen::Matrix<double, 6, 1>& delta) {
  Eigen::Matrix3d R;  // contiguous, as Ceres writes it (T.linear() of an Isometry3d is a strided block)
  ceres::AngleAxisToRotationMatrix(delta.data(), ceres::ColumnMajorAdapter3x3(R.data()));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = delta.tail<3>();
  return T;
}

/// RMS translation (mm) and rotation (deg) of the frames' disagreements at X, offsets and G.
std::pair<double, double> Disagreement(const ScanData& scan, const HandEye& calibration) {
  const auto poses = scan.robot.CameraPoses(calibration);
  double t = 0, r = 0;
  int n = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    if (!scan.aligned[i]) continue;
    const Eigen::Isometry3d E = scan.icp[i].inverse() * scan.G * poses[i];
    t += E.translation().squaredNorm();
    const double angle = Eigen::AngleAxisd(E.linear()).angle();
    r += angle * angle;
    ++n;
  }
  if (n == 0) return {0, 0};
  return {1e3 * std::sqrt(t / n), std::sqrt(r / n) / kDeg};
}

struct Solution {
  HandEye calibration;
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::VectorXd offset_variance;
};

/// One solve of X (and offsets) and every scan's G from this round's ICP poses.
Solution Solve(std::vector<ScanData>& scans, const HandEye& start, const CalibrateConfig& config) {
  const KinematicChain& chain = scans.front().robot.chain;
  const int dof = chain.dof();
  Eigen::Matrix<double, 6, 1> x_delta = Eigen::Matrix<double, 6, 1>::Zero();
  std::vector<Eigen::Matrix<double, 6, 1>> g_delta(scans.size(), Eigen::Matrix<double, 6, 1>::Zero());
  Eigen::VectorXd offsets = start.joint_offsets_rad.size() ? start.joint_offsets_rad : Eigen::VectorXd::Zero(dof);
  ceres::Problem problem;
  int frames = 0;
  for (size_t s = 0; s < scans.size(); ++s) {
    const ScanData& scan = scans[s];
    for (size_t i = 0; i < scan.icp.size(); ++i) {
      if (!scan.aligned[i]) continue;
      const FrameCost cost{&chain, scan.robot.joints[i].q, scan.robot.T_world_base, scan.icp[i],
                           start.T_flange_camera, scan.G, config.frame_sigma_m, config.frame_sigma_deg * kDeg};
      auto* loss = new ceres::HuberLoss(1.0);
      if (config.joint_offsets) {
        auto* function = new ceres::DynamicAutoDiffCostFunction<FrameCostWithOffsets>(new FrameCostWithOffsets{cost});
        function->AddParameterBlock(6);
        function->AddParameterBlock(6);
        function->AddParameterBlock(dof);
        function->SetNumResiduals(6);
        problem.AddResidualBlock(function, loss, {x_delta.data(), g_delta[s].data(), offsets.data()});
      } else {
        problem.AddResidualBlock(
            new ceres::AutoDiffCostFunction<FrameCostNoOffsets, 6, 6, 6>(new FrameCostNoOffsets{cost}), loss,
            x_delta.data(), g_delta[s].data());
      }
      ++frames;
    }
  }
  if (config.joint_offsets) {
    auto* prior = new ceres::DynamicAutoDiffCostFunction<OffsetPrior>(
        new OffsetPrior{dof, config.joint_offset_prior_deg * kDeg});
    prior->AddParameterBlock(dof);
    prior->SetNumResiduals(dof);
    problem.AddResidualBlock(prior, nullptr, offsets.data());
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 100;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);

  Solution solution;
  solution.calibration = start;
  solution.calibration.T_flange_camera = start.T_flange_camera * Exp(x_delta);
  if (config.joint_offsets) solution.calibration.joint_offsets_rad = offsets;
  for (size_t s = 0; s < scans.size(); ++s) scans[s].G = scans[s].G * Exp(g_delta[s]);

  // Covariance of the correction, scaled by the residuals' variance per degree of freedom.
  ceres::Covariance::Options covariance_options;
  covariance_options.algorithm_type = ceres::DENSE_SVD;
  covariance_options.null_space_rank = -1;
  ceres::Covariance covariance(covariance_options);
  std::vector<std::pair<const double*, const double*>> blocks = {{x_delta.data(), x_delta.data()}};
  if (config.joint_offsets) blocks.emplace_back(offsets.data(), offsets.data());
  if (covariance.Compute(blocks, &problem)) {
    const int parameters = 6 * static_cast<int>(1 + scans.size()) + (config.joint_offsets ? dof : 0);
    const double dof_left = std::max(1, 6 * frames - parameters);
    const double scale = 2 * summary.final_cost / dof_left;
    Eigen::Matrix<double, 6, 6, Eigen::RowMajor> block;
    covariance.GetCovarianceBlock(x_delta.data(), x_delta.data(), block.data());
    solution.covariance = scale * block;
    if (config.joint_offsets) {
      Eigen::MatrixXd offsets_block(dof, dof);
      covariance.GetCovarianceBlock(offsets.data(), offsets.data(), offsets_block.data());
      solution.offset_variance = scale * offsets_block.diagonal();
    }
  }
  return solution;
}

}  // namespace

void CalibrateConfig::Validate() const {
  reconstruct.Validate();
  KS_THROW_UNLESS(reconstruct.refine != "none", "calibration needs ICP poses", reconstruct.refine);
  KS_THROW_UNLESS(rounds >= 1 && rounds <= 10, rounds);
  KS_THROW_UNLESS(joint_offset_prior_deg > 0 && std::isfinite(joint_offset_prior_deg), joint_offset_prior_deg);
  KS_THROW_UNLESS(frame_sigma_m > 0 && frame_sigma_deg > 0, frame_sigma_m, frame_sigma_deg);
  KS_THROW_UNLESS(min_frames >= 3, min_frames);
}

std::map<std::string, double> CalibrationResult::Stats() const {
  std::map<std::string, double> stats = {{"scans", static_cast<double>(scans.size())},
                                         {"rounds", static_cast<double>(rounds)},
                                         {"sigma_translation_mm", sigma_translation_mm.norm()},
                                         {"sigma_rotation_deg", sigma_rotation_deg.norm()},
                                         {"change_mm", change_mm},
                                         {"change_deg", change_deg}};
  double frames = 0, before_mm = 0, after_mm = 0, before_deg = 0, after_deg = 0;
  for (const ScanFit& fit : scans) {
    frames += fit.frames;
    before_mm += fit.frames * fit.rms_before_mm * fit.rms_before_mm;
    after_mm += fit.frames * fit.rms_after_mm * fit.rms_after_mm;
    before_deg += fit.frames * fit.rms_before_deg * fit.rms_before_deg;
    after_deg += fit.frames * fit.rms_after_deg * fit.rms_after_deg;
  }
  stats["frames"] = frames;
  if (frames > 0) {
    stats["rms_before_mm"] = std::sqrt(before_mm / frames);
    stats["rms_after_mm"] = std::sqrt(after_mm / frames);
    stats["rms_before_deg"] = std::sqrt(before_deg / frames);
    stats["rms_after_deg"] = std::sqrt(after_deg / frames);
  }
  return stats;
}

CalibrationResult Calibrate(const std::vector<fs::path>& paths, const CalibrateConfig& config,
                            const ProgressCallback& progress) {
  config.Validate();
  KS_THROW_UNLESS(!paths.empty());
  const auto start = std::chrono::steady_clock::now();
  std::vector<ScanData> scans;
  for (const fs::path& path : paths) {
    ScanData scan;
    scan.path = path;
    scan.reader = std::make_unique<ScanReader>(path);
    const auto& info = scan.reader->info();
    if (!info.robot) throw InputError(path / "scan.json", "not a robot scan (no \"robot\": joints.txt + hand_eye.json)");
    if (!scans.empty()) {
      const auto& first = *scans.front().reader->info().robot;
      if (info.robot->model != first.model || info.robot->flange_link != first.flange_link) {
        throw InputError(path / "scan.json", "robot " + info.robot->model + " (flange " + info.robot->flange_link +
                                                 ") differs from the first scan's " + first.model + " (flange " +
                                                 first.flange_link + "): calibrate the scans of one rig together");
      }
    }
    scan.robot = ReadRobotScan(path, info);
    scans.push_back(std::move(scan));
  }
  CalibrationResult result;
  result.initial = scans.front().robot.hand_eye;
  HandEye current = result.initial;
  const int total = config.rounds * static_cast<int>(scans.size());
  for (int round = 0; round < config.rounds; ++round) {
    int aligned = 0;
    for (size_t s = 0; s < scans.size(); ++s) {
      aligned += MeasurePoses(scans[s], current, config);
      if (progress) progress(round * static_cast<int>(scans.size()) + static_cast<int>(s) + 1, total);
    }
    if (aligned < config.min_frames) {
      throw InputError(paths.front(), "only " + std::to_string(aligned) + " frames aligned over the scans; calibration needs " +
                                          std::to_string(config.min_frames));
    }
    if (round == 0) {
      for (const ScanData& scan : scans) {
        ScanFit fit;
        fit.scan = scan.path;
        std::tie(fit.rms_before_mm, fit.rms_before_deg) = Disagreement(scan, current);
        result.scans.push_back(fit);
      }
    }
    const Solution solution = Solve(scans, current, config);
    const Eigen::Isometry3d step = current.T_flange_camera.inverse() * solution.calibration.T_flange_camera;
    current = solution.calibration;
    result.covariance = solution.covariance;
    if (solution.offset_variance.size()) result.sigma_joint_offsets_deg = solution.offset_variance.cwiseSqrt() / kDeg;
    result.rounds = round + 1;
    for (size_t s = 0; s < scans.size(); ++s) {
      result.scans[s].frames = static_cast<int>(std::count(scans[s].aligned.begin(), scans[s].aligned.end(), true));
      std::tie(result.scans[s].rms_after_mm, result.scans[s].rms_after_deg) = Disagreement(scans[s], current);
    }
    if (step.translation().norm() < 2e-5 && Eigen::AngleAxisd(step.linear()).angle() < 2e-3 * kDeg) break;
  }
  result.estimate = current;
  result.estimate.source = "keyshape calibrate: " + std::to_string(scans.size()) + " scan" + (scans.size() == 1 ? "" : "s");
  result.sigma_rotation_deg = result.covariance.diagonal().head<3>().cwiseSqrt() / kDeg;
  result.sigma_translation_mm = 1e3 * result.covariance.diagonal().tail<3>().cwiseSqrt();
  const Eigen::Isometry3d change = result.initial.T_flange_camera.inverse() * result.estimate.T_flange_camera;
  result.change_mm = 1e3 * (result.estimate.T_flange_camera.translation() - result.initial.T_flange_camera.translation()).norm();
  result.change_deg = Eigen::AngleAxisd(change.linear()).angle() / kDeg;
  result.estimate.calibration = result.Stats();
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace keyshape::reconstruct
