// The rasterizer against analytic scenes: a tilted plane and a sphere (depth within 1e-4 m), near-plane clipping,
// occlusion and instance ids, texture and normals.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "datasets/Rasterizer.hpp"
#include "tests/common/Fixtures.hpp"

namespace keyshape {
namespace {

CameraIntrinsics Vga() { return CameraIntrinsics{}; }  // 640x480, fx 525

Eigen::Vector3d Ray(const CameraIntrinsics& c, int u, int v) {
  return {(u - c.cx_px) / c.fx_px, (v - c.cy_px) / c.fy_px, 1.0};
}

/// A square of side `size_m` centred at `centre`, spanned by unit vectors a and b.
TriangleMesh Quad(const Eigen::Vector3d& centre, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double size_m) {
  TriangleMesh quad;
  const double h = size_m / 2;
  for (const auto& [s, t] : {std::pair{-h, -h}, {h, -h}, {h, h}, {-h, h}}) {
    quad.vertices.push_back((centre + s * a + t * b).cast<float>());
  }
  quad.triangles = {{0, 1, 2}, {0, 2, 3}};
  return quad;
}

TEST(Rasterizer, TiltedPlaneDepthIsExactAndWithoutCracks) {
  const CameraIntrinsics camera = Vga();
  const Eigen::Vector3d normal = Eigen::Vector3d(0.3, -0.2, -1).normalized(), point(0.05, -0.02, 1.2);
  const Eigen::Vector3d a = normal.cross(Eigen::Vector3d::UnitX()).normalized(), b = normal.cross(a);
  const TriangleMesh plane = Quad(point, a, b, 10.0);
  const RenderedView view = Render({{&plane, 3}}, camera, Eigen::Isometry3d::Identity(), {.color = false});
  double worst = 0;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const double analytic = normal.dot(point) / normal.dot(Ray(camera, u, v));
      ASSERT_GT(view.depth_m.at<float>(v, u), 0) << "hole at " << u << "," << v;  // the diagonal edge leaves no crack
      worst = std::max(worst, std::abs(view.depth_m.at<float>(v, u) - analytic));
      ASSERT_EQ(view.instance.at<uint16_t>(v, u), 3);
    }
  }
  EXPECT_LT(worst, 1e-4);
}

TEST(Rasterizer, SphereDepthMatchesRaySphereIntersection) {
  const CameraIntrinsics camera = Vga();
  const Eigen::Vector3d centre(0.02, 0.01, 1.0);
  const double radius = 0.2;
  const TriangleMesh sphere = test::UvSphere(centre, radius, 512, 256);
  // The nearest surface, and with `farthest` the back, where each ray leaves the sphere.
  for (const bool farthest : {false, true}) {
    SCOPED_TRACE(farthest ? "farthest" : "nearest");
    const RenderedView view =
        Render({{&sphere, 1}}, camera, Eigen::Isometry3d::Identity(), {.color = false, .farthest = farthest});
    double worst = 0;
    int compared = 0;
    for (int v = 0; v < camera.height; ++v) {
      for (int u = 0; u < camera.width; ++u) {
        const Eigen::Vector3d d = Ray(camera, u, v).normalized();
        const double along = d.dot(centre), discriminant = along * along - (centre.squaredNorm() - radius * radius);
        const float rendered = view.depth_m.at<float>(v, u);
        if (discriminant < 0.05 * radius * radius) continue;  // grazing rays magnify the tessellation error
        ASSERT_GT(rendered, 0) << u << "," << v;
        const double analytic = (along + (farthest ? 1 : -1) * std::sqrt(discriminant)) * d.z();
        worst = std::max(worst, std::abs(rendered - analytic));
        ++compared;
      }
    }
    EXPECT_GT(compared, 20000);
    EXPECT_LT(worst, 1e-4);
  }
}

TEST(Rasterizer, ClipsTrianglesBehindTheCamera) {
  // A floor 0.5 m below a camera looking along it: half of each big triangle lies behind the camera.
  const CameraIntrinsics camera = Vga();
  const TriangleMesh floor = Quad({0, 0.5, 0}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitZ(), 20.0);
  const RenderedView view = Render({{&floor, 1}}, camera, Eigen::Isometry3d::Identity(), {.color = false});
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; u += 7) {
      const Eigen::Vector3d ray = Ray(camera, u, v);
      const float rendered = view.depth_m.at<float>(v, u);
      if (ray.y() <= 0.5 / 9.9) {  // above the horizon, or beyond the floor's far edge
        if (ray.y() <= 0) {
          EXPECT_EQ(rendered, 0) << u << "," << v;
        }
        continue;
      }
      ASSERT_GT(rendered, 0) << u << "," << v;
      EXPECT_NEAR(rendered, 0.5 / ray.y(), 1e-4 * (0.5 / ray.y())) << u << "," << v;
    }
  }
}

