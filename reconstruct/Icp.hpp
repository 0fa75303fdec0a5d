#pragma once
/// Frame-to-model point-to-plane ICP (KinectFusion's tracking, solved with Ceres): a depth frame aligned to the
/// surface ray cast from the model at a reference pose, coarse to fine, with a robust loss and rejection of far or
/// misaligned correspondences, and the arm's predicted motion as a prior for the directions geometry leaves free.

#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "datasets/Camera.hpp"
#include "datasets/Scan.hpp"
#include "datasets/Settings.hpp"
#include "reconstruct/TsdfVolume.hpp"

namespace keyshape::reconstruct {

struct IcpConfig {
  std::vector<int> strides{8, 4, 2};  ///< pixel strides of the frame's points, coarse to fine
  int iterations_per_level = 4;       ///< re-associations per level
  float max_distance_m = 0.03f;       ///< a correspondence farther apart than this is dropped (at the finest level)
  float max_normal_angle_deg = 35;    ///< ... or whose normals differ by more
  float huber_m = 0.004f;             ///< scale of the Huber loss on point-to-plane distances
  /// Share of the frame's points that land on the model and agree with it; below it the frame failed. Views from
  /// 10-20 degrees above a table agree at 0.2-0.3 with 1-2 mm residuals (docs/stages.md).
  double min_inlier_fraction = 0.15;
  double max_rms_m = 0.006;           ///< RMS point-to-plane residual above which the frame failed to align
  int max_points = 6000;              ///< per level, spread evenly over the frame
  double prior_sigma_m = 0.001;       ///< uncertainty of the initial (predicted) pose per frame; 0: no prior
  double prior_sigma_deg = 0.2;
  double point_sigma_m = 0.0015;      ///< noise of one point-to-plane distance, which weighs the prior against them
  /// Photometric term (when frame and model have colour): the model's textured surface points must see the same
  /// intensity (0..1) in the frame. It holds what geometry leaves free on a table: sliding along the plane and
  /// turning about a round object's axis. This is the noise of one intensity difference; 0: geometry only.
  double photometric_sigma = 0.03;
  int max_photometric_points = 2000;  ///< textured model pixels, spread evenly over the model view
  double min_gradient = 0.02;         ///< intensity change per model pixel below which a pixel carries no texture

  /// Every setting once (datasets/Settings.hpp).
  template <typename Visitor>
  void Visit(Visitor&& v) { VisitFields(*this, v); }
  template <typename Visitor>
  void Visit(Visitor&& v) const { VisitFields(*this, v); }

  void Validate() const;

 private:
  template <typename Self, typename Visitor>
  static void VisitFields(Self& c, Visitor& v) {
    v(Setting{.key = "icp.strides", .added_later = true}, c.strides);
    v(Setting{.key = "icp.iterations_per_level", .added_later = true}, c.iterations_per_level);
    v(Setting{.key = "icp.max_distance_m", .added_later = true}, c.max_distance_m);
    v(Setting{.key = "icp.max_normal_angle_deg", .added_later = true}, c.max_normal_angle_deg);
    v(Setting{.key = "icp.huber_m", .added_later = true}, c.huber_m);
    v(Setting{.key = "icp.min_inlier_fraction", .added_later = true}, c.min_inlier_fraction);
    v(Setting{.key = "icp.max_rms_m", .added_later = true}, c.max_rms_m);
    v(Setting{.key = "icp.max_points", .added_later = true}, c.max_points);
    v(Setting{.key = "icp.prior_sigma_m",
              .flag = "--motion-sigma-mm",
              .help = "How far the scan's poses may be off per frame, mm: the prior ICP keeps where geometry is "
                      "ambiguous (a plane, a body of revolution); 0: no prior",
              .check = SettingCheck::kNonNegative,
              .flag_scale = 1e-3},
      c.prior_sigma_m);
    v(Setting{.key = "icp.prior_sigma_deg",
              .flag = "--motion-sigma-deg",
              .help = "The same for rotation, degrees",
              .check = SettingCheck::kPositive},
      c.prior_sigma_deg);
    v(Setting{.key = "icp.point_sigma_m", .added_later = true}, c.point_sigma_m);
    v(Setting{.key = "icp.photometric_sigma",
              .flag = "--photometric-sigma",
              .help = "Noise of one intensity difference (0..1) in ICP's photometric term, which holds the motions "
                      "geometry leaves free on a textured table; 0: geometry only",
              .check = SettingCheck::kNonNegative},
      c.photometric_sigma);
    v(Setting{.key = "icp.max_photometric_points", .added_later = true}, c.max_photometric_points);
    v(Setting{.key = "icp.min_gradient", .added_later = true}, c.min_gradient);
  }
};

/// Outcome of one alignment.
struct Alignment {
  bool ok = false;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
  double rms_m = 0;               ///< RMS point-to-plane distance of the inliers at the finest level
  double inlier_fraction = 0;     ///< inliers / frame points landing on the model, at the finest level
  int correspondences = 0;
  int photometric_points = 0;     ///< textured model points compared with the frame at the finest level
};

/// Aligns `frame` (depth CV_32F metres, 0 = none; colour optional; camera `camera`) to `model`, ray cast with `model_camera` from
/// `T_world_model`, starting at `T_world_initial`, which is also a prior on the result (IcpConfig::prior_sigma_*). Fails (ok = false) on too few inliers or a high residual.
Alignment AlignToModel(const RgbdFrame& frame, const CameraIntrinsics& camera, const RaycastView& model,
                       const CameraIntrinsics& model_camera, const Eigen::Isometry3d& T_world_model,
                       const Eigen::Isometry3d& T_world_initial, const IcpConfig& config = {});

}  // namespace keyshape::reconstruct
