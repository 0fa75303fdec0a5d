// Sensor noise models against analytic scenes: fronto-parallel planes (axial sigma and bias against the published
// formulas), out-of-range and grazing planes, a depth step, determinism, and the speckle and colour statistics.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>

#include <opencv2/core.hpp>

#include "tests/common/Fixtures.hpp"
#include "tools/sim/SensorNoise.hpp"

namespace keyshape::sim {
namespace {

/// What a renderer hands the noise models.
struct Scene {
  cv::Mat depth_m;
  cv::Mat normals_camera;
};

/// A fronto-parallel plane: depth `depth_m` everywhere, normals (0, 0, -1).
Scene Plane(const CameraIntrinsics& camera, double depth_m) {
  return {cv::Mat(camera.height, camera.width, CV_32FC1, cv::Scalar(depth_m)),
          cv::Mat(camera.height, camera.width, CV_32FC3, cv::Scalar(0, 0, -1))};
}

/// Left half (u < width / 2) at `left_m`, right half at `right_m`, both facing the camera.
Scene Step(const CameraIntrinsics& camera, double left_m, double right_m) {
  Scene scene = Plane(camera, right_m);
  scene.depth_m.colRange(0, camera.width / 2).setTo(left_m);
  return scene;
}

/// Statistics of (reported - true) over the pixels with a reading, optionally rounded to 1 mm like the PNG.
struct ErrorStats {
  double mean_m = 0;
  double sigma_m = 0;
  double valid_fraction = 0;
};

ErrorStats PlaneErrors(const cv::Mat& reported_m, double true_m, bool round_to_mm) {
  double sum = 0, sum_squares = 0;
  int64_t count = 0;
  for (int v = 0; v < reported_m.rows; ++v) {
    for (int u = 0; u < reported_m.cols; ++u) {
      double z = reported_m.at<float>(v, u);
      if (z <= 0) continue;
      if (round_to_mm) z = std::round(z * 1000) / 1000;
      sum += z - true_m;
      sum_squares += (z - true_m) * (z - true_m);
      ++count;
    }
  }
  ErrorStats stats;
  if (count == 0) return stats;
  stats.mean_m = sum / count;
  stats.sigma_m = std::sqrt(std::max(0.0, sum_squares / count - stats.mean_m * stats.mean_m));
  stats.valid_fraction = static_cast<double>(count) / reported_m.total();
  return stats;
}

/// Fraction of pixels without a reading in columns [first, last] of `reported_m`.
double DropoutFraction(const cv::Mat& reported_m, int first, int last) {
  const cv::Mat columns = reported_m.colRange(first, last + 1);
  return 1.0 - static_cast<double>(cv::countNonZero(columns)) / columns.total();
}

bool Identical(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && a.isContinuous() && b.isContinuous() &&
         std::memcmp(a.data, b.data, a.total() * a.elemSize()) == 0;
}

TEST(SensorNoise, KinectPlaneSigmaMatchesFormula) {
  const CameraIntrinsics camera;
  for (const double depth_m : {1.0, 2.0}) {
    SCOPED_TRACE(depth_m);
    const Scene scene = Plane(camera, depth_m);
    Rng rng(test::TestSeed(7));
    const cv::Mat reported = ApplyDepthNoise(NoiseModel::kKinect, scene.depth_m, scene.normals_camera, camera, rng);
    const ErrorStats stats = PlaneErrors(reported, depth_m, true);
    std::printf("kinect at %.0f m: sigma %.4f of the formula's, mean %.5f m\n", depth_m,
                stats.sigma_m / KinectAxialSigma(depth_m), stats.mean_m);
    // Seeds 1-5 and 7: at most 0.36 % off the formula, means within 0.03 mm (docs/development.md, Test bounds).
    EXPECT_NEAR(stats.sigma_m, KinectAxialSigma(depth_m), 0.0054 * KinectAxialSigma(depth_m));
    EXPECT_LT(std::abs(stats.mean_m), 5e-5);
    EXPECT_GT(stats.valid_fraction, 0.95);
  }
}

TEST(SensorNoise, RealsensePlaneSigmaMatchesFormula) {
  const CameraIntrinsics camera;
  const Scene scene = Plane(camera, 1.0);
  Rng rng(test::TestSeed(8));
  const cv::Mat reported = ApplyDepthNoise(NoiseModel::kRealsense, scene.depth_m, scene.normals_camera, camera, rng);
  const ErrorStats stats = PlaneErrors(reported, 1.0, true);
  const double expected_m = RealsenseAxialSigma(1.0, camera.fx_px);
  std::printf("realsense at 1 m: sigma %.4f of the formula's, mean %.5f m\n", stats.sigma_m / expected_m, stats.mean_m);
  // Seeds 1-5 and 8: at most 0.09 % off the formula, means within 0.01 mm.
  EXPECT_NEAR(stats.sigma_m, expected_m, 0.0014 * expected_m);
  EXPECT_LT(std::abs(stats.mean_m), 5e-5);
  EXPECT_NEAR(RealsenseAxialSigma(2.0, camera.fx_px), 4 * expected_m, 1e-12);  // grows with z^2
}

TEST(SensorNoise, AxialSigmaFormulas) {
  EXPECT_NEAR(KinectAxialSigma(0.4), 0.0012, 1e-12);
  EXPECT_NEAR(KinectAxialSigma(1.0), 0.0012 + 0.0019 * 0.36, 1e-12);
  EXPECT_NEAR(RealsenseAxialSigma(1.0, 500.0), 0.08 / (500.0 * 0.050), 1e-12);
  EXPECT_NEAR(RealsenseAxialSigma(1.0), RealsenseAxialSigma(1.0, CameraIntrinsics{}.fx_px), 1e-15);
}

TEST(SensorNoise, NoneIsAnIdenticalCopy) {
  const CameraIntrinsics camera;
  Scene scene = Step(camera, 0.6, 1.0);
  cv::Mat color(camera.height, camera.width, CV_8UC3);
  cv::randu(scene.depth_m, 0.0, 3.0);
  cv::randu(color, 0, 256);
  Rng rng(1);
  const cv::Mat depth = ApplyDepthNoise(NoiseModel::kNone, scene.depth_m, scene.normals_camera, camera, rng);
  const cv::Mat noisy_color = ApplyColorNoise(NoiseModel::kNone, color, rng);
  EXPECT_TRUE(Identical(depth, scene.depth_m));
  EXPECT_TRUE(Identical(noisy_color, color));
  EXPECT_NE(depth.data, scene.depth_m.data);
  EXPECT_NE(noisy_color.data, color.data);
}

TEST(SensorNoise, OutOfRangeReadsZero) {
  const CameraIntrinsics camera;
  const struct {
    NoiseModel model;
    double depth_m;
  } cases[] = {{NoiseModel::kKinect, 5.0}, {NoiseModel::kKinect, 0.3},
               {NoiseModel::kRealsense, 7.0}, {NoiseModel::kRealsense, 0.15}};
  for (const auto& c : cases) {
    SCOPED_TRACE(NoiseModelName(c.model) + " at " + std::to_string(c.depth_m));
    const Scene scene = Plane(camera, c.depth_m);
    Rng rng(3);
    EXPECT_EQ(cv::countNonZero(ApplyDepthNoise(c.model, scene.depth_m, scene.normals_camera, camera, rng)), 0);
  }
}

TEST(SensorNoise, GrazingPlaneIsMostlyDropped) {
  const CameraIntrinsics camera;
  Scene scene = Plane(camera, 1.0);
  const double angle_rad = 88.0 * std::numbers::pi / 180.0;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const cv::Vec3d ray = cv::normalize(cv::Vec3d((u - camera.cx_px) / camera.fx_px,
                                                    (v - camera.cy_px) / camera.fy_px, 1.0));
      const cv::Vec3d across = cv::normalize(ray.cross(cv::Vec3d(0, 1, 0)));  // perpendicular to the ray
      const cv::Vec3d normal = -std::cos(angle_rad) * ray + std::sin(angle_rad) * across;
      scene.normals_camera.at<cv::Vec3f>(v, u) = cv::Vec3f(normal);
    }
  }
  for (const NoiseModel model : {NoiseModel::kKinect, NoiseModel::kRealsense}) {
    SCOPED_TRACE(NoiseModelName(model));
    Rng rng(4);
    const cv::Mat reported = ApplyDepthNoise(model, scene.depth_m, scene.normals_camera, camera, rng);
    EXPECT_GT(DropoutFraction(reported, 0, camera.width - 1), 0.8);
  }
}

