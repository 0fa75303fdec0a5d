// The TSDF volume against analytic scenes: a sphere seen from all round, fused from exact rendered depth, must give
// a closed mesh within half a voxel of the sphere, ray casts at the true depth, and a file that reads back the same.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/Rasterizer.hpp"
#include "reconstruct/MarchingCubes.hpp"
#include "reconstruct/TsdfVolume.hpp"
#include "reconstruct/internal/Integrate.hpp"
#include "tests/common/Fixtures.hpp"
#include "tools/sim/Camera.hpp"

namespace keyshape::reconstruct {
namespace {

constexpr double kRadius = 0.1;
const Eigen::Vector3d kCentre(0.01, -0.02, 0.03);

Eigen::Isometry3d LookAtCentre(double azimuth, double elevation, double distance) {
  const Eigen::Vector3d eye = kCentre + distance * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                                                   std::cos(elevation) * std::sin(azimuth),
                                                                   std::sin(elevation));
  return sim::LookAt(eye, kCentre);
}

/// The sphere fused from 40 exact views all round it.
const TsdfVolume& SphereVolume() {
  static const TsdfVolume volume = [] {
    TriangleMesh sphere = test::UvSphere(kCentre, kRadius, 256, 128);
    sphere.vertex_colors.assign(sphere.vertices.size(), {200, 100, 50});
    TsdfConfig config;
    config.voxel_size_m = 0.004f;
    config.truncation_m = 0.016f;
    TsdfVolume v(config);
    const CameraIntrinsics camera = test::SmallCamera(160, 120);
    for (int i = 0; i < 40; ++i) {
      const Eigen::Isometry3d pose = LookAtCentre(2 * std::numbers::pi * i / 10, (i / 10 - 1.5) * 0.7, 0.5);
      const RenderedView view = Render({{&sphere, 1}}, camera, pose, {.ambient = 1.0});
      v.Integrate({view.color_bgr, view.depth_m}, camera, pose);
    }
    return v;
  }();
  return volume;
}

TEST(Tsdf, SphereMeshIsClosedAndWithinHalfAVoxel) {
  const TsdfVolume& volume = SphereVolume();
  const TriangleMesh mesh = ExtractMesh(volume);
  ASSERT_GT(mesh.triangles.size(), 1000u);
  const MeshStats stats = ComputeMeshStats(mesh);
  EXPECT_EQ(stats.boundary_edges, 0);
  EXPECT_EQ(stats.non_manifold_edges, 0);
  EXPECT_EQ(stats.misoriented_edges, 0);
  EXPECT_GT(stats.signed_volume_m3, 0);  // triangles face free space
  EXPECT_NEAR(stats.signed_volume_m3, 4.0 / 3 * std::numbers::pi * std::pow(kRadius, 3), 0.03 * std::pow(kRadius, 3) * 4);
  double sum = 0;
  for (const auto& v : mesh.vertices) sum += std::abs((v.cast<double>() - kCentre).norm() - kRadius);
  EXPECT_LT(sum / mesh.vertices.size(), 0.5 * volume.config().voxel_size_m);
  // Coverage: points of the true sphere have a mesh vertex within 2 voxels.
  int covered = 0, total = 0;
  for (int i = 0; i < 400; ++i) {
    const double z = -1 + 2 * (i + 0.5) / 400, a = i * 2.399963;  // Fibonacci sphere
    const Eigen::Vector3f p = (kCentre + kRadius * Eigen::Vector3d(std::sqrt(1 - z * z) * std::cos(a),
                                                                   std::sqrt(1 - z * z) * std::sin(a), z)).cast<float>();
    float best = 1e9f;
    for (const auto& v : mesh.vertices) best = std::min(best, (v - p).norm());
    covered += best <= 2 * volume.config().voxel_size_m;
    ++total;
  }
  EXPECT_GE(covered, total * 95 / 100);
  EXPECT_EQ(mesh.vertex_colors[0], (std::array<uint8_t, 3>{200, 100, 50}));
}

// A view not used for fusion: ray cast depth and normals against the sphere's, away from its outline. Outlines
// of the fused views are integrated (as Open3D does; on real scans that surface helps), so a few pixels where
// grazing readings met may be off by up to a voxel; 95 % must be within half a voxel and 11 degrees.
TEST(Tsdf, RaycastFindsTheSphereAtItsDepth) {
  const TsdfVolume& volume = SphereVolume();
  const CameraIntrinsics camera = test::SmallCamera(80, 60);
  const Eigen::Isometry3d pose = LookAtCentre(0.3, 0.2, 0.45);
  const RaycastView view = volume.Raycast(camera, pose);
  const Eigen::Vector3d centre_camera = pose.inverse() * kCentre;
  const double voxel = volume.config().voxel_size_m;
  int hits = 0, close = 0, aligned = 0;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector3d ray((u - camera.cx_px) / camera.fx_px, (v - camera.cy_px) / camera.fy_px, 1.0);
      const Eigen::Vector3d d = ray.normalized();
      const double along = d.dot(centre_camera), disc = along * along - (centre_camera.squaredNorm() - kRadius * kRadius);
      const float depth = view.depth_m.at<float>(v, u);
      if (disc < 0.1 * kRadius * kRadius) continue;  // near the silhouette
      ASSERT_GT(depth, 0) << u << "," << v;
      const double error = std::abs(depth - (along - std::sqrt(disc)) * d.z());
      EXPECT_LT(error, voxel) << u << "," << v;
      close += error <= 0.5 * voxel;
      const cv::Vec3f n = view.normals_camera.at<cv::Vec3f>(v, u);
      const Eigen::Vector3d expected = (depth / d.z() * d - centre_camera).normalized();
      aligned += Eigen::Vector3d(n[0], n[1], n[2]).dot(expected) > 0.98;
      ++hits;
    }
  }
  EXPECT_GT(hits, 300);
  EXPECT_GE(close, hits * 95 / 100) << hits;
  EXPECT_GE(aligned, hits * 95 / 100) << hits;
}

