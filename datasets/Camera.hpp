#pragma once
/// Pinhole camera with Brown–Conrady distortion (OpenCV's 5-parameter model), OpenCV axes
/// (x right, y down, z forward), pixel centres at integer coordinates.

#include <array>
#include <optional>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

namespace keyshape {

/// Intrinsics of one camera. Distortion is [k1, k2, p1, p2, k3] as in OpenCV.
struct CameraIntrinsics {
  int width = 640;
  int height = 480;
  double fx_px = 525.0;
  double fy_px = 525.0;
  double cx_px = 319.5;
  double cy_px = 239.5;
  std::array<double, 5> distortion{0, 0, 0, 0, 0};

  /// Throws std::invalid_argument unless sizes and focal lengths are positive and everything is finite.
  void Validate() const;
  bool HasDistortion() const;
  /// 3x3 camera matrix K.
  Eigen::Matrix3d K() const;
  /// Pixel (u, v) of a camera-frame point, distortion applied; nullopt when z <= 0.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& point_camera) const;
  /// Camera-frame point at depth `depth_m` (along z) seen at pixel (u, v); distortion removed.
  Eigen::Vector3d Unproject(const Eigen::Vector2d& pixel, double depth_m) const;
  /// Normalised undistorted image coordinates (x/z, y/z) of pixel (u, v), by fixed-point iteration.
  Eigen::Vector2d UndistortPixel(const Eigen::Vector2d& pixel) const;
  /// Normalised distorted coordinates of normalised undistorted ones (the forward distortion model).
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalised) const;
  /// The same camera without distortion, for images passed through UndistortImage.
  CameraIntrinsics Undistorted() const;

  bool operator==(const CameraIntrinsics&) const = default;
};

/// Resamples an image of this camera to the undistorted pinhole camera `camera.Undistorted()`.
/// Depth (CV_32F) is resampled by nearest neighbour, so no depth is invented across edges; colour bilinearly.
cv::Mat UndistortImage(const CameraIntrinsics& camera, const cv::Mat& image);

}  // namespace keyshape
