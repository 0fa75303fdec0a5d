#include <gtest/gtest.h>

#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "datasets/Camera.hpp"

namespace keyshape {
namespace {

CameraIntrinsics KinectLike() {
  CameraIntrinsics camera;
  camera.fx_px = 517.3, camera.fy_px = 516.5, camera.cx_px = 318.6, camera.cy_px = 255.3;
  camera.distortion = {0.2624, -0.9531, -0.0054, 0.0026, 1.1633};  // TUM freiburg1
  return camera;
}

TEST(Camera, ProjectUnprojectRoundTripWithoutDistortion) {
  const CameraIntrinsics camera;
  const Eigen::Vector3d point(0.1, -0.2, 1.5);
  const auto pixel = camera.Project(point);
  ASSERT_TRUE(pixel);
  EXPECT_NEAR(pixel->x(), 525.0 * 0.1 / 1.5 + 319.5, 1e-12);
  EXPECT_NEAR(pixel->y(), 525.0 * -0.2 / 1.5 + 239.5, 1e-12);
  EXPECT_LT((camera.Unproject(*pixel, 1.5) - point).norm(), 1e-12);
  EXPECT_FALSE(camera.Project({0, 0, 0}));
  EXPECT_FALSE(camera.Project({0, 0, -1}));
}

TEST(Camera, DistortedProjectionMatchesOpenCv) {
  const CameraIntrinsics camera = KinectLike();
  cv::Mat k;
  cv::eigen2cv(camera.K(), k);
  const cv::Mat coefficients(1, 5, CV_64F, const_cast<double*>(camera.distortion.data()));
  for (const Eigen::Vector3d& point : {Eigen::Vector3d(0.3, 0.2, 1.0), Eigen::Vector3d(-0.4, 0.25, 1.2),
                                      Eigen::Vector3d(0.0, -0.3, 0.8)}) {
    std::vector<cv::Point3d> object{{point.x(), point.y(), point.z()}};
    std::vector<cv::Point2d> reference;
    cv::projectPoints(object, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, coefficients, reference);
    const auto pixel = camera.Project(point);
    ASSERT_TRUE(pixel);
    EXPECT_NEAR(pixel->x(), reference[0].x, 1e-9);
    EXPECT_NEAR(pixel->y(), reference[0].y, 1e-9);
    // Unprojection inverts the distortion model over the whole image.
    EXPECT_LT((camera.Unproject(*pixel, point.z()) - point).norm(), 1e-9);
  }
}

TEST(Camera, UndistortPixelMatchesOpenCv) {
  const CameraIntrinsics camera = KinectLike();
  cv::Mat k;
  cv::eigen2cv(camera.K(), k);
  const cv::Mat coefficients(1, 5, CV_64F, const_cast<double*>(camera.distortion.data()));
  std::vector<cv::Point2d> pixels{{10, 10}, {630, 470}, {320, 240}, {100, 400}}, reference;
  cv::undistortPoints(pixels, reference, k, coefficients, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-14));
  for (size_t i = 0; i < pixels.size(); ++i) {
    const Eigen::Vector2d normalised = camera.UndistortPixel({pixels[i].x, pixels[i].y});
    EXPECT_NEAR(normalised.x(), reference[i].x, 1e-6) << i;
    EXPECT_NEAR(normalised.y(), reference[i].y, 1e-6) << i;
  }
}

TEST(Camera, UndistortImageKeepsDepthValuesAndMovesPixels) {
  CameraIntrinsics camera = KinectLike();
  cv::Mat depth(camera.height, camera.width, CV_32F, cv::Scalar(0));
  depth(cv::Rect(100, 100, 60, 60)).setTo(1.25f);
  depth(cv::Rect(400, 300, 60, 60)).setTo(2.5f);
  const cv::Mat undistorted = UndistortImage(camera, depth);
  // Nearest-neighbour resampling invents no depth between the two patches.
  for (int v = 0; v < undistorted.rows; ++v) {
    for (int u = 0; u < undistorted.cols; ++u) {
      const float d = undistorted.at<float>(v, u);
      ASSERT_TRUE(d == 0.f || d == 1.25f || d == 2.5f) << d;
    }
  }
  // A point seen at pixel p in the distorted image lands at the pinhole projection of its ray.
  const Eigen::Vector3d ray = camera.Unproject({130, 130}, 1.0);
  const Eigen::Vector2d pinhole = *camera.Undistorted().Project(ray);
  EXPECT_EQ(undistorted.at<float>(static_cast<int>(std::lround(pinhole.y())), static_cast<int>(std::lround(pinhole.x()))),
            1.25f);
  camera.distortion = {0, 0, 0, 0, 0};
  EXPECT_EQ(cv::norm(UndistortImage(camera, depth), depth, cv::NORM_INF), 0.0);
}

TEST(Camera, ValidateRejectsEachBadField) {
  EXPECT_NO_THROW(CameraIntrinsics().Validate());
  auto with = [](auto change) {
    CameraIntrinsics camera;
    change(camera);
    return camera;
  };
  EXPECT_THROW(with([](auto& c) { c.width = 0; }).Validate(), std::invalid_argument);
  EXPECT_THROW(with([](auto& c) { c.height = -1; }).Validate(), std::invalid_argument);
  EXPECT_THROW(with([](auto& c) { c.fx_px = 0; }).Validate(), std::invalid_argument);
  EXPECT_THROW(with([](auto& c) { c.fy_px = -525; }).Validate(), std::invalid_argument);
  EXPECT_THROW(with([](auto& c) { c.cx_px = NAN; }).Validate(), std::invalid_argument);
  EXPECT_THROW(with([](auto& c) { c.distortion[0] = INFINITY; }).Validate(), std::invalid_argument);
}

TEST(Camera, PreconditionMessageNamesTheValue) {
  CameraIntrinsics camera;
  camera.fx_px = -3;
  try {
    camera.Validate();
    FAIL();
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("-3"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace keyshape