TEST(Tsdf, SdfChangesSignAtTheSurface) {
  // Projective TSDF: the distance along viewing rays, which exceeds the Euclidean one at oblique views, so only its
  // zero crossing and its sign are exact.
  const TsdfVolume& volume = SphereVolume();
  float previous = -1;
  for (const double offset : {-0.006, -0.002, 0.0, 0.004, 0.008}) {
    const Eigen::Vector3f p = (kCentre + (kRadius + offset) * Eigen::Vector3d(0.6, 0.0, 0.8)).cast<float>();
    const auto sdf = volume.Sdf(p);
    ASSERT_TRUE(sdf.has_value()) << offset;
    if (offset == 0) {
      EXPECT_NEAR(*sdf, 0, 0.001);
    } else {
      EXPECT_EQ(*sdf > 0, offset > 0) << offset;
    }
    EXPECT_GT(*sdf, previous) << offset;
    previous = *sdf;
  }
  EXPECT_FALSE(volume.Sdf(Eigen::Vector3f(5, 5, 5)).has_value());
  // 8 B per voxel, plus the table and the slack of a small volume (32-block slabs rounded up to whole pages); a
  // large one stays near 8.2 (reconstruct's test and README).
  EXPECT_LE(volume.BytesPerVoxel(), 9.5);
}

TEST(Tsdf, FileRoundTripAndBadFiles) {
  const TsdfVolume& volume = SphereVolume();
  const auto dir = test::TempDir();
  volume.Save(dir / "scene.tsdf");
  const TsdfVolume loaded = TsdfVolume::Load(dir / "scene.tsdf");
  ASSERT_EQ(loaded.blocks().size(), volume.blocks().size());
  const TriangleMesh a = ExtractMesh(volume), b = ExtractMesh(loaded);
  EXPECT_EQ(a.vertices.size(), b.vertices.size());
  EXPECT_EQ(a.triangles.size(), b.triangles.size());
  const std::string bytes = ReadFileBytes(dir / "scene.tsdf");
  WriteFileAtomic(dir / "cut.tsdf", bytes.substr(0, bytes.size() / 2));
  EXPECT_THROW(TsdfVolume::Load(dir / "cut.tsdf"), InputError);
  WriteFileAtomic(dir / "other.tsdf", "PLY\n" + bytes.substr(4));
  EXPECT_THROW(TsdfVolume::Load(dir / "other.tsdf"), InputError);
  EXPECT_THROW(TsdfVolume::Load(dir / "missing.tsdf"), InputError);
}

