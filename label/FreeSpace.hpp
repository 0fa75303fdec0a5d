#pragma once
/// The space the cameras saw through: a ray passed a point when the frame's readings all around the point's pixel
/// lie beyond it. Closing may put surface only where no ray passed (Curless & Levoy's rule for hole filling: a fill
/// lies between the unseen and the seen-empty space, never inside the seen-empty).

#include <optional>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "datasets/Camera.hpp"

namespace keyshape::label {

struct FreeSpaceConfig {
  /// A reading this much beyond a point (m, along the camera's z) passed it: above the depth noise of the readings
  /// that pass near a surface.
  double tolerance_m = 0.005;
  /// ... and so do the readings this many pixels away on every side: a ray that only grazes the object's edge (the
  /// silhouette, a pose a pixel off) saw the background past it, not through the object.
  int margin_px = 3;
};

class SeenFreeSpace {
 public:
  /// `depth`: one CV_32F metres image per pose (0: no reading), all of `camera`'s size; kept as 16-bit quarter
  /// millimetres (0.6 MB a frame at 640x480).
  SeenFreeSpace(const CameraIntrinsics& camera, std::vector<Eigen::Isometry3d> T_world_camera,
                std::vector<cv::Mat> depth, const FreeSpaceConfig& config = {});

  /// The first frame whose rays passed `p_world`; nullopt when none did.
  std::optional<int> PassingFrame(const Eigen::Vector3d& p_world) const {
    return PassingFrame(p_world, config_.tolerance_m);
  }
  bool Contains(const Eigen::Vector3d& p_world) const { return PassingFrame(p_world).has_value(); }
  /// With another tolerance: 0 finds whether any reading lay beyond the point at all (where the surface seen is).
  std::optional<int> PassingFrame(const Eigen::Vector3d& p_world, double tolerance_m) const;
  double tolerance_m() const { return config_.tolerance_m; }

  Eigen::Vector3d CameraCentre(int frame) const { return T_world_camera_[frame].translation(); }

 private:
  static constexpr double kDepthUnitM = 0.00025;

  CameraIntrinsics camera_;
  std::vector<Eigen::Isometry3d> T_world_camera_, T_camera_world_;
  std::vector<cv::Mat> depth_;
  FreeSpaceConfig config_;
};

}  // namespace keyshape::label
