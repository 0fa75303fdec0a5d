#pragma once
/// Pictures for people: meshes with points and keypoints from a chosen eye, a frame with its mask outline and
/// keypoints, training curves, and tiles laid out as a captioned sheet. BGR images (OpenCV), written as PNG.

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "datasets/Camera.hpp"
#include "datasets/Mesh.hpp"
#include "train/Train.hpp"

namespace keyshape::report {

/// `image_bgr` as a PNG at `path`, written atomically.
void WritePng(const std::filesystem::path& path, const cv::Mat& image_bgr);

/// What a 3D view shows, all in one (world) frame.
struct Scene3d {
  std::vector<std::pair<const TriangleMesh*, cv::Scalar>> meshes;        ///< shaded, each in one colour (BGR)
  std::vector<std::pair<std::vector<Eigen::Vector3f>, cv::Scalar>> points;  ///< dots, hidden ones behind meshes left out
  std::vector<Eigen::Vector3d> keypoints;                                 ///< sim::KeypointColor(k); rings where hidden
};

/// `scene` seen from the direction of `eye` (towards `centre`, world z up), at the distance that fits a sphere of
/// `radius_m` about `centre` into a `size_px` square with a 40 degree field of view.
cv::Mat RenderScene(const Scene3d& scene, const Eigen::Vector3d& eye, const Eigen::Vector3d& centre, double radius_m,
                    int size_px);

/// The square around `mask`'s pixels (padded by a third) of `color_bgr`, with the mask's outline and the keypoints
/// (camera frame) projected, scaled to `size_px`. The whole image when the mask is empty.
cv::Mat FrameTile(const cv::Mat& color_bgr, const cv::Mat& mask, const CameraIntrinsics& camera,
                  const std::vector<Eigen::Vector3d>& keypoints_camera, int size_px);

/// Depth (metres) as a colour map, 0 (no depth) black, scaled between its 2nd and 98th percentiles.
cv::Mat DepthTile(const cv::Mat& depth_m, int size_px);

/// Training curves of a run's metrics.csv rows: loss (train, val), IoU (val, visible-only) and keypoint error per
/// epoch, side by side.
cv::Mat PlotTrainingCurves(const std::vector<train::EpochMetrics>& epochs, int width_px = 960, int height_px = 300);

/// Rows of equally sized tiles with a title, column captions and a caption per row (left).
struct Sheet {
  std::string title;
  std::vector<std::string> columns;
  std::vector<std::pair<std::string, std::vector<cv::Mat>>> rows;
  std::vector<std::string> legend;  ///< keypoint names, drawn with their colours under the sheet
  cv::Mat Compose() const;
};

}  // namespace keyshape::report