// The AVX2 kernel is the scalar one eight voxels at a time: two coloured views fused into the same blocks by each
// must agree voxel by voxel (up to one step of rounding where a pixel centre or a division lands differently).
TEST(Tsdf, VectorKernelMatchesScalarKernel) {
  if (internal::BestKernel() != internal::Kernel::kAvx2) GTEST_SKIP() << "this CPU has no AVX2: one kernel only";
  TriangleMesh sphere = test::UvSphere(kCentre, kRadius, 128, 64);
  sphere.vertex_colors.resize(sphere.vertices.size());
  for (size_t i = 0; i < sphere.vertices.size(); ++i) {
    sphere.vertex_colors[i] = {static_cast<uint8_t>(i * 7), static_cast<uint8_t>(i * 13), static_cast<uint8_t>(i)};
  }
  for (const bool dropoff : {false, true}) {
    SCOPED_TRACE(dropoff ? "weight drop-off" : "band weighed alike");
    TsdfConfig config;
    config.voxel_size_m = 0.004f;
    config.truncation_m = 0.012f;
    config.weight_dropoff = dropoff;
    // Every block of a box around the sphere, so that voxels before, in and behind the band and outside the image
    // are all met.
    std::vector<Block> scalar, vector;
    for (int z = -5; z <= 5; ++z) {
      for (int y = -5; y <= 5; ++y) {
        for (int x = -5; x <= 5; ++x) scalar.emplace_back().index = BlockIndex(x, y, z);
      }
    }
    vector = scalar;
    std::vector<Block*> a, b;
    for (size_t i = 0; i < scalar.size(); ++i) a.push_back(&scalar[i]), b.push_back(&vector[i]);
    const CameraIntrinsics camera = test::SmallCamera(160, 120);
    for (const double azimuth : {0.3, 1.1}) {
      const Eigen::Isometry3d pose = LookAtCentre(azimuth, 0.4, 0.35);
      const RenderedView view = Render({{&sphere, 1}}, camera, pose, {.ambient = 1.0});
      const internal::PreparedFrame frame =
          internal::PrepareFrame({view.color_bgr, view.depth_m}, camera, pose, config, 1);
      internal::IntegrateBlocks(internal::Kernel::kScalar, frame, config, a.data(), 0, static_cast<int>(a.size()));
      internal::IntegrateBlocks(internal::Kernel::kAvx2, frame, config, b.data(), 0, static_cast<int>(b.size()));
    }
    int observed = 0, differing = 0;
    for (size_t i = 0; i < scalar.size(); ++i) {
      for (int k = 0; k < kBlockVoxels; ++k) {
        const Voxel &s = scalar[i].voxels[k], &v = vector[i].voxels[k];
        observed += s.weight > 0;
        const bool same = std::abs(s.tsdf - v.tsdf) <= 1 && std::abs(s.weight - v.weight) <= 1 &&
                          std::abs(s.rgb[0] - v.rgb[0]) <= 1 && std::abs(s.rgb[1] - v.rgb[1]) <= 1 &&
                          std::abs(s.rgb[2] - v.rgb[2]) <= 1;
        differing += !same;
      }
    }
    EXPECT_GT(observed, 20000);
    EXPECT_LE(differing, observed / 1000) << "of " << observed;
  }
}

