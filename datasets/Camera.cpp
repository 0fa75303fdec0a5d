#include "datasets/Camera.hpp"

#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/Error.hpp"

namespace keyshape {

void CameraIntrinsics::Validate() const {
  KS_THROW_UNLESS(width > 0 && height > 0, width, height);
  KS_THROW_UNLESS(std::isfinite(fx_px) && fx_px > 0 && std::isfinite(fy_px) && fy_px > 0, fx_px, fy_px);
  KS_THROW_UNLESS(std::isfinite(cx_px) && std::isfinite(cy_px), cx_px, cy_px);
  for (double d : distortion) KS_THROW_UNLESS(std::isfinite(d), d);
}

bool CameraIntrinsics::HasDistortion() const {
  for (double d : distortion) {
    if (d != 0.0) return true;
  }
  return false;
}

Eigen::Matrix3d CameraIntrinsics::K() const {
  Eigen::Matrix3d k;
  k << fx_px, 0, cx_px, 0, fy_px, cy_px, 0, 0, 1;
  return k;
}

Eigen::Vector2d CameraIntrinsics::Distort(const Eigen::Vector2d& normalised) const {
  const auto [k1, k2, p1, p2, k3] = distortion;
  const double x = normalised.x(), y = normalised.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
          y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
}

std::optional<Eigen::Vector2d> CameraIntrinsics::Project(const Eigen::Vector3d& point_camera) const {
  if (!(point_camera.z() > 0)) return std::nullopt;
  Eigen::Vector2d normalised = point_camera.head<2>() / point_camera.z();
  if (HasDistortion()) normalised = Distort(normalised);
  return Eigen::Vector2d(fx_px * normalised.x() + cx_px, fy_px * normalised.y() + cy_px);
}

Eigen::Vector2d CameraIntrinsics::UndistortPixel(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d distorted((pixel.x() - cx_px) / fx_px, (pixel.y() - cy_px) / fy_px);
  if (!HasDistortion()) return distorted;
  // Fixed-point iteration x <- x - (D(x) - x_d), which converges for the moderate distortion of RGBD sensors.
  Eigen::Vector2d x = distorted;
  for (int iteration = 0; iteration < 50; ++iteration) {
    const Eigen::Vector2d residual = Distort(x) - distorted;
    x -= residual;
    if (residual.squaredNorm() < 1e-24) break;
  }
  return x;
}

Eigen::Vector3d CameraIntrinsics::Unproject(const Eigen::Vector2d& pixel, double depth_m) const {
  const Eigen::Vector2d normalised = UndistortPixel(pixel);
  return {normalised.x() * depth_m, normalised.y() * depth_m, depth_m};
}

CameraIntrinsics CameraIntrinsics::Undistorted() const {
  CameraIntrinsics pinhole = *this;
  pinhole.distortion = {0, 0, 0, 0, 0};
  return pinhole;
}

cv::Mat UndistortImage(const CameraIntrinsics& camera, const cv::Mat& image) {
  KS_THROW_UNLESS(image.cols == camera.width && image.rows == camera.height, image.cols, image.rows,
                  camera.width, camera.height);
  if (!camera.HasDistortion()) return image.clone();
  cv::Mat k;
  cv::eigen2cv(camera.K(), k);
  const cv::Mat coefficients(1, 5, CV_64F, const_cast<double*>(camera.distortion.data()));
  cv::Mat map_x, map_y;
  cv::initUndistortRectifyMap(k, coefficients, cv::Mat(), k, image.size(), CV_32FC1, map_x, map_y);
  const int interpolation = image.depth() == CV_32F ? cv::INTER_NEAREST : cv::INTER_LINEAR;
  cv::Mat undistorted;
  cv::remap(image, undistorted, map_x, map_y, interpolation, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  return undistorted;
}

}  // namespace keyshape
