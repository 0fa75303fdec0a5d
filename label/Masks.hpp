#pragma once
/// Masks and keypoints of one frame from the object's mesh: rendered with the frame's refined pose (the shared
/// rasterizer), the visible part found by a depth test against the frame's observed depth, as BOP's calc_gt_info
/// (bop19 mode) does, and a reading beyond the object's back saw past it.

#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "datasets/Camera.hpp"
#include "datasets/FrameLabels.hpp"
#include "datasets/Mesh.hpp"
#include "datasets/Settings.hpp"
#include "label/Keypoints.hpp"

namespace keyshape::label {

struct MaskConfig {
  /// A rendered object pixel is visible unless the observed depth is nearer by more than this (BOP's delta), or
  /// lies farther than the object's back (its farthest surface there) by more than this: that reading saw past the
  /// object's edge, the background. Missing depth: visible. A keypoint is visible when nothing is nearer than it by
  /// more than this.
  double visible_tolerance_m = 0.015;

  /// Every setting once (datasets/Settings.hpp).
  template <typename Visitor>
  void Visit(Visitor&& v) { VisitFields(*this, v); }
  template <typename Visitor>
  void Visit(Visitor&& v) const { VisitFields(*this, v); }

  void Validate() const;

 private:
  template <typename Self, typename Visitor>
  static void VisitFields(Self& c, Visitor& v) {
    v(Setting{.key = "masks.visible_tolerance_m",
              .flag = "--visible-tolerance",
              .help = "Observed depth nearer than the object's by more than this (m) hides it; beyond its back, saw past it",
              .check = SettingCheck::kPositive},
      c.visible_tolerance_m);
  }
};

struct FrameMasks {
  cv::Mat full;     ///< CV_8UC1 255/0: the object as if nothing hid it
  cv::Mat visible;  ///< CV_8UC1 255/0: where the object is what the camera saw
  FrameLabel label;
};

/// `observed_depth_m` (CV_32FC1, 0 = no reading) is the frame's depth as the scan stores it; a camera with lens
/// distortion is rendered as its pinhole and mapped into the distorted image.
FrameMasks LabelFrame(int index, const TriangleMesh& object_world, const std::vector<NamedPoint>& keypoints_world,
                      const CameraIntrinsics& camera, const Eigen::Isometry3d& T_world_camera,
                      const cv::Mat& observed_depth_m, const MaskConfig& config = {});

/// Every instance's visible pixels in one image (CV_16UC1: 1 + the mesh's position in `meshes`, 0 = none): the
/// meshes drawn together, so they hide each other, then the same depth test against the observed depth.
cv::Mat InstanceMask(const std::vector<const TriangleMesh*>& meshes_world, const CameraIntrinsics& camera,
                     const Eigen::Isometry3d& T_world_camera, const cv::Mat& observed_depth_m, const MaskConfig& config = {});

/// The object's rendered depth over the whole image (CV_32FC1, 0 where it is not), in the scan's own image: its
/// nearest surface, or with `back` its farthest.
cv::Mat ObjectDepth(const TriangleMesh& object_world, const CameraIntrinsics& camera,
                    const Eigen::Isometry3d& T_world_camera, bool back = false);

/// Intersection over union of two masks (non-zero = inside); 1 when both are empty.
double MaskIou(const cv::Mat& a, const cv::Mat& b);

}  // namespace keyshape::label