/// A wall 2.4 mm thick (thinner than the 9 mm band) seen from both sides, fused at 3 mm voxels: where its faces come
/// out, as the mean x of the mesh's vertices on each side (the wall spans x in [-1.2, 1.2] mm).
std::pair<double, double> ThinWallFaces(bool weight_dropoff) {
  const float half = 0.0012f, side = 0.06f;
  TriangleMesh wall;
  for (const float x : {-half, half}) {
    for (const float y : {-side, side}) {
      for (const float z : {-side, side}) wall.vertices.emplace_back(x, y, z);
    }
  }
  wall.triangles = {{0, 1, 3}, {0, 3, 2}, {4, 7, 5}, {4, 6, 7}, {0, 4, 5}, {0, 5, 1},
                    {2, 3, 7}, {2, 7, 6}, {0, 2, 6}, {0, 6, 4}, {1, 5, 7}, {1, 7, 3}};
  TsdfConfig config;
  config.voxel_size_m = 0.003f;
  config.truncation_m = 0.009f;
  config.weight_dropoff = weight_dropoff;
  TsdfVolume volume(config);
  const CameraIntrinsics camera = test::SmallCamera(160, 120);
  for (int i = 0; i < 16; ++i) {
    const double sign = i % 2 ? 1 : -1, tilt = 0.05 * (i / 2 - 3.5);
    const Eigen::Vector3d eye(sign * 0.3 * std::cos(tilt), 0.3 * std::sin(tilt), 0.02 * (i % 4 - 1.5));
    const Eigen::Isometry3d pose = sim::LookAt(eye, Eigen::Vector3d(0, 0.001 * i, 0));
    const RenderedView view = Render({{&wall, 1}}, camera, pose, {.ambient = 1.0});
    volume.Integrate({view.color_bgr, view.depth_m}, camera, pose);
  }
  double front = 0, back = 0;
  int n_front = 0, n_back = 0;
  for (const Eigen::Vector3f& v : ExtractMesh(volume).vertices) {
    if (std::abs(v.y()) > 0.04f || std::abs(v.z()) > 0.04f) continue;  // away from the wall's rim
    (v.x() > 0 ? front : back) += v.x(), ++(v.x() > 0 ? n_front : n_back);
  }
  EXPECT_GT(n_front, 100);
  EXPECT_GT(n_back, 100);
  return {front / n_front, back / n_back};
}

TEST(Tsdf, WeightDropoffKeepsBothFacesOfAThinWall) {
  // With every reading weighing alike across the band, each face's back (its band behind the surface) reaches the
  // other face and pushes both outward; the drop-off weighs those readings less.
  const auto [plain_front, plain_back] = ThinWallFaces(false);
  const auto [front, back] = ThinWallFaces(true);
  std::printf("thin wall faces at +-1.20 mm: every reading alike %+.2f / %+.2f mm, with the drop-off %+.2f / %+.2f mm\n",
              1e3 * plain_front, 1e3 * plain_back, 1e3 * front, 1e3 * back);
  const double plain_error = std::max(std::abs(plain_front - 0.0012), std::abs(plain_back + 0.0012));
  const double error = std::max(std::abs(front - 0.0012), std::abs(back + 0.0012));
  EXPECT_LT(error, plain_error);
}

TEST(Tsdf, ValidateAndBadFrames) {
  TsdfConfig config;
  config.truncation_m = 0.001f;  // less than a voxel
  EXPECT_THROW(config.Validate(), std::invalid_argument);
  TsdfVolume volume;
  const CameraIntrinsics camera = test::SmallCamera();
  EXPECT_THROW(volume.Integrate({cv::Mat(), cv::Mat(10, 10, CV_32FC1, cv::Scalar(1))}, camera, Eigen::Isometry3d::Identity()),
               std::invalid_argument);
  Eigen::Isometry3d nan = Eigen::Isometry3d::Identity();
  nan(0, 3) = std::nan("");
  EXPECT_THROW(volume.Integrate({cv::Mat(), cv::Mat(camera.height, camera.width, CV_32FC1, cv::Scalar(1))}, camera, nan),
               std::invalid_argument);
}

}  // namespace
}  // namespace keyshape::reconstruct