TEST(SensorNoise, KinectDepthStepDropsAlongTheEdgeOnly) {
  const CameraIntrinsics camera;
  const int edge_u = camera.width / 2;
  {  // near half on the left: the correlation window fails within a few pixels of the jump
    const Scene scene = Step(camera, 0.6, 1.0);
    Rng rng(5);
    const cv::Mat reported = ApplyDepthNoise(NoiseModel::kKinect, scene.depth_m, scene.normals_camera, camera, rng);
    EXPECT_GT(DropoutFraction(reported, edge_u - 2, edge_u + 1), 0.3);
    EXPECT_LT(DropoutFraction(reported, 0, edge_u - 40), 0.01);
    EXPECT_LT(DropoutFraction(reported, edge_u + 40, camera.width - 1), 0.01);
  }
  {  // near half on the right: the projector (at +x) also shadows f b (1/0.6 - 1/1.0) = 26 px of the far half
    const Scene scene = Step(camera, 1.0, 0.6);
    Rng rng(6);
    const cv::Mat reported = ApplyDepthNoise(NoiseModel::kKinect, scene.depth_m, scene.normals_camera, camera, rng);
    const int shadow_px = static_cast<int>(camera.fx_px * 0.075 * (1 / 0.6 - 1 / 1.0));
    EXPECT_GT(DropoutFraction(reported, edge_u - shadow_px + 3, edge_u - 1), 0.9);
    EXPECT_LT(DropoutFraction(reported, 0, edge_u - shadow_px - 15), 0.01);
    EXPECT_LT(DropoutFraction(reported, edge_u + 40, camera.width - 1), 0.01);
  }
}

