#pragma once
/// `keyshape calibrate`: the camera's mount on the flange (T_flange_camera, optionally with a constant offset per
/// joint) estimated from robot scans' own geometry, with no calibration target. Each scan is reconstructed with
/// frame-to-model ICP from its kinematic poses; the ICP poses T_i then fix the mount X through
///   T_i = G_s * T_world_base * FK(q_i + offsets) * X,
/// one unknown rigid motion G_s per scan (for where reconstruction placed its map). Ceres solves for X, the offsets
/// and every G_s over all frames with a robust loss; then the scans are reconstructed again at the new X.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "datasets/Progress.hpp"
#include "datasets/RobotScan.hpp"
#include "reconstruct/Reconstruct.hpp"

namespace keyshape::reconstruct {

struct CalibrateConfig {
  ReconstructConfig reconstruct;  ///< the tracking each scan is reconstructed with (refine icp or full)
  int rounds = 2;                 ///< reconstruct + solve, at most this often (stops when the update is negligible)
  bool joint_offsets = false;     ///< also estimate one constant angle offset per joint
  double joint_offset_prior_deg = 0.5;  ///< standard deviation of the offsets' zero-mean prior
  double frame_sigma_m = 0.002;   ///< scale of one frame's disagreement between ICP and kinematics, for the Huber loss
  double frame_sigma_deg = 0.2;
  int min_frames = 12;            ///< aligned frames needed over all scans

  void Validate() const;
};

/// Disagreement between a scan's ICP poses and its kinematic poses (after its best G_s).
struct ScanFit {
  std::filesystem::path scan;
  int frames = 0;             ///< aligned frames used
  double rms_before_mm = 0, rms_before_deg = 0;  ///< with the initial calibration (first round's ICP poses)
  double rms_after_mm = 0, rms_after_deg = 0;    ///< with the estimate (last round's ICP poses)
};

struct CalibrationResult {
  HandEye initial;
  HandEye estimate;
  /// Covariance of the estimate's correction (rotation vector rad, translation m; in the flange frame), scaled by the
  /// residuals' variance.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Vector3d sigma_rotation_deg = Eigen::Vector3d::Zero();
  Eigen::Vector3d sigma_translation_mm = Eigen::Vector3d::Zero();
  Eigen::VectorXd sigma_joint_offsets_deg;  ///< empty unless joint_offsets
  std::vector<ScanFit> scans;
  int rounds = 0;
  double change_mm = 0, change_deg = 0;  ///< from the initial calibration to the estimate
  double seconds = 0;

  /// The figures hand_eye.json records under "calibration".
  std::map<std::string, double> Stats() const;
};

/// Calibrates from `scans` (robot scans of one rig: the same robot and flange link). Starts from the first scan's
/// hand_eye.json. Throws InputError naming a scan that is not a robot scan or is of another robot, or when too few
/// frames align.
CalibrationResult Calibrate(const std::vector<std::filesystem::path>& scans, const CalibrateConfig& config,
                            const ProgressCallback& progress = {});

}  // namespace keyshape::reconstruct