TEST(Rasterizer, NearerSurfaceWinsAndIdsFollowIt) {
  const CameraIntrinsics camera = Vga();
  const TriangleMesh far_quad = Quad({0, 0, 2}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 4.0);
  const TriangleMesh near_quad = Quad({0.2, 0, 1}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 0.2);
  for (const bool near_first : {false, true}) {
    std::vector<RenderItem> items{{&far_quad, 7}, {&near_quad, 9}};
    if (near_first) std::swap(items[0], items[1]);
    const RenderedView view = Render(items, camera, Eigen::Isometry3d::Identity(), {.color = false});
    const int u_near = static_cast<int>(std::lround(camera.cx_px + camera.fx_px * 0.2));
    EXPECT_EQ(view.instance.at<uint16_t>(240, u_near), 9);
    EXPECT_NEAR(view.depth_m.at<float>(240, u_near), 1.0, 1e-6);
    EXPECT_EQ(view.instance.at<uint16_t>(240, 100), 7);
    EXPECT_NEAR(view.depth_m.at<float>(240, 100), 2.0, 1e-6);
  }
}

TEST(Rasterizer, TextureNormalsAndBackgroundColour) {
  const CameraIntrinsics camera = Vga();
  // Facing the camera, with a texture of four colours: red, green (top of the image file), blue, white.
  TriangleMesh quad = Quad({0, 0, 1}, Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitY(), 0.4);
  quad.texcoords = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  quad.texture = cv::Mat(4, 4, CV_8UC3);  // 2x2 blocks, so bilinear sampling inside a quarter sees one colour
  quad.texture(cv::Rect(0, 0, 2, 2)).setTo(cv::Scalar(0, 0, 255));
  quad.texture(cv::Rect(2, 0, 2, 2)).setTo(cv::Scalar(0, 255, 0));
  quad.texture(cv::Rect(0, 2, 2, 2)).setTo(cv::Scalar(255, 0, 0));
  quad.texture(cv::Rect(2, 2, 2, 2)).setTo(cv::Scalar(255, 255, 255));
  RenderConfig config;
  config.normals = true;
  config.ambient = 1.0;  // no shading: colours are the texture's
  config.background_rgb = {10, 20, 30};
  const RenderedView view = Render({{&quad, 1}}, camera, Eigen::Isometry3d::Identity(), config);
  const int d = 60;  // pixels from the centre, well inside each quarter (the quad spans +-105 px)
  EXPECT_EQ(view.color_bgr.at<cv::Vec3b>(240 - d, 320 - d), cv::Vec3b(0, 0, 255));    // top left: red
  EXPECT_EQ(view.color_bgr.at<cv::Vec3b>(240 - d, 320 + d), cv::Vec3b(0, 255, 0));    // top right: green
  EXPECT_EQ(view.color_bgr.at<cv::Vec3b>(240 + d, 320 - d), cv::Vec3b(255, 0, 0));    // bottom left: blue
  EXPECT_EQ(view.color_bgr.at<cv::Vec3b>(240 + d, 320 + d), cv::Vec3b(255, 255, 255));
  EXPECT_EQ(view.color_bgr.at<cv::Vec3b>(5, 5), cv::Vec3b(30, 20, 10));
  const cv::Vec3f n = view.normals_camera.at<cv::Vec3f>(240, 320);
  EXPECT_NEAR(n[2], -1.f, 1e-6);  // towards the camera, whichever way the triangles wind
}

TEST(Rasterizer, RejectsBadConfigurations) {
  const TriangleMesh quad = Quad({0, 0, 1}, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 0.4);
  CameraIntrinsics distorted = Vga();
  distorted.distortion[0] = 0.1;
  EXPECT_THROW(Render({{&quad, 1}}, distorted, Eigen::Isometry3d::Identity()), std::invalid_argument);
  EXPECT_THROW(Render({{&quad, 1}}, Vga(), Eigen::Isometry3d::Identity(), {.near_m = 0}), std::invalid_argument);
  EXPECT_THROW(Render({{nullptr, 1}}, Vga(), Eigen::Isometry3d::Identity()), std::invalid_argument);
  Eigen::Isometry3d nan_pose = Eigen::Isometry3d::Identity();
  nan_pose.translation().x() = std::nan("");
  EXPECT_THROW(Render({{&quad, 1}}, Vga(), nan_pose), std::invalid_argument);
}

}  // namespace
}  // namespace keyshape