TEST(SensorNoise, SameSeedSameImagesDifferentSeedDifferent) {
  const CameraIntrinsics camera;
  const Scene scene = Step(camera, 0.8, 1.5);
  const cv::Mat color(camera.height, camera.width, CV_8UC3, cv::Scalar(100, 128, 160));
  for (const NoiseModel model : {NoiseModel::kKinect, NoiseModel::kRealsense}) {
    SCOPED_TRACE(NoiseModelName(model));
    const auto render = [&](uint64_t seed) {
      Rng rng(seed);
      const cv::Mat depth = ApplyDepthNoise(model, scene.depth_m, scene.normals_camera, camera, rng);
      return std::make_pair(depth, ApplyColorNoise(model, color, rng));
    };
    const auto first = render(11), again = render(11), other = render(12);
    EXPECT_TRUE(Identical(first.first, again.first));
    EXPECT_TRUE(Identical(first.second, again.second));
    EXPECT_FALSE(Identical(first.first, other.first));
    EXPECT_FALSE(Identical(first.second, other.second));
  }
}

TEST(SensorNoise, ImageViewsReadLikeTheirCopies) {
  const CameraIntrinsics camera;
  const Scene big = Step({.width = camera.width + 20, .height = camera.height + 10}, 0.7, 1.2);
  const cv::Rect view(10, 5, camera.width, camera.height);
  for (const NoiseModel model : {NoiseModel::kKinect, NoiseModel::kRealsense}) {
    SCOPED_TRACE(NoiseModelName(model));
    Rng rng_view(13), rng_copy(13);
    const cv::Mat from_view = ApplyDepthNoise(model, big.depth_m(view), big.normals_camera(view), camera, rng_view);
    const cv::Mat from_copy =
        ApplyDepthNoise(model, big.depth_m(view).clone(), big.normals_camera(view).clone(), camera, rng_copy);
    EXPECT_TRUE(Identical(from_view, from_copy));
  }
}

TEST(SensorNoise, ParseNoiseModel) {
  for (const NoiseModel model : {NoiseModel::kNone, NoiseModel::kKinect, NoiseModel::kRealsense}) {
    EXPECT_EQ(ParseNoiseModel(NoiseModelName(model)), model);
  }
  EXPECT_THROW(ParseNoiseModel("foo"), std::invalid_argument);
  EXPECT_THROW(ParseNoiseModel("Kinect"), std::invalid_argument);
  try {
    ParseNoiseModel("foo");
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("none, kinect, realsense"), std::string::npos) << error.what();
  }
}

TEST(SensorNoise, RealsenseSpeckleFractionInDocumentedRange) {
  const CameraIntrinsics camera;
  const Scene scene = Plane(camera, 1.0);
  Rng rng(9);
  const cv::Mat reported = ApplyDepthNoise(NoiseModel::kRealsense, scene.depth_m, scene.normals_camera, camera, rng);
  const int band_px = static_cast<int>(std::ceil(camera.fx_px * 0.050 / 1.0));  // invalid band on the left
  EXPECT_GT(DropoutFraction(reported, 0, band_px - 2), 0.99);
  const double speckle = DropoutFraction(reported, band_px + 1, camera.width - 1);
  EXPECT_GE(speckle, 0.01);
  EXPECT_LE(speckle, 0.02);
}

TEST(SensorNoise, ColorNoiseKeepsTheMean) {
  const CameraIntrinsics camera;
  const cv::Mat color(camera.height, camera.width, CV_8UC3, cv::Scalar(60, 128, 200));
  const struct {
    NoiseModel model;
    double sigma;
  } cases[] = {{NoiseModel::kKinect, 2.0}, {NoiseModel::kRealsense, 1.5}};
  for (const auto& c : cases) {
    SCOPED_TRACE(NoiseModelName(c.model));
    Rng rng(10);
    const cv::Mat noisy = ApplyColorNoise(c.model, color, rng);
    ASSERT_EQ(noisy.type(), CV_8UC3);
    cv::Scalar mean, sigma;
    cv::meanStdDev(noisy, mean, sigma);
    for (int channel = 0; channel < 3; ++channel) {
      EXPECT_NEAR(mean[channel], color.at<cv::Vec3b>(0, 0)[channel], 1.0);
      // Rounding adds 1/12 level^2 to the Gaussian's variance.
      EXPECT_NEAR(sigma[channel], std::sqrt(c.sigma * c.sigma + 1.0 / 12), 0.1);
    }
  }
}

TEST(SensorNoise, RejectsBadInputs) {
  const CameraIntrinsics camera;
  const Scene scene = Plane(camera, 1.0);
  Rng rng(2);
  const cv::Mat depth_16u(camera.height, camera.width, CV_16UC1, cv::Scalar(1000));
  const cv::Mat normals_1c(camera.height, camera.width, CV_32FC1, cv::Scalar(0));
  const cv::Mat small_normals(10, 10, CV_32FC3, cv::Scalar(0, 0, -1));
  CameraIntrinsics other_size = camera;
  other_size.width = 320;
  for (const NoiseModel model : {NoiseModel::kNone, NoiseModel::kKinect, NoiseModel::kRealsense}) {
    SCOPED_TRACE(NoiseModelName(model));
    EXPECT_THROW(ApplyDepthNoise(model, depth_16u, scene.normals_camera, camera, rng), std::invalid_argument);
    EXPECT_THROW(ApplyDepthNoise(model, scene.depth_m, normals_1c, camera, rng), std::invalid_argument);
    EXPECT_THROW(ApplyDepthNoise(model, scene.depth_m, small_normals, camera, rng), std::invalid_argument);
    EXPECT_THROW(ApplyDepthNoise(model, scene.depth_m, scene.normals_camera, other_size, rng), std::invalid_argument);
    EXPECT_THROW(ApplyColorNoise(model, cv::Mat(4, 4, CV_8UC1), rng), std::invalid_argument);
  }
}

}  // namespace
}  // namespace keyshape::sim
